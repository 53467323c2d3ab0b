"""The seed paper's study from a sweep's best walks: gait traits per criterion, level and speed.

Replays every run's best walk of a sweep output directory exactly as the sweep walked it
(``warpwalk.replay.replay_walks``, recorded at ``--fps``), and beside them the default controller
(its own knots, walked as the sweep walks: same duration, warm-up, manual swing and liquid) in each
(level, speed) cell; measures the traits of ``warpwalk.gait`` and writes to the output directory:

- ``study.md``: the traits, one row per criterion f(alpha, beta, gamma) x level x speed; the
  swing-foot peak height per criterion and level (the FINDINGS table); what each column means;
- ``peak_height.png``: swing-foot peak height against the liquid level, one line per criterion,
  one panel per speed, the liquid surface drawn;
- ``swing_ankle.png``: the best walks' swing-ankle knots (``SWING_Ankle.x``, the curve the combiner
  averages over the levels >= 0.25 m) against the level, per criterion and speed (the seed's Fig. 15);
- ``traits.json``: the same numbers (strict JSON: NaN as null).

    python benchmarks/paper_study.py out/paper [out/paper_deep ...] docs/paper_study [--fps 50]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from warpwalk import jsonout
from warpwalk.combine import SWING_ANKLE, SWING_ANKLE_LEVEL
from warpwalk.files import atomic_write_text
from warpwalk.gait import TRAITS, walk_traits
from warpwalk.model import load_character
from warpwalk.objective import cell_walks, outcome
from warpwalk.plots import DPI, save_figure, sweep_plot_data
from warpwalk.replay import read_sweep_dir, replay_walks, shared_replay
from warpwalk.walk import run_walks

BASELINE = "default controller"
CONVERGED = 0.01  # relative: a run has converged once its best so far is within this of its final best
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


def convergence(sweep_dir: Path) -> list[dict]:
    """Per run: generations, the final best fitness, the first generation whose best so far passes the
    speed and balance tests ("passes", None if never) and the first whose best so far is penalty-free and
    within CONVERGED of the final best ("converged"), from the sweep's history."""
    d = sweep_plot_data(sweep_dir)
    rows = []
    for run in d["runs"]:
        gen, best, penalty = d["generation"][run], d["best"][run], d["penalty"][run]
        ok = np.array([p == "" for p in penalty]) & np.isfinite(best)
        near = ok & (best <= best[-1] * (1 + CONVERGED))
        rows.append({"run": run, "generations": int(gen[-1]), "best": float(best[-1]), "penalty": penalty[-1],
                     "passes": int(gen[ok.argmax()]) if ok.any() else None,
                     "converged": int(gen[near.argmax()]) if near.any() and ok[-1] else None})  # fmt: skip
    return rows


def sweep_rows(model, sweep_dir: Path, fps: float) -> tuple[list[dict], list[str], float]:
    """One sweep's rows (criterion, study, speed [m/s], level [m], walks "duration/warm-up" [s], outcome, the
    traits, swing_ankle knots): its best walks replayed, then the default controller in each of its cells
    walked as the sweep walks; its runs without a best file; the largest relative difference between a
    replayed walk's terms per second and its best file's."""
    runs, best = read_sweep_dir(sweep_dir)
    files = [best[r["name"]] for r in runs if r["name"] in best]
    rep = replay_walks(model, files, fps=fps, progress=True)
    settings = shared_replay(files, "replay them separately")
    warmup = rep.controller.config.warmup if settings["warmup"] is None else settings["warmup"]
    walks = f"{settings['duration']:g}/{warmup:g}"
    ankle = rep.controller.curve_names.index(SWING_ANKLE)
    n = rep.controller.knot_count[ankle]
    rows = [{"criterion": criterion(f.cell["weights"]), "study": f.cell.get("study", ""), "speed": f.cell["speed"],
             "level": f.cell["level"], "walks": walks, "outcome": outcome(f.fitness), **t,
             "swing_ankle": rep.controller.decode(f.names, f.values)[0][0, ankle, :n].tolist()}
            for f, t in zip(files, walk_traits(rep.result, model.body_names, warmup))]  # fmt: skip
    mismatch = max((abs(r[k] - f.metrics[k]) / max(abs(f.metrics[k]), 1e-300)
                    for r, f in zip(rows, files) for k in ("energy_per_s", "accel_per_s", "drag_per_s")
                    if k in f.metrics), default=math.nan)  # fmt: skip
    cells = sorted({(f.cell["level"], f.cell["speed"]) for f in files})
    base = run_walks(model, rep.controller, fps=fps, **cell_walks([{"level": h, "speed": v} for h, v in cells], settings))
    rows += [{"criterion": BASELINE, "study": "", "speed": v, "level": h, "walks": walks, "outcome": "not optimized", **t,
              "swing_ankle": rep.controller.knot_value[ankle, :n].tolist()}
             for (h, v), t in zip(cells, walk_traits(base, model.body_names, warmup))]  # fmt: skip
    return rows, [r["name"] for r in runs if r["name"] not in best], mismatch


