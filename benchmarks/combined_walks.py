"""The combined controller against the default one (seed section 7.4): 60 s walks from standing in the
seed's water at 0.3, 0.5, 0.7 m/s x levels 0-1 m and at cells between those keys, one batch per
controller; per cell the fall, the speed error over the last 20 s, energy and drag per second. Then a
denser grid (0.3-0.7 m/s in steps of 0.05 x nine levels 0-1 m), its misses listed.

    python benchmarks/combined_walks.py configs/controller/paper_combined.toml docs/paper_study/combined.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from warpwalk import jsonout
from warpwalk.combine import CHECK_CELLS, walk_cells
from warpwalk.controller_arrays import load_controller
from warpwalk.files import atomic_write_text
from warpwalk.model import load_character
from warpwalk.provenance import measured_on


def meets_target(r: dict) -> bool:
    """No fall and the speed within 1 % over the window."""
    return not r["fell"] and r["speed_error"] <= 0.01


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
    ok = sum(map(meets_target, combined))
    rows.append(f"\ncombined: {ok}/{len(combined)} cells without a fall and within 1 %; "
                f"falls {sum(c['fell'] for c in combined)} (default: {sum(d['fell'] for d in default)})")  # fmt: skip
    both = [(c, d) for c, d in zip(combined, default) if not (c["fell"] or d["fell"])]
    for key, what in (("energy_per_s", "energy"), ("drag_per_s", "drag")):
        mc, md = (float(np.mean([pair[k][key] for pair in both])) for k in (0, 1))
        rows.append(f"mean {what} per second over the {len(both)} cells both walk: combined {mc:.1f}, "
                    f"default {md:.1f} N m/s ({100 * (mc / md - 1):+.0f} %)")  # fmt: skip
    return "\n".join(rows)


DENSE = tuple((v, h) for v in (0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7)
              for h in (0.0, 0.1, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9, 1.0))  # fmt: skip


_RNG = np.random.default_rng(20261224)
RANDOM = tuple(zip(_RNG.uniform(0.3, 0.7, 128).round(3), _RNG.uniform(0.0, 1.0, 128).round(3))) + (
    (0.537, 0.28), (0.537, 0.302), (0.537, 0.32), (0.55, 0.3))  # where the file of 2026-12-22 fell


def misses(rows: list[dict]) -> str:
    """One line: how many cells walk within 1 % without a fall, and the others with their error or fall."""
    bad = [r for r in rows if not meets_target(r)]
    named = ", ".join(f"{r['speed']:g} m/s at {r['level']:g} m (" + ("fell" if r["fell"] else f"{100 * r['speed_error']:.1f} %")
                      + ")" for r in bad)  # fmt: skip
    slip = 1000 * max(r["max_slip_m"] for r in rows if not r["fell"])
    return f"{len(rows) - len(bad)}/{len(rows)} within 1 % without a fall; largest slip of a walk {slip:.1f} mm" + (
        f"; misses: {named}" if bad else "")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("controller", type=Path, help="the combined controller TOML (warpwalk combine)")
    p.add_argument("out", type=Path, help="markdown file to write (and a .json beside it)")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--window", type=float, default=20.0)
    a = p.parse_args()
    model = load_character()
    ctrls = {"combined": load_controller(model, a.controller), "default": load_controller(model)}
    runs = {name: walk_cells(model, c, CHECK_CELLS, a.duration, a.window) for name, c in ctrls.items()}
    dense = {name: walk_cells(model, c, DENSE, a.duration, a.window) for name, c in ctrls.items()}
    scattered = {name: walk_cells(model, c, RANDOM, a.duration, a.window) for name, c in ctrls.items()}
    m = measured_on()
    text = (f"{a.duration:g} s walks in the seed's water, speed over the last {a.window:g} s (warpwalk "
            f"{m['warpwalk_version']}, warp-lang {m['warp_version']}, {m['cpu']})\n\n"
            + table(runs["combined"], runs["default"]) + "\n\n"
            + f"Dense grid, {len(DENSE)} cells (0.3-0.7 m/s in steps of 0.05 x levels 0, 0.1, 0.25, 0.4, 0.5, 0.6, 0.75, "
            f"0.9, 1 m):\n\n- combined: {misses(dense['combined'])}\n- default: {misses(dense['default'])}\n\n"
            f"{len(RANDOM)} cells: 128 random in 0.3-0.7 m/s x 0-1 m and 0.537 m/s at 0.28, 0.302, 0.32 m, 0.55 m/s at "
            f"0.3 m:\n\n- combined: {misses(scattered['combined'])}\n- default: {misses(scattered['default'])}\n")  # fmt: skip
    atomic_write_text(a.out, text)
    atomic_write_text(a.out.with_suffix(".json"), jsonout.dumps({**runs, "dense": dense, "random": scattered, "measured_on": m}, indent=1))
    print(text)


if __name__ == "__main__":
    main()
