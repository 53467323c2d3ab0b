"""Batched walks: N candidates, each with its controller parameters, commands and liquid.

``run_walks`` advances all candidates together with one kernel launch per
chunk of steps (split over the CPU cores) and returns per-candidate metrics
and, if asked, recordings at a frame rate for USD export and plots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from . import limits
from .balls import NO_BALLS, BallThrows, ball_arrays
from .controller_arrays import Controller
from .dynamics import forward_kinematics, quat_rotate
from .errors import UserError
from .kernels import dynamics_api
from .kernels import walk as K
from .kernels.walk_types import ROLE_STANCE_ANKLE, MetricArrays
from .liquid import NO_LIQUID, LiquidSchedule
from .model import Model
from .poses import standing_pose
from .recording import Recording, record_frames
from .runtime import prepare
from .schedule import Knots, Schedule, values_at
from .speed_window import last_window, window_speeds
from .walk_buffers import WalkBuffers, center_of_mass, joint_anchor


@dataclass(frozen=True)
class CommandSchedule(Schedule):
    """User commands over time: sagittal speed [m/s], coronal speed [m/s], step width [m], heading [rad]."""

    SIGNED: ClassVar[tuple[str, ...]] = ("speed", "coronal_speed", "heading")
    speed: Knots = ((0.0, 0.7),)
    coronal_speed: Knots = ((0.0, 0.0),)
    step_width: Knots = ((0.0, 0.1),)
    heading: Knots = ((0.0, 0.0),)


def initial_state(model: Model, ctrl: Controller, commands: list[CommandSchedule], n: int):
    """Start of every walk: the standing pose, rotating rigidly about the left (first stance) ankle so
    that the COM moves sideways at LATERAL_SPEED toward the stance foot (the sway of steady walking)
    plus the commanded coronal speed, and not forward; the stance foot stays (nearly) still.
    Returns (q0, qd0)."""
    q = standing_pose(model)
    fk = forward_kinematics(model, q)
    ankle = joint_anchor(model, fk, ctrl.arrays.role_body.numpy()[ROLE_STANCE_ANKLE, 0])[0]
    r = center_of_mass(model, fk)[0] - ankle
    v = np.zeros((n, 3))
    v[:, 0] = LATERAL_SPEED + values_at(commands, 0.0, n)[:, 1]
    omega = np.cross(r, v) / (r @ r)
    qd = np.zeros((n, model.nv))
    qd[:, 0:3] = np.cross(omega, q[0:3] - ankle)
    qd[:, 3:6] = quat_rotate(q[3:7] * np.array([1, -1, -1, -1]), omega)  # body frame
    return np.tile(q, (n, 1)), qd


LATERAL_SPEED = 0.15  # m/s toward the first stance foot: the COM, 0.1 m beside it, sways over it and back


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


def _batch_size(commands: list, liquids: list, throws: list, knot_values, params) -> int:
    """N: the longest list or the most rows of knot values and parameters."""
    rows = (1 if x is None else x.shape[0] for x in (knot_values, params))
    return max(len(commands), len(liquids), len(throws), *rows)


def start_walks(model: Model, controller: Controller, commands: list[CommandSchedule], liquids: list[LiquidSchedule],
                throws: list[BallThrows], knot_values: np.ndarray | None = None, params: np.ndarray | None = None,
                warmup: float | None = None, manual_swing: bool | None = None) -> WalkBuffers:  # fmt: skip
    """The buffers of N walks at their start, N and the arguments as in ``run_walks`` (lists repeat)."""
    n = _batch_size(commands, liquids, throws, knot_values, params)
    ctrl = controller.candidates(knot_values, params)
    if warmup is not None:
        ctrl.warmup = warmup
    if manual_swing is not None:
        ctrl.manual_swing = int(manual_swing)
    q0, qd0 = initial_state(model, controller, commands, n)
    period = min(math.lcm(len(commands), len(throws)), n)  # candidate i has ball row i % period
    first = np.array([t.first for t in throws])[np.arange(period) % len(throws)]  # first throw of each row [s]
    ball_rows = ball_arrays(throws, list(values_at(commands, first, period)[:, 0]))  # speeds then [m/s]
    return WalkBuffers.create(model, controller, ctrl, commands, liquids, ball_rows, q0, qd0)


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
    n = _batch_size(cmds, liqs, throws, knot_values, params)
    if not 0 <= duration < np.inf:
        raise UserError(f"duration: must be a finite number of seconds >= 0, got {duration}")
    limits.require_walk(n, duration, fps, max(t.count for t in throws), "walk")
    buf = start_walks(model, controller, cmds, liqs, throws, knot_values, params, warmup, manual_swing)
    dt = model.timestep
    total = int(round(duration / dt))
    samples = set(range(0, total, max(1, int(round(SAMPLE / dt))))) | {total}
    frames = {int(round(k / (fps * dt))) for k in range(int(duration * fps) + 1)} if fps else set()
    series, recorded = [], []
    done = 0
    for m in sorted(x for x in samples | frames if x <= total):
        if m > done:
            buf.advance(m - done, threads=threads)
            done = m
            if on_chunk:
                on_chunk(done * dt)
        if m in samples:
            series.append(_sample(buf, done * dt))
        if m in frames:
            recorded.append(_frame(buf, done * dt))
    result = WalkResult(metrics=_metric_dict(buf), series=_stack(series))
    if window is not None:
        result.metrics.update(window_speeds(*last_window(result.series, window)))
    if fps:
        each = [(cmds[i % len(cmds)], liqs[i % len(liqs)], throws[i % len(throws)]) for i in range(n)]
        result.recordings = _recordings(model, recorded, fps, each)
        result.frames = {k: np.array([getattr(r, k) for r in recorded]) for k in WalkFrame._fields if k != "balls"}
    return result


def _liquid_forces(data) -> tuple[np.ndarray, np.ndarray]:
    """Liquid forces on each candidate's character in its last step [N] (N,): the magnitude of the
    drag summed over the bodies, and the buoyancy's vertical component."""
    drag = data.body_drag.numpy()[..., 3:6].sum(1)
    buoy = data.body_buoyancy.numpy()[..., 3:6].sum(1)
    return np.linalg.norm(drag, axis=1), buoy[:, 1].copy()