def measure(sweep_dirs: list[Path], fps: float) -> dict:
    """The rows of every sweep (sweep_rows), the runs without a best file, the largest replay mismatch and
    each run's convergence."""
    model = load_character()
    rows, missing, mismatch, conv = [], [], [], []
    for d in sweep_dirs:
        r, m, x = sweep_rows(model, d, fps)
        rows, missing, mismatch, conv = rows + r, missing + m, mismatch + [x], conv + convergence(d)
    return {"sweeps": [str(d) for d in sweep_dirs], "fps": fps, "rows": once_per_walk(rows), "missing": missing,
            "replay_mismatch": max(mismatch), "convergence": conv}  # fmt: skip


def once_per_walk(rows: list[dict]) -> list[dict]:
    """The rows without the default controller's repeats: sweeps that share a cell and its walks walk it
    alike (the walks are deterministic), so its first row stands for them."""
    seen, out = set(), []
    for r in rows:
        if r["criterion"] == BASELINE:
            key = (r["speed"], r["level"], r["walks"])
            if key in seen:
                continue
            seen.add(key)
        out.append(r)
    return out


def chosen(rows: list[dict]) -> list[dict]:
    """One row per (criterion, speed, level), as warpwalk combine chooses a cell run in several sweeps: the one
    whose best walk passed the speed and balance tests, else the last sweep's (the default controller: the
    last sweep's walks)."""
    out = {}
    for r in rows:
        key = (r["criterion"], r["speed"], r["level"])
        if key not in out or out[key]["outcome"] != "no penalty":
            out[key] = r
    return list(out.values())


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
    head = ["criterion", "study", "V [m/s]", "level [m]", "walks [s]", "outcome", *(c for c, _ in COLUMNS.values())]
    out = [f"# The seed's study: gait traits of the best walks of {', '.join(f'`{d}`' for d in study['sweeps'])}", "",
           f"Best walks replayed at {study['fps']:g} fps; walks [s]: duration / warm-up, the traits measured after "
           "the warm-up. "
           f"Replay against the best files' terms: largest relative difference {study['replay_mismatch']:.1e}"
           + (" (the replay walks as the sweep did)." if study["replay_mismatch"] <= REPLAY_TOLERANCE else
              " (beyond 1e-9: this code or these walks are not the sweep's; docs/paper_study.md, Replay)."),
           f"{BASELINE}: its own knots, walked as the sweep walks (duration, warm-up, manual swing, liquid); "
           "outcome: the penalties of the best file's fitness.", ""]  # fmt: skip
    if study["missing"]:
        out += [f"Runs without a best file (not shown): {', '.join(study['missing'])}.", ""]
    out += ["## Traits per run", "", "| " + " | ".join(head) + " |", "|" + "---|" * 6 + "---:|" * len(COLUMNS)]
    for r in rows:
        cells = [r["criterion"], r["study"], f"{r['speed']:g}", f"{r['level']:g}", r["walks"], r["outcome"],
                 *(_value(k, r[k]) for k in COLUMNS)]  # fmt: skip
        out.append("| " + " | ".join(cells) + " |")
    levels = sorted({r["level"] for r in rows})
    rows = chosen(rows)
    out += ["", "## Swing-foot peak height above the ground [m] (share of steps whose peak is out of the liquid)", "",
            "A cell run in several sweeps shows the run that passed the speed and balance tests.", "",
            "| criterion | V [m/s] | " + " | ".join(f"level {h:g} m" for h in levels) + " |",
            "|---|---|" + "---:|" * len(levels)]  # fmt: skip
    for name, v in dict.fromkeys((r["criterion"], r["speed"]) for r in rows):
        at = {r["level"]: r for r in rows if (r["criterion"], r["speed"]) == (name, v)}
        cells = [_peak(at[h]) if h in at else "" for h in levels]
        out.append(f"| {name} | {v:g} | " + " | ".join(cells) + " |")
    out += ["", f"## Swing-ankle knots `{SWING_ANKLE}` [rad] per level (seed Fig. 15)", "",
            f"Distance: the RMS over the knots from the mean of the levels >= {SWING_ANKLE_LEVEL:g} m; the seed found "
            "those levels' curves alike and level 0's apart.", "",
            "| criterion | V [m/s] | " + " | ".join(f"level {h:g} m" for h in levels) + " | mean (>= "
            f"{SWING_ANKLE_LEVEL:g} m) | distance at 0 m | largest distance >= {SWING_ANKLE_LEVEL:g} m |",
            "|---|---|" + "---:|" * (len(levels) + 3)]  # fmt: skip
    for name, v, knots in ankle_groups(rows):
        mean, dist = ankle_spread(knots)
        deep = [d for h, d in dist.items() if h >= SWING_ANKLE_LEVEL]
        cells = [_knots(knots[h]) if h in knots else "" for h in levels]
        out.append(f"| {name} | {v:g} | " + " | ".join(cells) + f" | {_knots(mean) if mean is not None else '–'} | "
                   f"{_number(dist.get(0.0))} | {_number(max(deep) if deep else math.nan)} |")  # fmt: skip
    out += ["", "## Convergence per run", "",
            f"passes: the first generation whose best so far meets the speed and balance tests; converged: the first "
            f"whose best so far is penalty-free and within {CONVERGED:.0%} of the final best.", "",
            "| run | generations | final best | penalty | passes at | converged at |", "|---|---:|---:|---|---:|---:|"]
    for c in study["convergence"]:
        out.append(f"| {c['run']} | {c['generations']} | {c['best']:.4g} | {c['penalty'] or 'none'} | "
                   f"{c['passes'] if c['passes'] is not None else '–'} | "
                   f"{c['converged'] if c['converged'] is not None else '–'} |")  # fmt: skip
    out += ["", "## Columns", ""] + [f"- {COLUMNS[k][0]}: {what} [{unit}]" for k, (what, unit) in TRAITS.items()]
    return "\n".join(out) + "\n"


