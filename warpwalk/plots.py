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

from .controller import load_controller_config
from .dynamics import forward_kinematics
from .errors import UserError
from .files import atomic_path, check_output_dir
from .model import Model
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


def _save(fig: Figure, path) -> None:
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
    "sample_time" (T,) [s], "sample_speed" and "desired_speed" (T,) [m/s] (means over each interval,
    see ``_rate``), "delta" (T,) [m], "drag" and "buoyancy" (T,) [N]; "curve_phase", "curve" (10,)
    the learned sagittal velocity curve [x desired speed]; "stick_frames" frame indices of the filmstrip.
    """
    if not result.frames:
        raise UserError("plot_walk: the walk has no frames; run it with fps")
    s, f, c = result.series, result.frames, candidate
    curve = result.metrics["curve_sagittal"][c]
    nframes = len(f["time"])
    return {
        "time": f["time"],
        "com_speed": com_sagittal_speed(model, f["q"][:, c], f["qd"][:, c]),
        **_leg_angles(model, f, c),
        "level": result.recordings[c].liquid_level,
        "sample_time": s["time"],
        "sample_speed": _rate(s["distance"][:, c], s["window_time"][:, c]),
        "desired_speed": _rate(s["desired_distance"][:, c], s["window_time"][:, c]),
        "delta": s["delta"][:, c],
        "drag": s["drag_force"][:, c],
        "buoyancy": s["buoyancy"][:, c],
        "curve_phase": np.linspace(0.0, 1.0, len(curve)),
        "curve": curve,
        "stick_frames": np.unique(np.linspace(0, nframes - 1, min(STICK_FRAMES, nframes)).round().astype(int)),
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
    side STICK_SPACING apart (each labelled with its time and pelvis z), with the liquid line."""
    parent = model.body_parent.numpy()
    child = np.flatnonzero(parent >= 0)
    colors = colormaps["viridis"](np.linspace(0.0, 0.9, len(frames)))
    for i, (k, color) in enumerate(zip(frames, colors)):
        zy = rec.body_pos[k][:, [2, 1]]
        pelvis_z = zy[0, 0]
        zy[:, 0] += i * STICK_SPACING - pelvis_z
        ax.add_collection(LineCollection(np.stack([zy[parent[child]], zy[child]], 1), colors=[color], lw=2))
        ax.plot(*zy.T, "o", color=color, ms=3)
        ax.text(i * STICK_SPACING, zy[:, 1].max() + 0.08, f"{rec.time[k]:.1f} s\nz = {pelvis_z:.2f} m",
                ha="center", fontsize=8)  # fmt: skip
        if rec.liquid_level[k] > 0:
            ax.plot(i * STICK_SPACING + np.array([-0.5, 0.5]) * STICK_SPACING, [rec.liquid_level[k]] * 2,
                    color="tab:blue", alpha=0.6)  # fmt: skip
    ax.axhline(0.0, color="k", lw=1)
    ax.set_xlim(-0.6 * STICK_SPACING, (len(frames) - 0.4) * STICK_SPACING)
    ax.set_ylim(-0.05, rec.body_pos[frames, :, 1].max() + 0.3)  # room for the labels
    ax.set_aspect("equal")


def plot_walk(model: Model, result: WalkResult, path, candidate: int = 0, delta_max: float | None = None) -> dict:
    """PNG of one candidate's walk (recorded with fps); returns the plotted data (``walk_plot_data``).

    Panels: COM sagittal speed vs desired, learned velocity curve, IPM offset Delta with its bounds
    ±delta_max [m] (default: the default controller's), liquid drag and buoyancy with the level,
    knee and hip-pitch targets vs actual, and a stick-figure filmstrip with the liquid line.
    """
    d = walk_plot_data(model, result, candidate)
    bound = load_controller_config().learning.delta_max if delta_max is None else delta_max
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
    ax.plot(d["sample_time"], d["drag"], color="C1", label="|drag|")
    ax.plot(d["sample_time"], d["buoyancy"], color="C2", label="buoyancy")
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
    ax = fig.add_subplot(grid[3, :])
    _filmstrip(ax, model, result.recordings[candidate], d["stick_frames"])
    xlabel = f"z [m] (each figure centred on its pelvis, {STICK_SPACING:g} m apart)"
    _label(ax, "Sagittal filmstrip (body CoMs; blue: liquid surface)", xlabel, "y [m]")
    _save(fig, path)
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


