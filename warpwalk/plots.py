"""PNG plots of a walk and of a sweep (SPEC section 7: speed tracking, trajectories, liquid forces,
fitness curves).

Figures are drawn on a ``matplotlib.figure.Figure`` with the Agg canvas (no pyplot, no global
state) at a fixed size and dpi, so a PNG's pixel size depends only on what is plotted, and are
written atomically. Each function returns the exact data it plotted, as numpy arrays, so tests
(and users) can check numbers instead of pixels.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .controller import default_delta_max
from .dynamics import forward_kinematics
from .errors import UserError
from .files import atomic_path, check_output_dir
from .model import Model
from .objective import METRIC_AXES, OUTCOMES, PENALTY_METRICS, PLOT_HIDDEN, SPEED_TOLERANCE, outcome, parameter_unit
from .walk import WalkResult

DPI = 100
WALK_SIZE = (16.0, 14.0)  # inches: a walk figure is 1600 x 1400 px
SWEEP_PANEL = (6.0, 4.5)  # inches per sweep panel: 600 x 450 px
SWEEP_COLUMNS = 3
STICK_FRAMES = 10  # stick figures in a walk's filmstrip
STICK_SPACING = 1.0  # m between the stick figures
LEGS = (("lUpperLeg", "lLowerLeg"), ("rUpperLeg", "rLowerLeg"))  # (hip body, knee body), left then right


def check_png_path(path) -> Path:
    """``path`` if it can take a plot (name ending in .png, existing writable directory), else UserError."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise UserError(f"{path}: plots are PNG files; the name must end in .png")
    check_output_dir(path)
    return path


def save_figure(fig: Figure, path) -> None:
    """Write ``fig`` to ``path`` as a PNG, atomically; UserError on a bad path."""
    path = check_png_path(path)
    FigureCanvasAgg(fig)  # the Agg canvas: no pyplot, no GUI backend
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    except OSError as e:
        raise UserError(f"{path}: cannot write: {e.strerror or e}") from None


# --- walk ----------------------------------------------------------------------------------------


def _rate(cumulative: np.ndarray, window_time: np.ndarray) -> np.ndarray:
    """Mean rate of a cumulative walk series over each sample interval (t_{k-1}, t_k] (T,), NaN at
    k = 0 and where the metrics did not run (warm-up, fallen): d(cumulative) / d(window_time)."""
    d, dt = np.diff(cumulative), np.diff(window_time)
    return np.concatenate([[np.nan], np.divide(d, dt, out=np.full(len(d), np.nan), where=dt > 0)])