def _knots(k) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in k) + ")"


def _number(x) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.3f}"


def ankle_groups(rows: list[dict]):
    """(criterion, speed, {level: swing-ankle knots}) per criterion and speed, in the study's order."""
    order = _order(rows)
    keys = sorted(dict.fromkeys((r["criterion"], r["speed"]) for r in rows), key=lambda k: (order.index(k[0]), -k[1]))
    for name, v in keys:
        yield name, v, {r["level"]: np.asarray(r["swing_ankle"]) for r in rows if (r["criterion"], r["speed"]) == (name, v)}


def ankle_spread(knots: dict):
    """The mean knots of the levels >= SWING_ANKLE_LEVEL (None if none) and each level's RMS distance from it [rad]."""
    deep = [k for h, k in knots.items() if h >= SWING_ANKLE_LEVEL]
    if not deep:
        return None, {}
    mean = np.mean(deep, axis=0)
    return mean, {h: float(np.sqrt(np.mean((k - mean) ** 2))) for h, k in knots.items()}


def plot_ankle(study: dict, path: Path) -> None:
    """PNG of the swing-ankle knots against the level: one panel per knot, one line per criterion and speed,
    the mean of the levels >= SWING_ANKLE_LEVEL dotted."""
    groups = [g for g in ankle_groups(chosen(study["rows"])) if g[0] != BASELINE]
    count = len(next(iter(groups[0][2].values())))
    fig = Figure(figsize=(PANEL[0] * count, PANEL[1]), dpi=DPI, layout="constrained")
    for j, ax in enumerate(fig.subplots(1, count, squeeze=False)[0]):
        for name, v, knots in groups:
            levels = sorted(knots)
            line = ax.plot(levels, [knots[h][j] for h in levels], marker="o", label=f"{name}, {v:g} m/s")[0]
            mean, _ = ankle_spread(knots)
            if mean is not None:
                ax.axhline(mean[j], color=line.get_color(), linestyle=":", linewidth=1)
        ax.set_xlabel("liquid level [m]")
        ax.set_ylabel(f"{SWING_ANKLE}[{j}] [rad]")
        ax.set_title(f"swing-ankle knot {j} (dotted: mean of the levels >= {SWING_ANKLE_LEVEL:g} m)", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    save_figure(fig, path)


def plot(study: dict, path: Path) -> dict:
    """PNG of the swing-foot peak height against the level per criterion, one panel per speed;
    returns the plotted data: per speed, per criterion (levels [m], peak heights [m])."""
    rows, order = chosen(study["rows"]), _order(study["rows"])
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
    p.add_argument("sweeps", type=Path, nargs="+", help="sweep output directories (warpwalk optimize --out)")
    p.add_argument("out", type=Path, help="directory for study.md, peak_height.png, swing_ankle.png and traits.json")
    p.add_argument("--fps", type=float, default=50.0, help="frames per second of the replays [1/s]")
    a = p.parse_args()
    study = measure(a.sweeps, a.fps)
    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(a.out / "study.md", markdown(study))
    atomic_write_text(a.out / "traits.json", jsonout.dumps(study, indent=1) + "\n")
    plot(study, a.out / "peak_height.png")
    plot_ankle(study, a.out / "swing_ankle.png")
    print(markdown(study))


if __name__ == "__main__":
    main()