def sweep_plot_data(sweep_dir) -> dict:
    """The data ``plot_sweep`` draws: "runs" (names, run order), per run "generation" and "best" (best
    fitness so far, NaN while none) arrays over its generations, "metrics" {key: {run: array}} of
    each generation's best candidate (NaN where absent), and from best/*.json "parameter_names"
    (union, first seen) and "parameters" {run: values (P,), NaN for names the run lacks}."""
    d = Path(sweep_dir)
    by_run: dict[str, list[dict]] = {}
    for line in sorted(_history(d), key=lambda ln: (ln["run"], ln["generation"])):
        by_run.setdefault(line["name"], []).append(line)
    keys = sorted({k for lines in by_run.values() for ln in lines for k, v in ln["metrics"].items()
                   if not math.isnan(_number(v))})  # fmt: skip
    best = {}
    for p in sorted((d / "best").glob("[!.]*.json")):  # not the temporary files of an interrupted atomic write
        record = _read_json(p, p.read_text(), "best record")
        try:
            best[record["cell"]["name"]] = dict(zip(record["names"], record["values"]))
        except (KeyError, TypeError):
            raise UserError(f"{p}: not a best record (needs names, values and cell.name)") from None
    names = list(dict.fromkeys(n for values in best.values() for n in values))
    return {
        "runs": list(by_run),
        "generation": {r: np.array([ln["generation"] for ln in lines]) for r, lines in by_run.items()},
        "best": {r: np.array([_number(ln["best"]) for ln in lines]) for r, lines in by_run.items()},
        "metrics": {k: {r: np.array([_number(ln["metrics"].get(k)) for ln in lines]) for r, lines in by_run.items()}
                    for k in keys},  # fmt: skip
        "parameter_names": names,
        "parameters": {r: np.array([v.get(n, math.nan) for n in names], dtype=float) for r, v in best.items()},
    }


def plot_sweep(sweep_dir, path=None) -> dict:
    """PNG of a sweep (default ``<sweep_dir>/plots.png``); returns the plotted data (``sweep_plot_data``).

    Panels (3 per row, 600 x 450 px each): best fitness so far per generation (log scale when all
    positive), the best parameters of each run (best/*.json), and each numeric metric of the
    generation's best candidate; one colour per run throughout.
    """
    d = sweep_plot_data(sweep_dir)
    rows = -(-(2 + len(d["metrics"])) // SWEEP_COLUMNS)
    fig = Figure(figsize=(SWEEP_PANEL[0] * SWEEP_COLUMNS, SWEEP_PANEL[1] * rows), dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, SWEEP_COLUMNS, squeeze=False).ravel()
    color = {r: colormaps["tab20"]((2 * i) % 20 + (i // 10) % 2) for i, r in enumerate(d["runs"])}  # dark hues first
    ax = axes[0]
    for r in d["runs"]:
        ax.plot(d["generation"][r], d["best"][r], ".-", color=color[r], label=r)
    best = np.concatenate(list(d["best"].values()))
    finite = best[np.isfinite(best)]
    if finite.size and (finite > 0).all():
        ax.set_yscale("log")
    ax.legend(fontsize=7, ncol=1 + len(d["runs"]) // 10)
    _label(ax, "Best fitness so far", "generation", "fitness")
    ax = axes[1]
    for r, values in d["parameters"].items():
        ax.plot(values, ".-", color=color[r], label=r)
    names = d["parameter_names"]
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=8 if len(names) <= 20 else 6)
    _label(ax, "Best parameters per run", "parameter", "value")
    for ax, (key, series) in zip(axes[2:], d["metrics"].items()):
        for r in d["runs"]:
            ax.plot(d["generation"][r], series[r], ".-", color=color[r])
        _label(ax, f"{key} of the generation's best", "generation", key)
    for ax in axes[2 + len(d["metrics"]) :]:
        ax.set_visible(False)
    _save(fig, Path(sweep_dir) / "plots.png" if path is None else path)
    return d
