"""The combined controller against the default one (seed section 7.4): 60 s walks from standing in the
seed's water at 0.3, 0.5, 0.7 m/s x levels 0-1 m and at cells between those keys, one batch per
controller; per cell the fall, the speed error over the last 20 s, energy and drag per second.

    python benchmarks/combined_walks.py configs/controller/paper_combined.toml docs/paper_study/combined.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

from warpwalk import jsonout
from warpwalk.combine import CHECK_CELLS, walk_cells
from warpwalk.controller_arrays import load_controller
from warpwalk.files import atomic_write_text
from warpwalk.model import load_character
from warpwalk.provenance import measured_on


def table(combined: list[dict], default: list[dict]) -> str:
    """Markdown: one row per cell, the combined controller's figures then the default's."""
    def cell(r):
        if r["fell"]:
            return "**fell** | | | "
        return f"{100 * r['speed_error']:.2f} | {r['energy_per_s']:.1f} | {r['drag_per_s']:.1f} | {1000 * r['max_slip_m']:.1f}"

    head = ("| speed [m/s] | level [m] | combined: speed error [%] | energy/s [N m] | drag/s [N m] | slip [mm] "
            "| default: speed error [%] | energy/s [N m] | drag/s [N m] | slip [mm] |")
    rows = [head, "|---:|---:|" + "---:|" * 8]
    rows += [f"| {c['speed']:g} | {c['level']:g} | {cell(c)} | {cell(d)} |" for c, d in zip(combined, default)]
    ok = sum(not c["fell"] and c["speed_error"] <= 0.01 for c in combined)
    rows.append(f"\ncombined: {ok}/{len(combined)} cells without a fall and within 1 %; "
                f"falls {sum(c['fell'] for c in combined)} (default: {sum(d['fell'] for d in default)})")  # fmt: skip
    return "\n".join(rows)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("controller", type=Path, help="the combined controller TOML (warpwalk combine)")
    p.add_argument("out", type=Path, help="markdown file to write (and a .json beside it)")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--window", type=float, default=20.0)
    a = p.parse_args()
    model = load_character()
    runs = {name: walk_cells(model, load_controller(model, path), CHECK_CELLS, a.duration, a.window)
            for name, path in (("combined", a.controller), ("default", None))}  # fmt: skip
    m = measured_on()
    text = (f"{a.duration:g} s walks in the seed's water, speed over the last {a.window:g} s (warpwalk "
            f"{m['warpwalk_version']}, warp-lang {m['warp_version']}, {m['cpu']})\n\n"
            + table(runs["combined"], runs["default"]) + "\n")  # fmt: skip
    atomic_write_text(a.out, text)
    atomic_write_text(a.out.with_suffix(".json"), jsonout.dumps({**runs, "measured_on": m}, indent=1))
    print(text)


if __name__ == "__main__":
    main()