def com_sagittal_speed(model: Model, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """COM velocity along the character's heading [m/s] (N,), as the walk metrics measure it: the
    mass-weighted mean of the body CoM velocities, in the frame of the root's twist about y."""
    vel = forward_kinematics(model, q, qd)["vel"]
    mass = model.body_mass.numpy()
    v = (vel * mass[None, :, None]).sum(1) / mass.sum()
    heading = 2 * np.arctan2(q[:, 5], q[:, 3])  # root quaternion (w, x, y, z) at q[3:7]
    return np.sin(heading) * v[:, 0] + np.cos(heading) * v[:, 2]


def twist_angle(quat: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] in (-pi, pi] about ``axis`` of quaternions (w, x, y, z) (..., 4): the twist of
    a swing-twist decomposition (exact for a hinge); NaN for a zero quaternion (no target yet)."""
    sign = np.where(quat[..., 0] < 0, -1.0, 1.0)
    angle = 2 * np.arctan2(sign * (quat[..., 1:] @ axis), sign * quat[..., 0])
    return np.where(np.linalg.norm(quat, axis=-1) > 0, angle, np.nan)


def _leg_angles(model: Model, frames: dict, c: int) -> dict[str, np.ndarray]:
    """Knee angles and hip pitch (about the hip's swing axis x, relative to the pelvis), target and
    actual [rad], (F, 2) for (left, right). A hip target is shown only while that hip swings: the
    stance hip follows the stance-hip rule, not a target."""
    qs, axis = model.body_q_start.numpy(), model.body_axis0.numpy()
    q, target = frames["q"][:, c], frames["target"][:, c]
    out = {k: np.empty((len(q), 2)) for k in ("knee_target", "knee_actual", "hip_target", "hip_actual")}
    for side, (hip, knee) in enumerate(LEGS):
        h, k = model.body_index(hip), model.body_index(knee)
        out["knee_actual"][:, side] = q[:, qs[k]]
        out["knee_target"][:, side] = twist_angle(target[:, k], axis[k])
        out["hip_actual"][:, side] = twist_angle(q[:, qs[h] : qs[h] + 4], axis[h])
        swinging = frames["stance"][:, c] != side  # stance 0 = left stance
        out["hip_target"][:, side] = np.where(swinging, twist_angle(target[:, h], axis[h]), np.nan)
    return out


def walk_plot_data(model: Model, result: WalkResult, candidate: int = 0) -> dict[str, np.ndarray]:
    """The series ``plot_walk`` draws for one candidate.

    At the frames: "time" (F,) [s], "com_speed" (F,) [m/s], "knee_target", "knee_actual",
    "hip_target", "hip_actual" (F, 2) [rad] (left, right), "level" (F,) [m]; at the series samples:
    "drag" and "buoyancy" (F,) [N]; at the series samples: "sample_time" (T,) [s], "sample_speed" and
    "desired_speed" (T,) [m/s] (means over each interval, see ``_rate``), "delta" (T,) [m];
    "curve_phase", "curve" (10,) the learned sagittal velocity curve [x desired speed]; "fall_time" [s]
    (NaN: no fall); "stick_frames" frame indices of the filmstrip, spread over the walk up to the
    first frame at or after a fall (the fallen character lies still from there on).
    """
    if not result.frames:
        raise UserError("plot_walk: the walk has no frames; run it with fps")
    s, f, c = result.series, result.frames, candidate
    curve = result.metrics["curve_sagittal"][c]
    fall = float(result.metrics["fall_time"][c]) if result.metrics["fell"][c] else math.nan
    last = len(f["time"]) - 1 if math.isnan(fall) else int(np.searchsorted(f["time"], fall - 1e-9))
    last = min(last, len(f["time"]) - 1)
    return {
        "time": f["time"],
        "com_speed": com_sagittal_speed(model, f["q"][:, c], f["qd"][:, c]),
        **_leg_angles(model, f, c),
        "level": result.recordings[c].liquid_level,
        "sample_time": s["time"],
        "sample_speed": _rate(s["distance"][:, c], s["window_time"][:, c]),
        "desired_speed": _rate(s["desired_distance"][:, c], s["window_time"][:, c]),
        "delta": s["delta"][:, c],
        "drag": f["drag_force"][:, c],
        "buoyancy": f["buoyancy"][:, c],
        "curve_phase": np.linspace(0.0, 1.0, len(curve)),
        "curve": curve,
        "fall_time": fall,
        "stick_frames": np.unique(np.linspace(0, last, min(STICK_FRAMES, last + 1)).round().astype(int)),
    }


def _label(ax, title: str, xlabel: str, ylabel: str) -> None:
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def _leg_panel(ax, d: dict, joint: str) -> None:
    for side, name in enumerate(("left", "right")):
        ax.plot(d["time"], d[f"{joint}_actual"][:, side], color=f"C{side}", label=f"{name} actual")
        ax.plot(d["time"], d[f"{joint}_target"][:, side], color=f"C{side}", ls="--", label=f"{name} target")
    ax.legend(fontsize=8, ncol=2)


def _filmstrip(ax, model: Model, rec, frames: np.ndarray) -> None:
    """Stick figures (body CoMs joined parent -> child) in the sagittal plane, z ahead, y up, side by
    side STICK_SPACING apart, each centred on its pelvis with the pelvis z above it and its time as
    the x tick, with the liquid line."""
    parent = model.body_parent.numpy()
    child = np.flatnonzero(parent >= 0)
    colors = colormaps["viridis"](np.linspace(0.0, 0.9, len(frames)))
    for i, (k, color) in enumerate(zip(frames, colors)):
        zy = rec.body_pos[k][:, [2, 1]]
        pelvis_z = zy[0, 0]
        zy[:, 0] += i * STICK_SPACING - pelvis_z
        ax.add_collection(LineCollection(np.stack([zy[parent[child]], zy[child]], 1), colors=[color], lw=2))
        ax.plot(*zy.T, "o", color=color, ms=3)
        ax.text(i * STICK_SPACING, zy[:, 1].max() + 0.08, f"z = {pelvis_z:.2f} m", ha="center", fontsize=8)
        if rec.liquid_level[k] > 0:
            ax.plot(i * STICK_SPACING + np.array([-0.5, 0.5]) * STICK_SPACING, [rec.liquid_level[k]] * 2,
                    color="tab:blue", alpha=0.6)  # fmt: skip
    ax.axhline(0.0, color="k", lw=1)
    ax.set_xticks(np.arange(len(frames)) * STICK_SPACING, [f"{rec.time[k]:.1f}" for k in frames])
    ax.set_xlim(-0.6 * STICK_SPACING, (len(frames) - 0.4) * STICK_SPACING)
    ax.set_ylim(-0.05, rec.body_pos[frames, :, 1].max() + 0.3)  # room for the labels
    ax.set_aspect("equal")


def plot_walk(model: Model, result: WalkResult, path, candidate: int = 0, delta_max: float | None = None) -> dict:
    """PNG of one candidate's walk (recorded with fps); returns the plotted data (``walk_plot_data``).

    Panels: COM sagittal speed vs desired, learned velocity curve, IPM offset Delta with its bounds
    ±delta_max [m] (default: the default controller's), liquid drag and buoyancy with the level,
    knee and hip-pitch targets vs actual (a dashed line at a fall), and a stick-figure filmstrip up
    to the fall with the liquid line.
    """
    d = walk_plot_data(model, result, candidate)
    bound = default_delta_max() if delta_max is None else delta_max
    fig = Figure(figsize=WALK_SIZE, dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(4, 2, height_ratios=(1, 1, 1, 1.3))
    ax = fig.add_subplot(grid[0, 0])
    ax.plot(d["time"], d["com_speed"], color="0.6", lw=1, label="COM (instantaneous)")
    ax.step(d["sample_time"], d["sample_speed"], where="pre", color="C0", label="COM, mean per sample")
    ax.step(d["sample_time"], d["desired_speed"], where="pre", color="C3", ls="--", label="desired")
    ax.legend(fontsize=8)
    _label(ax, "Sagittal COM speed (means after the warm-up)", "time [s]", "speed [m/s]")
    ax = fig.add_subplot(grid[0, 1])
    ax.plot(d["curve_phase"], d["curve"], "o-")
    _label(ax, "Learned sagittal velocity curve (end of walk)", "phase", "velocity [x desired speed]")
    ax = fig.add_subplot(grid[1, 0])
    ax.plot(d["sample_time"], d["delta"], "o-", ms=3)
    for b in (-bound, bound):
        ax.axhline(b, color="k", ls=":", lw=1)
    _label(ax, f"IPM offset Delta (bounds ±{bound:g} m)", "time [s]", "Delta [m]")
    ax = fig.add_subplot(grid[1, 1])
    ax.plot(d["time"], d["drag"], color="C1", lw=1, label="|drag|")
    ax.plot(d["time"], d["buoyancy"], color="C2", lw=1, label="buoyancy")
    ax.legend(fontsize=8, loc="upper left")
    _label(ax, "Liquid forces on the character", "time [s]", "force [N]")
    twin = ax.twinx()
    twin.plot(d["time"], d["level"], color="tab:blue", ls=":", label="liquid level")
    twin.set_ylabel("liquid level [m]")
    twin.legend(fontsize=8, loc="upper right")
    ax = fig.add_subplot(grid[2, 0])
    _leg_panel(ax, d, "knee")
    _label(ax, "Knee angles", "time [s]", "angle [rad]")
    ax = fig.add_subplot(grid[2, 1])
    _leg_panel(ax, d, "hip")
    _label(ax, "Hip pitch vs pelvis (target while swinging)", "time [s]", "angle [rad]")
    if not math.isnan(d["fall_time"]):  # the fallen character lies still from there on
        for a in fig.axes:
            if a.get_xlabel() == "time [s]":
                a.axvline(d["fall_time"], color="k", ls="--", lw=1)
    ax = fig.add_subplot(grid[3, :])
    _filmstrip(ax, model, result.recordings[candidate], d["stick_frames"])
    xlabel = f"time [s] (figures drawn {STICK_SPACING:g} m apart, each centred on its pelvis; its z [m] above it)"
    fell = "" if math.isnan(d["fall_time"]) else f", fell at {d['fall_time']:.2f} s"
    _label(ax, f"Sagittal filmstrip (body CoMs; blue: liquid surface{fell})", xlabel, "y [m]")
    save_figure(fig, path)
    return d


# --- sweep ---------------------------------------------------------------------------------------


def _read_json(path: Path, text: str, what: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise UserError(f"{path}: {what} is not valid JSON: {e}") from None


def _history(sweep_dir: Path) -> list[dict]:
    """Lines of the sweep's history.jsonl (an unfinished last line, mid-append, is left out)."""
    path = sweep_dir / "history.jsonl"
    if not path.is_file():
        raise UserError(f"{sweep_dir}: not a sweep directory (no history.jsonl)")
    text = path.read_text()
    lines = text.splitlines()[: None if text.endswith("\n") else -1]
    if not lines:
        raise UserError(f"{path}: no generations yet")
    return [_read_json(path, line, f"line {i + 1}") for i, line in enumerate(lines)]


def _number(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def _best_so_far_metrics(lines: list[dict]) -> list[dict]:
    """Per generation, the metrics of the best candidate so far (of the generation that found it; {}
    while there is none): ``best`` changes only to a generation's own ``generation_best``."""
    out, current = [], {}
    for ln in lines:
        if ln["generation_best"] is not None and ln["generation_best"] == ln["best"]:
            current = ln["metrics"]
        out.append(current)
    return out


def _cell_speeds(sweep_dir: Path) -> list[float]:
    """Desired speeds [m/s] of the sweep's cells (config.json), [] when it has none."""
    path = sweep_dir / "config.json"
    cells = _read_json(path, path.read_text(), "config").get("runs", []) if path.is_file() else []
    return sorted({float(c["speed"]) for c in cells if isinstance(c.get("speed"), (int, float))})


def sweep_plot_data(sweep_dir) -> dict:
    """The data ``plot_sweep`` draws.

    "runs" (names, run order); per run over its generations: "generation", "best" (best fitness so
    far, NaN while none); for the walking objective (history metrics with ``f_weighted``) also
    "unpenalized" (the best so far without its penalties) and "penalty" (its penalty labels: "",
    "speed", "balance", "speed+balance"); "outcomes" {OUTCOMES label: candidates per generation,
    summed over the runs} (generic objectives: "finite" and "failed"); "metrics" {key: {run: array}}
    of each generation's best candidate (NaN where absent); "speeds" the cells' desired speeds [m/s];
    from best/*.json "parameter_names" (union, first seen) and "parameters" {run: values (P,), NaN
    for names the run lacks}.
    """
    d = Path(sweep_dir)
    by_run: dict[str, list[dict]] = {}
    for line in sorted(_history(d), key=lambda ln: (ln["run"], ln["generation"])):
        by_run.setdefault(line["name"], []).append(line)
    keys = sorted({k for lines in by_run.values() for ln in lines for k, v in ln["metrics"].items()
                   if not math.isnan(_number(v))})  # fmt: skip
    walking = "f_weighted" in keys
    best = {}
    for p in sorted((d / "best").glob("[!.]*.json")):  # not the temporary files of an interrupted atomic write
        record = _read_json(p, p.read_text(), "best record")
        try:
            best[record["cell"]["name"]] = dict(zip(record["names"], record["values"]))
        except (KeyError, TypeError):
            raise UserError(f"{p}: not a best record (needs names, values and cell.name)") from None
    names = list(dict.fromkeys(n for values in best.values() for n in values))
    generations = max(len(lines) for lines in by_run.values())
    labels = OUTCOMES if walking else ("finite", "failed")
    outcomes = {k: np.zeros(generations, int) for k in labels}
    for lines in by_run.values():
        for g, ln in enumerate(lines):
            for f in ln["fitness"]:
                o = outcome(f)
                outcomes[o if walking or o == "failed" else "finite"][g] += 1
    data = {
        "runs": list(by_run),
        "generation": {r: np.array([ln["generation"] for ln in lines]) for r, lines in by_run.items()},
        "best": {r: np.array([_number(ln["best"]) for ln in lines]) for r, lines in by_run.items()},
        "outcomes": outcomes,
        "metrics": {k: {r: np.array([_number(ln["metrics"].get(k)) for ln in lines]) for r, lines in by_run.items()}
                    for k in keys},  # fmt: skip
        "speeds": _cell_speeds(d),
        "parameter_names": names,
        "parameters": {r: np.array([v.get(n, math.nan) for n in names], dtype=float) for r, v in best.items()},
    }
    if walking:
        so_far = {r: _best_so_far_metrics(lines) for r, lines in by_run.items()}
        data["unpenalized"] = {r: np.array([_number(m.get("f_weighted")) for m in ms]) for r, ms in so_far.items()}
        data["penalty"] = {r: ["+".join(k.removeprefix("f_") for k in PENALTY_METRICS if m.get(k)) for m in ms]
                           for r, ms in so_far.items()}  # fmt: skip
    return data


# marker of the best so far by the penalties it carries (walking objective)
PENALTY_MARKERS = {"": ("o", "no penalty"), "speed": ("s", "speed penalty (+1e10)"),
                   "balance": ("^", "balance penalty (+1e15)"), "speed+balance": ("D", "both penalties")}  # fmt: skip
OUTCOME_COLORS = {"no penalty": "tab:green", "finite": "tab:green", "speed penalty": "tab:orange",
                  "balance penalty": "tab:red", "failed": "0.2"}  # fmt: skip
OUTCOME_NOTES = {"speed penalty": "speed off by > 1 %", "balance penalty": "fell or unstable step",
                 "failed": "non-finite state"}  # fmt: skip


def _fitness_panel(ax, d: dict, color: dict) -> None:
    """Best fitness so far per run: without its penalties, each generation marked by the penalties it
    carries (walking objective); else the fitness itself (log scale when all positive)."""
    if "unpenalized" not in d:
        for r in d["runs"]:
            ax.plot(d["generation"][r], d["best"][r], ".-", color=color[r])
        finite = np.concatenate(list(d["best"].values()))
        finite = finite[np.isfinite(finite)]
        if finite.size and (finite > 0).all():
            ax.set_yscale("log")
        _label(ax, "Best fitness so far", "generation", "fitness")
        return
    for r in d["runs"]:
        g, y = d["generation"][r], d["unpenalized"][r]
        ax.plot(g, y, "-", color=color[r], lw=1.5)
        for key, (marker, _) in PENALTY_MARKERS.items():
            k = np.array([p == key for p in d["penalty"][r]])
            filled = color[r] if key == "" else "white"
            ax.plot(g[k], y[k], marker, ls="none", mec=color[r], mfc=filled, ms=7, mew=1.5)
    seen = {p for ps in d["penalty"].values() for p in ps}
    handles = [ax.plot([], [], PENALTY_MARKERS[k][0], ls="none", mec="0.3", mfc="0.3" if k == "" else "white",
                       label=PENALTY_MARKERS[k][1])[0] for k in PENALTY_MARKERS if k in seen]  # fmt: skip
    ax.legend(handles=handles, fontsize=8, title="best so far carries", title_fontsize=8)
    _label(ax, "Best fitness so far, without its penalties", "generation", "fitness - penalties [normalized]")


def _outcomes_panel(ax, d: dict) -> None:
    """Stacked bars: every candidate of a generation (all runs) by outcome."""
    bottom = None
    for label, counts in d["outcomes"].items():
        g = np.arange(1, len(counts) + 1)
        note = f" ({OUTCOME_NOTES[label]})" if label in OUTCOME_NOTES else ""
        ax.bar(g, counts, bottom=bottom, color=OUTCOME_COLORS[label], label=f"{label}: {counts.sum()}{note}")
        bottom = counts if bottom is None else bottom + counts
    ax.set_ylim(0, 1.35 * bottom.max())  # room for the legend above the bars
    ax.legend(fontsize=8, ncol=2, loc="upper center")
    _label(ax, "Candidates per generation, all runs, by outcome", "generation", "candidates")


def _parameter_panel(ax, d: dict, color: dict, names: list[str], unit: str | None) -> None:
    """The best parameters of each run as markers (one column per parameter, runs side by side)."""
    index = [d["parameter_names"].index(n) for n in names]
    runs = list(d["parameters"])
    width = 0.6 / max(len(runs), 1)
    for i, r in enumerate(runs):
        x = np.arange(len(names)) + (i - (len(runs) - 1) / 2) * width
        ax.plot(x, d["parameters"][r][index], "o", ls="none", color=color[r], ms=4)
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=8 if len(names) <= 20 else 6)
    for x in np.arange(len(names) - 1) + 0.5:
        ax.axvline(x, color="0.9", lw=0.8)
    what = {"m": "swing-foot trajectory", "rad": "joint angles"}.get(unit, "parameters")
    _label(ax, f"Best {what} per run", "", f"value [{unit}]" if unit else "value")
    ax.grid(axis="x", visible=False)


def _metric_panel(ax, d: dict, color: dict, key: str) -> None:
    what, unit = METRIC_AXES.get(key, (key, None))
    for r in d["runs"]:
        ax.plot(d["generation"][r], d["metrics"][key][r], ".-", color=color[r])
    if key == "mean_speed":
        for v in d["speeds"]:
            ax.axhspan(v * (1 - SPEED_TOLERANCE), v * (1 + SPEED_TOLERANCE), color="tab:green", alpha=0.2, lw=0)
            ax.axhline(v, color="tab:green", ls="--", lw=1, label=f"desired {v:g} m/s (band: no speed penalty)")
        if d["speeds"]:
            ax.legend(fontsize=8)
    title = what if key in METRIC_AXES else key
    _label(ax, f"{title}\n(generation's best)", "generation", f"{key} [{unit}]" if unit else key)


def _shown_metrics(d: dict) -> list[str]:
    """Metric panels: every metric of the generation's best that is not zero throughout, except for the
    walking objective those in its first two panels or repeated (PLOT_HIDDEN)."""
    hidden = set(PLOT_HIDDEN) if "unpenalized" in d else set()
    shown = [k for k, series in d["metrics"].items() if k not in hidden
             and np.nan_to_num(np.concatenate(list(series.values()))).any()]  # fmt: skip
    order = list(METRIC_AXES)
    return sorted(shown, key=lambda k: (order.index(k) if k in order else len(order), k))


def _parameter_groups(d: dict) -> list[tuple[str | None, list[str]]]:
    """(unit, names) panels of the best parameters: by unit when the objective knows every name's."""
    units = {n: parameter_unit(n) for n in d["parameter_names"]}
    if not units or None in units.values():
        return [(None, d["parameter_names"])] if units else []
    return [(u, [n for n in units if units[n] == u]) for u in dict.fromkeys(units.values())]


def plot_sweep(sweep_dir, path=None) -> dict:
    """PNG of a sweep (default ``<sweep_dir>/plots.png``); returns the plotted data (``sweep_plot_data``).

    Panels (3 per row, 600 x 450 px each), one colour per run throughout, named in one legend above:
    the best fitness so far per generation (walking objective: without its penalties, each point
    marked by the penalties it carries), every candidate of each generation by outcome (no penalty,
    speed or balance penalty, failed simulation), the best parameters of each run (best/*.json; by
    unit for the walking objective), and each metric of the generation's best candidate that is not
    zero throughout, with its unit.
    """
    d = sweep_plot_data(sweep_dir)
    groups, metrics = _parameter_groups(d), _shown_metrics(d)
    rows = -(-(2 + len(groups) + len(metrics)) // SWEEP_COLUMNS)
    fig = Figure(figsize=(SWEEP_PANEL[0] * SWEEP_COLUMNS, SWEEP_PANEL[1] * rows), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, SWEEP_COLUMNS, squeeze=False).ravel()
    color = {r: colormaps["tab20"]((2 * i) % 20 + (i // 10) % 2) for i, r in enumerate(d["runs"])}  # dark hues first
    _fitness_panel(axes[0], d, color)
    _outcomes_panel(axes[1], d)
    for ax, (unit, names) in zip(axes[2:], groups):
        _parameter_panel(ax, d, color, names, unit)
    for ax, key in zip(axes[2 + len(groups) :], metrics):
        _metric_panel(ax, d, color, key)
    for ax in axes[2 + len(groups) + len(metrics) :]:
        ax.set_visible(False)
    handles = [Line2D([], [], color=color[r], marker="o", label=r) for r in d["runs"]]
    fig.legend(handles=handles, loc="outside upper center", ncol=min(len(handles), 4), fontsize=9, title="runs")
    save_figure(fig, Path(sweep_dir) / "plots.png" if path is None else path)
    return d
