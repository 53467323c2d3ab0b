"""Batched walks: N candidates, each with its controller parameters, commands and liquid.

``run_walks`` advances all candidates together with one kernel launch per
chunk of steps (split over the CPU cores) and returns per-candidate metrics
and, if asked, recordings at a frame rate for USD export and plots.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import warp as wp

from . import limits
from .balls import NO_BALLS, BallThrows, ball_arrays
from .controller import Controller
from .dynamics import forward_kinematics, quat_rotate
from .errors import UserError
from .kernels import dynamics_api
from .kernels import walk as K
from .kernels.walk_types import NUM_ROLES, CommandArrays, ControllerDataArrays, ControllerStateArrays, MetricArrays
from .launch import launch
from .liquid import NO_LIQUID, LiquidSchedule, liquid_arrays
from .model import Model
from .poses import standing_pose
from .recording import Recording, record_frames
from .runtime import DEVICE, prepare
from .schedule import Knots, Schedule, schedule_arrays
from .state import State, make_data

CURVE = 10


@dataclass(frozen=True)
class CommandSchedule(Schedule):
    """User commands over time: sagittal speed [m/s], coronal speed [m/s], step width [m], heading [rad]."""

    SIGNED: ClassVar[tuple[str, ...]] = ("speed", "coronal_speed", "heading")
    speed: Knots = ((0.0, 0.7),)
    coronal_speed: Knots = ((0.0, 0.0),)
    step_width: Knots = ((0.0, 0.1),)
    heading: Knots = ((0.0, 0.0),)


def _zeros(shape, dtype):
    return wp.zeros(shape, dtype=dtype, device=DEVICE)


def _struct(cls, **arrays):
    s = cls()
    for k, v in arrays.items():
        setattr(s, k, v)
    return s


def initial_state(model: Model, ctrl: Controller, commands: list[CommandSchedule], n: int):
    """Start of every walk: the standing pose, rotating rigidly about the left (first stance) ankle so
    that the COM moves sideways at LATERAL_SPEED toward the stance foot (the sway of steady walking)
    plus the commanded coronal speed, and not forward; the stance foot stays (nearly) still.
    Returns (q0, qd0)."""
    q = standing_pose(model)
    fk = forward_kinematics(model, q)
    mass = model.body_mass.numpy()
    com = (fk["pos"][0] * mass[:, None]).sum(0) / mass.sum()
    foot = ctrl.arrays.role_body.numpy()[11, 0]  # STANCE_Ankle at left stance
    parent = model.body_parent.numpy()[foot]
    ankle = fk["pos"][0, parent] + quat_rotate(fk["quat"][0, parent], model.body_anchor_parent.numpy()[foot])
    r = com - ankle
    qd = np.zeros((n, model.nv))
    for i in range(n):
        c = commands[i % len(commands)].at(0.0)
        v = np.array([LATERAL_SPEED + c[1], 0.0, 0.0])
        omega = np.cross(r, v) / (r @ r)
        qd[i, 0:3] = np.cross(omega, q[0:3] - ankle)
        qd[i, 3:6] = quat_rotate(q[3:7] * np.array([1, -1, -1, -1]), omega)  # body frame
    return np.tile(q, (n, 1)), qd


LATERAL_SPEED = 0.15  # m/s toward the first stance foot: the COM, 0.1 m beside it, sways over it and back


def _controller_state(model: Model, ctrl: Controller, state: State, commands: list[CommandSchedule]):
    n = state.n
    fk = forward_kinematics(model, state.q)
    rb = ctrl.arrays.role_body.numpy()
    right_ankle = rb[12, 0]  # SWING_Ankle at left stance
    parent = model.body_parent.numpy()[right_ankle]
    ankle = fk["pos"][:, parent] + quat_rotate(fk["quat"][:, parent], model.body_anchor_parent.numpy()[right_ankle])
    mass = model.body_mass.numpy()
    com = (fk["pos"] * mass[None, :, None]).sum(1) / mass.sum()
    heading = 2 * np.arctan2(state.q[:, 5], state.q[:, 3])  # at the start the root is only turned about y
    off = ankle - com
    start = np.stack([np.cos(heading) * off[:, 0] - np.sin(heading) * off[:, 2], off[:, 1],
                      np.sin(heading) * off[:, 0] + np.cos(heading) * off[:, 2]], -1)  # fmt: skip
    vc = np.array([(commands[i % len(commands)].at(0.0))[1] for i in range(n)])
    return _struct(
        ControllerStateArrays,
        stance=_zeros(n, wp.int32),
        phase=_zeros(n, wp.float64),
        swing_start=wp.array(start, dtype=wp.vec3d, device=DEVICE),
        steps=_zeros(n, wp.int32),
        curve_sagittal=wp.array(np.ones((n, CURVE)), dtype=wp.float64, device=DEVICE),
        curve_coronal=wp.array(np.repeat(vc[:, None], 2 * CURVE, 1), dtype=wp.float64, device=DEVICE),
        obs_sum=_zeros((n, 2 * CURVE), wp.float64),
        obs_count=_zeros((n, CURVE), wp.float64),
        prev_coronal_mean=wp.array(vc, dtype=wp.float64, device=DEVICE),
        step_speed_sum=_zeros(n, wp.float64),
        step_duration=_zeros(n, wp.float64),
        delta=_zeros(n, wp.float64),
        prev_speed_error=_zeros(n, wp.float64),
        unstable=_zeros(n, wp.int32),
        unstable_run=_zeros(n, wp.int32),
        stable_steps=_zeros(n, wp.int32),
        prev_target=_zeros((n, 2 * NUM_ROLES), wp.vec3d),
        target_age=_zeros(n, wp.int32),
        manual_weight=_zeros(n, wp.float64),
        fallen=_zeros(n, wp.int32),
        mean_drag=_zeros(n, wp.vec3d),
    )


def _controller_data(model: Model, n: int):
    return _struct(
        ControllerDataArrays,
        role_target=_zeros((n, NUM_ROLES), wp.quatd),
        body_target=_zeros((n, model.nb), wp.quatd),
        body_target_w=_zeros((n, model.nb), wp.vec3d),
        body_frame=_zeros((n, model.nb), wp.int32),
        joint_torque=_zeros((n, model.nb), wp.vec3d),
        subtree_force=_zeros((n, model.nb), wp.spatial_vectord),
        swing_target=_zeros(n, wp.vec3d),
        effort=_zeros(n, wp.float64),
        demand=_zeros(n, wp.float64),
        target_accel=_zeros(n, wp.float64),
    )


def _metrics(n: int):
    m = _struct(
        MetricArrays,
        **{k: _zeros(n, wp.int32) for k in ("fell", "unstable_steps")},
        **{k: _zeros(n, wp.float64) for k in (
            "max_stance_slip", "energy", "drag", "accel", "window_time", "distance", "coronal_distance",
            "desired_distance", "delta_sum", "torque_demand", "saturated_time")},  # fmt: skip
    )
    m.fall_time = wp.array(np.full(n, -1.0), dtype=wp.float64, device=DEVICE)
    return m


@dataclass
class WalkResult:
    """Outcome of ``run_walks``: per-candidate metrics (arrays of N) and optional recordings."""

    metrics: dict[str, np.ndarray]
    recordings: list[Recording] = field(default_factory=list)
    series: dict[str, np.ndarray] = field(default_factory=dict)  # every SAMPLE s: "time" (T,), per candidate (T, N)
    frames: dict[str, np.ndarray] = field(default_factory=dict)  # at fps: "time" (F,), "q" (F, N, nq),
    # "qd" (F, N, nv), "target" (F, N, nb, 4): each joint's target (w, x, y, z) in its frame, "stance" (F, N),
    # "drag_force", "buoyancy" (F, N) [N] as in the series


def _as_list(x) -> list:
    return x if isinstance(x, list) else [x]


SAMPLE = 0.25  # s between samples of the per-candidate series (speed windows, plots)


def load_walk_kernels() -> None:
    """Load every kernel a walk uses (compiling them on a first run), so that a timing taken
    afterwards measures the walk alone."""
    prepare(dynamics_api.compute_body_kinematics)
    prepare(K.simulate_walk)


def run_walks(
    model: Model,
    controller: Controller,
    *,
    duration: float,
    commands: CommandSchedule | list[CommandSchedule] = CommandSchedule(),
    liquid: LiquidSchedule | list[LiquidSchedule] = NO_LIQUID,
    balls: BallThrows | list[BallThrows] = NO_BALLS,
    knot_values: np.ndarray | None = None,
    params: np.ndarray | None = None,
    fps: float | None = None,
    window: float | None = None,
    warmup: float | None = None,
    manual_swing: bool | None = None,
    threads: int | None = None,
    on_chunk=None,
) -> WalkResult:
    """Walk N candidates for ``duration`` seconds from a standing pose.

    N is the largest of len(commands), len(liquid), len(balls) (lists),
    knot_values rows (N, nc, K) and params rows (N, NUM_PARAMS); shorter lists
    repeat. ``fps`` records every candidate at that frame rate (frame k at the
    physics step nearest k / fps). ``window``: the mean speed and speed error
    are measured over the last ``window`` seconds (default: after the
    controller's warm-up). ``warmup`` [s] and ``manual_swing`` override the
    controller file's. ``on_chunk(t)`` is called after each launch (progress).
    """
    if window is not None and not 0 < window < np.inf:
        raise UserError(f"window: must be a positive number of seconds, got {window}")
    cmds, liqs, throws = _as_list(commands), _as_list(liquid), _as_list(balls)
    rows = [1 if x is None else x.shape[0] for x in (knot_values, params)]
    n = max(len(cmds), len(liqs), len(throws), *rows)
    if not 0 <= duration < np.inf:
        raise UserError(f"duration: must be a finite number of seconds >= 0, got {duration}")
    limits.require_walk(n, duration, fps, max(t.count for t in throws), "walk")
    each = [(cmds[i % len(cmds)], liqs[i % len(liqs)], throws[i % len(throws)]) for i in range(n)]
    ctrl = controller.candidates(knot_values, params)
    if warmup is not None:
        ctrl.warmup = warmup
    if manual_swing is not None:
        ctrl.manual_swing = int(manual_swing)
    q0, qd0 = initial_state(model, controller, cmds, n)
    ball_rows = ball_arrays([t for _, _, t in each], [c.at(t.first)[0] for c, _, t in each])
    state = State(model, q0, qd0, nballs=ball_rows.ball_launch_time.shape[1])
    data = make_data(model, n)
    cs = _controller_state(model, controller, state, cmds)
    cd = _controller_data(model, n)
    metrics = _metrics(n)
    args = [model.arrays, liquid_arrays(liqs), ball_rows, ctrl, schedule_arrays(cmds, CommandArrays), cs, cd,
            state.arrays, data, metrics]  # fmt: skip
    dt = model.timestep
    total = int(round(duration / dt))
    samples = set(range(0, total, max(1, int(round(SAMPLE / dt))))) | {total}
    frames = {int(round(k / (fps * dt))) for k in range(int(duration * fps) + 1)} if fps else set()
    series, recorded = [], []
    done = 0
    for m in sorted(x for x in samples | frames if x <= total):
        if m > done:
            launch(K.simulate_walk, n, [*args, m - done], threads=threads)
            done = m
            if on_chunk:
                on_chunk(done * dt)
        if m in samples:
            series.append(_sample(metrics, cs, data, done * dt))
        if m in frames:
            recorded.append((done * dt, state.q.copy(), state.qd.copy(),
                             np.concatenate([state.arrays.ball_pos.numpy(), state.arrays.ball_rot.numpy()], -1),
                             cd.body_target.numpy()[..., [3, 0, 1, 2]].copy(), cs.stance.numpy().copy(),
                             *_liquid_forces(data)))  # fmt: skip
    result = WalkResult(metrics=_metric_dict(metrics, cs, state), series=_stack(series))
    if window is not None:
        _window_speed(result, window)
    if fps:
        result.recordings = _recordings(model, recorded, fps, each)
        result.frames = {k: np.array([r[i] for r in recorded]) for i, k in
                         ((0, "time"), (1, "q"), (2, "qd"), (4, "target"), (5, "stance"), (6, "drag_force"),
                          (7, "buoyancy"))}  # fmt: skip
    return result


def _liquid_forces(data) -> tuple[np.ndarray, np.ndarray]:
    """Liquid forces on each candidate's character in its last step [N] (N,): the magnitude of the
    drag summed over the bodies, and the buoyancy's vertical component."""
    drag = data.body_drag.numpy()[..., 3:6].sum(1)
    buoy = data.body_buoyancy.numpy()[..., 3:6].sum(1)
    return np.linalg.norm(drag, axis=1), buoy[:, 1].copy()


def _sample(metrics, cs, data, t) -> dict:
    """Per-candidate quantities at time t for the series (cumulative distances, Delta, liquid forces)."""
    drag, buoyancy = _liquid_forces(data)
    return {
        "time": t,
        "distance": metrics.distance.numpy().copy(),
        "desired_distance": metrics.desired_distance.numpy().copy(),
        "window_time": metrics.window_time.numpy().copy(),
        "delta": cs.delta.numpy().copy(),
        "steps": cs.steps.numpy().copy(),
        "max_stance_slip": metrics.max_stance_slip.numpy().copy(),
        "drag_force": drag,
        "buoyancy": buoyancy,
    }


def _stack(series: list[dict]) -> dict[str, np.ndarray]:
    return {k: np.array([s[k] for s in series]) for k in series[0]} if series else {}


def _window_speed(result: WalkResult, window: float) -> None:
    """Replace mean/desired speed and speed error by their values over the last ``window`` seconds."""
    s, m = result.series, result.metrics
    t = s["time"]
    k0 = int(np.searchsorted(t, t[-1] - window - 1e-9))
    _set_speeds(m, s["distance"][-1] - s["distance"][k0], s["desired_distance"][-1] - s["desired_distance"][k0],
                s["window_time"][-1] - s["window_time"][k0])  # fmt: skip


def _set_speeds(m: dict, distance, desired, span) -> None:
    """m's mean and desired sagittal speeds [m/s] and relative speed error from the distances [m]
    covered in ``span`` [s] after the warm-up (NaN where span is 0), and ``speed_window`` = span."""
    per = np.where(span > 0, span, np.nan)
    m["mean_speed"], m["desired_speed"] = distance / per, desired / per
    m["speed_error"] = np.abs(m["mean_speed"] - m["desired_speed"]) / np.maximum(np.abs(m["desired_speed"]), 1e-9)
    m["speed_window"] = np.asarray(span, float).copy()


def require_window(duration: float, warmup: float, what: str) -> None:
    """UserError unless a walk of ``duration`` [s] lasts past its warm-up [s] (else its window is empty)."""
    if not duration > warmup:
        raise UserError(f"{what}: a walk of {duration:g} s ends within its warm-up ({warmup:g} s); "
                        "nothing would be measured")  # fmt: skip


def require_frame_rate(fps: float, dt: float) -> None:
    """UserError unless 0 < ``fps`` <= 1 / dt [1/s]: recorded frames are physics steps, one at most per step."""
    if not 0 < fps <= 1.0 / dt:
        raise UserError(f"--fps: must be > 0 and at most one frame per physics step ({1.0 / dt:g}), got {fps:g}")


def _metric_dict(metrics, cs, state) -> dict[str, np.ndarray]:
    """Metrics of the candidates; the window means are NaN where the walk ended within its warm-up."""
    m = {k: getattr(metrics, k).numpy().copy() for k in MetricArrays.vars}
    _set_speeds(m, m["distance"], m["desired_distance"], m["window_time"])
    win = np.where(m["window_time"] > 0, m["window_time"], np.nan)
    m["mean_coronal_speed"] = m["coronal_distance"] / win
    m["mean_delta"] = m["delta_sum"] / win
    m["mean_torque_demand"] = m["torque_demand"] / win
    m["saturated_fraction"] = m["saturated_time"] / win
    m["steps"] = cs.steps.numpy().copy()
    m["delta"] = cs.delta.numpy().copy()
    m["failed"] = state.failed
    m["fell"] = m["fell"].astype(bool)
    m["sim_seconds"] = state.time.copy()
    m["curve_sagittal"] = cs.curve_sagittal.numpy().copy()
    return m


def _recordings(model, recorded, fps, each) -> list[Recording]:
    """One Recording per candidate from the frames (time, q, qd, balls) taken during the walk."""
    times = np.array([r[0] for r in recorded])
    q = np.array([r[1] for r in recorded])
    balls = np.array([r[3] for r in recorded])
    recs = []
    for c, (_, liq, throw) in enumerate(each):
        extra = {}
        if throw.count:  # ball_rot is Warp's (x, y, z, w): reorder to (w, x, y, z)
            k = throw.count
            extra = dict(ball_pos=balls[:, c, :k, :3], ball_quat=balls[:, c, :k][..., [6, 3, 4, 5]],
                         ball_radius=np.full(k, throw.radius))  # fmt: skip
        recs.append(record_frames(model, times, q[:, c], fps, liquid_level=liq.at(times)[:, 0], **extra))
    return recs