def _sample(buf: WalkBuffers, t: float) -> dict:
    """Per-candidate quantities at time t for the series (cumulative distances, Delta, liquid forces)."""
    metrics, cs = buf.metrics, buf.cs
    drag, buoyancy = _liquid_forces(buf.data)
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


class WalkFrame(NamedTuple):
    """Every candidate at one recorded frame of ``run_walks``."""

    time: float  # [s]
    q: np.ndarray  # (N, nq)
    qd: np.ndarray  # (N, nv)
    balls: np.ndarray  # (N, nballs, 7): centre [m], then Warp's quaternion (x, y, z, w)
    target: np.ndarray  # (N, nb, 4): each joint's target (w, x, y, z) in its frame
    stance: np.ndarray  # (N,)
    drag_force: np.ndarray  # (N,) [N], as in the series
    buoyancy: np.ndarray  # (N,) [N]


def _frame(buf: WalkBuffers, t: float) -> WalkFrame:
    st = buf.state
    return WalkFrame(t, st.q.copy(), st.qd.copy(), np.concatenate([st.arrays.ball_pos.numpy(), st.arrays.ball_rot.numpy()], -1),
                     buf.cdata.body_target.numpy()[..., [3, 0, 1, 2]].copy(), buf.cs.stance.numpy().copy(),
                     *_liquid_forces(buf.data))  # fmt: skip


def _stack(series: list[dict]) -> dict[str, np.ndarray]:
    return {k: np.array([s[k] for s in series]) for k in series[0]} if series else {}


def require_window(duration: float, warmup: float, what: str) -> None:
    """UserError unless a walk of ``duration`` [s] lasts past its warm-up [s] (else its window is empty)."""
    if not duration > warmup:
        raise UserError(f"{what}: a walk of {duration:g} s ends within its warm-up ({warmup:g} s); "
                        "nothing would be measured")  # fmt: skip


def require_frame_rate(fps: float, dt: float, what: str) -> None:
    """UserError naming ``what`` unless 0 < ``fps`` <= 1 / dt [1/s]: recorded frames are physics steps, one at
    most per step."""
    if not 0 < fps <= 1.0 / dt:
        raise UserError(f"{what}: must be > 0 and at most one frame per physics step ({1.0 / dt:g}), got {fps:g}")


def _metric_dict(buf: WalkBuffers) -> dict[str, np.ndarray]:
    """Metrics of the candidates; the window means are NaN where the walk ended within its warm-up."""
    cs, state = buf.cs, buf.state
    m = {k: getattr(buf.metrics, k).numpy().copy() for k in MetricArrays.vars}
    m.update(window_speeds(m["distance"], m["desired_distance"], m["window_time"]))
    win = np.where(m["window_time"] > 0, m["window_time"], np.nan)
    m["mean_coronal_speed"] = m["coronal_distance"] / win
    m["mean_delta"] = m["delta_sum"] / win
    m["mean_torque_demand"] = m["torque_demand"] / win
    m["saturated_fraction"] = m["saturated_time"] / win
    m["mean_drag_force"] = m["drag_force"] / win
    m["mean_ground_force"] = m["ground_force"] / win
    m["steps"] = cs.steps.numpy().copy()
    m["delta"] = cs.delta.numpy().copy()
    m["failed"] = state.failed
    m["fell"] = m["fell"].astype(bool)
    m["sim_seconds"] = state.time.copy()
    m["curve_sagittal"] = cs.curve_sagittal.numpy().copy()
    return m


def _recordings(model, recorded: list[WalkFrame], fps, each) -> list[Recording]:
    """One Recording per candidate from the frames (time, q, qd, balls) taken during the walk."""
    times = np.array([r.time for r in recorded])
    q = np.array([r.q for r in recorded])
    balls = np.array([r.balls for r in recorded])
    recs = []
    for c, (_, liq, throw) in enumerate(each):
        extra = {}
        if throw.count:  # ball_rot is Warp's (x, y, z, w): reorder to (w, x, y, z)
            k = throw.count
            extra = dict(ball_pos=balls[:, c, :k, :3], ball_quat=balls[:, c, :k][..., [6, 3, 4, 5]],
                         ball_radius=np.full(k, throw.radius))  # fmt: skip
        recs.append(record_frames(model, times, q[:, c], fps, liquid_level=liq.at(times)[:, 0], **extra))
    return recs
