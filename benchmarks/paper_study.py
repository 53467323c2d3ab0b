"""The seed paper's study from a sweep's best walks: gait traits per criterion, level and speed.

Replays every run's best walk of a sweep output directory exactly as the sweep walked it
(``warpwalk.replay.replay_walks``, recorded at ``--fps``), and beside them the default controller
(its own knots, walked as the sweep walks: same duration, warm-up, manual swing and liquid) in each
(level, speed) cell; measures the traits of ``warpwalk.gait`` and writes to the output directory:

- ``study.md``: the traits, one row per criterion f(alpha, beta, gamma) x level x speed; the
  swing-foot peak height per criterion and level (the FINDINGS table); what each column means;
- ``peak_height.png``: swing-foot peak height against the liquid level, one line per criterion,
  one panel per speed, the liquid surface drawn;
- ``traits.json``: the same numbers (strict JSON: NaN as null).

    python benchmarks/paper_study.py out/paper docs/paper_study [--fps 50]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from warpwalk import jsonout
from warpwalk.files import atomic_write_text
from warpwalk.gait import TRAITS, walk_traits
from warpwalk.model import load_character
from warpwalk.objective import cell_walks, outcome
from warpwalk.plots import DPI, save_figure
from warpwalk.replay import read_sweep_dir, replay_walks, shared_replay
from warpwalk.walk import run_walks

BASELINE = "default controller"
REPLAY_TOLERANCE = 1e-9  # relative: a replayed walk's terms per second against its best file's
# trait -> (column head, format of a value)
COLUMNS = {
    "steps": ("steps", "{:.0f}"),
    "peak_height": ("peak [m]", "{:.3f}"),
    "peak_above_surface": ("peak - surface [m]", "{:+.3f}"),
    "leaves_liquid": ("out of liquid", "{:.0%}"),
    "tibia_angle": ("tibia [deg]", "{:.1f}"),
    "torso_lean": ("torso lean [deg]", "{:+.1f}"),
    "lateral_excursion": ("lateral [m]", "{:.3f}"),
    "energy_per_s": ("energy/s [N m]", "{:.1f}"),
    "accel_per_s": ("accel/s [rad/s^2]", "{:.1f}"),
    "drag_per_s": ("drag/s [N m]", "{:.1f}"),
    "speed_error": ("speed error", "{:.2%}"),
}
PANEL = (6.0, 4.5)  # inches per speed panel


def criterion(weights) -> str:
    """``f(alpha,beta,gamma)`` of a run's weights."""
    return "f({:g},{:g},{:g})".format(*weights)


def measure(sweep_dir: Path, fps: float) -> dict:
    """The study's rows (criterion, study, speed [m/s], level [m], outcome, then the traits), the
    sweep's runs without a best file, and the largest relative difference between a replayed walk's
    terms per second and its best file's."""
    model = load_character()
    runs, best = read_sweep_dir(sweep_dir)
    files = [best[r["name"]] for r in runs if r["name"] in best]
    rep = replay_walks(model, files, fps=fps, progress=True)
    settings = shared_replay(files, "replay them separately")
    warmup = rep.controller.config.warmup if settings["warmup"] is None else settings["warmup"]
    rows = [{"criterion": criterion(f.cell["weights"]), "study": f.cell.get("study", ""), "speed": f.cell["speed"],
             "level": f.cell["level"], "outcome": outcome(f.fitness), **t}
            for f, t in zip(files, walk_traits(rep.result, model.body_names, warmup))]  # fmt: skip
    mismatch = max((abs(r[k] - f.metrics[k]) / max(abs(f.metrics[k]), 1e-300)
                    for r, f in zip(rows, files) for k in ("energy_per_s", "accel_per_s", "drag_per_s")
                    if k in f.metrics), default=math.nan)  # fmt: skip
    cells = sorted({(f.cell["level"], f.cell["speed"]) for f in files})
    walks = cell_walks([{"level": h, "speed": v} for h, v in cells], settings)
    base = run_walks(model, rep.controller, fps=fps, **walks)
    rows += [{"criterion": BASELINE, "study": "", "speed": v, "level": h, "outcome": "not optimized", **t}
             for (h, v), t in zip(cells, walk_traits(base, model.body_names, warmup))]  # fmt: skip
    return {"sweep": str(sweep_dir), "fps": fps, "warmup": warmup, "rows": rows,
            "missing": [r["name"] for r in runs if r["name"] not in best], "replay_mismatch": mismatch}  # fmt: skip


def _value(trait: str, v: float) -> str:
    return "–" if not math.isfinite(v) else COLUMNS[trait][1].format(v)


def _peak(row: dict) -> str:
    """A row's peak height, with the share of its steps out of the liquid where there is liquid."""
    out = row["leaves_liquid"]
    return _value("peak_height", row["peak_height"]) + (f" ({_value('leaves_liquid', out)} out)" if math.isfinite(out) else "")


def _order(rows: list[dict]) -> list[str]:
    """Criteria in the order they first appear, the default controller last."""
    names = list(dict.fromkeys(r["criterion"] for r in rows if r["criterion"] != BASELINE))
    return names + [BASELINE] * any(r["criterion"] == BASELINE for r in rows)


def markdown(study: dict) -> str:
    rows, order = study["rows"], _order(study["rows"])
    rows = sorted(rows, key=lambda r: (order.index(r["criterion"]), -r["speed"], r["level"]))
    head = ["criterion", "study", "V [m/s]", "level [m]", "outcome", *(c for c, _ in COLUMNS.values())]
    out = [f"# The seed's study: gait traits of the best walks of `{study['sweep']}`", "",
           f"Best walks replayed at {study['fps']:g} fps; window after the warm-up of {study['warmup']:g} s. "
           f"Replay against the best files' terms: largest relative difference {study['replay_mismatch']:.1e}"
           + (" (the replay walks as the sweep did)." if study["replay_mismatch"] <= REPLAY_TOLERANCE else
              " (NOT the sweep's walks)."),
           f"{BASELINE}: its own knots, walked as the sweep walks (duration, warm-up, manual swing, liquid); "
           "outcome: the penalties of the best file's fitness.", ""]  # fmt: skip
    if study["missing"]:
        out += [f"Runs without a best file (not shown): {', '.join(study['missing'])}.", ""]
    out += ["## Traits per run", "", "| " + " | ".join(head) + " |", "|" + "---|" * 5 + "---:|" * len(COLUMNS)]
    for r in rows:
        cells = [r["criterion"], r["study"], f"{r['speed']:g}", f"{r['level']:g}", r["outcome"],
                 *(_value(k, r[k]) for k in COLUMNS)]  # fmt: skip
        out.append("| " + " | ".join(cells) + " |")
    levels = sorted({r["level"] for r in rows})
    out += ["", "## Swing-foot peak height above the ground [m] (share of steps whose peak is out of the liquid)", "",
            "| criterion | V [m/s] | " + " | ".join(f"level {h:g} m" for h in levels) + " |",
            "|---|---|" + "---:|" * len(levels)]  # fmt: skip
    for name, v in dict.fromkeys((r["criterion"], r["speed"]) for r in rows):
        at = {r["level"]: r for r in rows if (r["criterion"], r["speed"]) == (name, v)}
        cells = [_peak(at[h]) if h in at else "" for h in levels]
        out.append(f"| {name} | {v:g} | " + " | ".join(cells) + " |")
    out += ["", "## Columns", ""] + [f"- {COLUMNS[k][0]}: {what} [{unit}]" for k, (what, unit) in TRAITS.items()]
    return "\n".join(out) + "\n"


def plot(study: dict, path: Path) -> dict:
    """PNG of the swing-foot peak height against the level per criterion, one panel per speed;
    returns the plotted data: per speed, per criterion (levels [m], peak heights [m])."""
    rows, order = study["rows"], _order(study["rows"])
    speeds = sorted({r["speed"] for r in rows}, reverse=True)
    fig = Figure(figsize=(PANEL[0] * len(speeds), PANEL[1]), dpi=DPI, layout="constrained")
    data = {}
    for ax, v in zip(fig.subplots(1, len(speeds), squeeze=False)[0], speeds):
        levels = np.array(sorted({r["level"] for r in rows}))
        ax.fill_between(levels, 0, levels, color="tab:blue", alpha=0.12, linewidth=0)
        ax.plot(levels, levels, color="tab:blue", linewidth=1.5, label="liquid surface")
        data[v] = {}
        for name in order:
            pts = sorted((r["level"], r["peak_height"]) for r in rows if (r["criterion"], r["speed"]) == (name, v))
            if pts:
                x, y = map(np.array, zip(*pts))
                data[v][name] = (x, y)
                style = dict(color="0.4", linestyle="--") if name == BASELINE else {}
                ax.plot(x, y, marker="o", label=name, **style)
        ax.set_xlabel("liquid level [m]")
        ax.set_ylabel("swing-foot peak height (COM) [m]")
        ax.set_title(f"desired speed {v:g} m/s", fontsize=10)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    save_figure(fig, path)
    return data


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=Path, help="a sweep's output directory (warpwalk optimize --out)")
    p.add_argument("out", type=Path, help="directory for study.md, peak_height.png and traits.json")
    p.add_argument("--fps", type=float, default=50.0, help="frames per second of the replays [1/s]")
    a = p.parse_args()
    study = measure(a.sweep, a.fps)
    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(a.out / "study.md", markdown(study))
    atomic_write_text(a.out / "traits.json", jsonout.dumps(study, indent=1) + "\n")
    plot(study, a.out / "peak_height.png")
    print(markdown(study))


if __name__ == "__main__":
    main()
