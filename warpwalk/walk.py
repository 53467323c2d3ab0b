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

from .controller import Controller
from .dynamics import forward_kinematics
from .kernels import walk as K
from .kernels.walk_types import NUM_ROLES, CommandArrays, ControllerDataArrays, ControllerStateArrays, MetricArrays
from .launch import launch
from .liquid import NO_LIQUID, LiquidSchedule, liquid_arrays
from .model import Model
from .poses import standing_pose
from .recording import Recording
from .runtime import DEVICE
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


def _rotate(quat_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, u = quat_wxyz[..., :1], quat_wxyz[..., 1:]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def initial_state(model: Model, ctrl: Controller, commands: list[CommandSchedule], n: int):
    """Start of every walk: the standing pose, rotating rigidly about the left (first stance) ankle so
    that the COM moves at the commanded speed forward and at ``lateral_speed`` toward the stance foot,
    the sway of steady walking; the stance foot stays (nearly) still. Returns (q0, qd0)."""
    q = standing_pose(model)
    fk = forward_kinematics(model, q)
    mass = model.body_mass.numpy()
    com = (fk["pos"][0] * mass[:, None]).sum(0) / mass.sum()
    foot = ctrl.arrays.role_body.numpy()[11, 0]  # STANCE_Ankle at left stance
    parent = model.body_parent.numpy()[foot]
    ankle = fk["pos"][0, parent] + _rotate(fk["quat"][0, parent], model.body_anchor_parent.numpy()[foot])
    r = com - ankle
    qd = np.zeros((n, model.nv))
    for i in range(n):
        c = commands[i % len(commands)].at(0.0)
        v = np.array([LATERAL_SPEED + c[1], 0.0, START_SPEED_FRACTION * c[0]])
        omega = np.cross(r, v) / (r @ r)
        qd[i, 0:3] = np.cross(omega, q[0:3] - ankle)
        qd[i, 3:6] = _rotate(q[3:7] * np.array([1, -1, -1, -1]), omega)  # body frame
    return np.tile(q, (n, 1)), qd


START_SPEED_FRACTION = 0.0  # of the commanded speed at t = 0
LATERAL_SPEED = 0.15  # m/s toward the first stance foot: the COM, 0.1 m beside it, sways over it and back


def _controller_state(model: Model, ctrl: Controller, state: State, commands: list[CommandSchedule]):
    n = state.n
    fk = forward_kinematics(model, state.q)
    rb = ctrl.arrays.role_body.numpy()
    right_ankle = rb[12, 0]  # SWING_Ankle at left stance
    parent = model.body_parent.numpy()[right_ankle]
    a = model.body_anchor_parent.numpy()[right_ankle]
    w, x, y, z = fk["quat"][:, parent].T
    u = np.stack([x, y, z], -1)
    t = 2 * np.cross(u, a)
    ankle = fk["pos"][:, parent] + a + w[:, None] * t + np.cross(u, t)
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
    )


def _metrics(n: int):
    m = _struct(
        MetricArrays,
        **{k: _zeros(n, wp.int32) for k in ("fell", "unstable_steps")},
        **{k: _zeros(n, wp.float64) for k in (
            "max_stance_slip", "energy", "drag", "accel", "window_time", "distance", "coronal_distance",
            "desired_distance", "delta_sum")},  # fmt: skip
    )
    m.fall_time = wp.array(np.full(n, -1.0), dtype=wp.float64, device=DEVICE)
    return m


@dataclass
class WalkResult:
    """Outcome of ``run_walks``: per-candidate metrics (arrays of N) and optional recordings."""

    metrics: dict[str, np.ndarray]
    recordings: list[Recording] = field(default_factory=list)
    series: dict[str, np.ndarray] = field(default_factory=dict)  # per-frame curves (F, N) for plots


def _as_list(x, n):
    return x if isinstance(x, list) else [x]


def run_walks(
    model: Model,
    controller: Controller,
    *,
    duration: float,
    commands: CommandSchedule | list[CommandSchedule] = CommandSchedule(),
    liquid: LiquidSchedule | list[LiquidSchedule] = NO_LIQUID,
    knot_values: np.ndarray | None = None,
    params: np.ndarray | None = None,
    fps: float | None = None,
    threads: int | None = None,
    on_chunk=None,
) -> WalkResult:
    """Walk N candidates for ``duration`` seconds from a standing pose.

    N is the largest of len(commands), len(liquid) (lists), knot_values rows
    (N, nc, K) and params rows (N, NUM_PARAMS); shorter lists repeat. ``fps`` records every candidate at
    that frame rate (frame k at the physics step nearest k / fps).
    ``on_chunk(t)`` is called after each launch (progress display).
    """
    cmds, liqs = _as_list(commands, 0), _as_list(liquid, 0)
    rows = [1 if x is None else x.shape[0] for x in (knot_values, params)]
    n = max(len(cmds), len(liqs), *rows)
    ctrl = controller.candidates(knot_values, params)
    q0, qd0 = initial_state(model, controller, cmds, n)
    state = State(model, q0, qd0)
    data = make_data(model, n)
    cs = _controller_state(model, controller, state, cmds)
    cd = _controller_data(model, n)
    metrics = _metrics(n)
    cmd_arrays = schedule_arrays(cmds, CommandArrays)
    fluid = liquid_arrays(liqs)
    dt = model.timestep
    total = int(round(duration / dt))
    if fps:
        marks = sorted({int(round(k / (fps * dt))) for k in range(int(duration * fps) + 1)} | {total})
    else:
        chunk = max(1, int(round(0.5 / dt)))
        marks = list(range(0, total, chunk)) + [total]
    marks = [m for m in marks if m <= total]
    frames_q, frames_qd, frames_t = [], [], []
    done = 0
    for m in marks:
        if m > done:
            launch(K.simulate_walk, n, [model.arrays, fluid, ctrl, cmd_arrays, cs, cd, state.arrays, data, metrics, m - done],
                   threads=threads)  # fmt: skip
            done = m
            if on_chunk:
                on_chunk(done * dt)
        if fps:
            frames_t.append(done * dt)
            frames_q.append(state.q.copy())
            frames_qd.append(state.qd.copy())
    result = WalkResult(metrics=_metric_dict(metrics, cs, state, n, duration))
    if fps:
        result.recordings, result.series = _recordings(model, np.array(frames_t), np.array(frames_q), np.array(frames_qd),
                                                       fps, cmds, liqs, n)  # fmt: skip
    return result


def _metric_dict(metrics, cs, state, n, duration) -> dict[str, np.ndarray]:
    m = {k: getattr(metrics, k).numpy().copy() for k in MetricArrays.vars}
    win = np.maximum(m["window_time"], 1e-12)
    m["mean_speed"] = m["distance"] / win
    m["mean_coronal_speed"] = m["coronal_distance"] / win
    m["desired_speed"] = m["desired_distance"] / win
    m["speed_error"] = np.abs(m["mean_speed"] - m["desired_speed"]) / np.maximum(np.abs(m["desired_speed"]), 1e-9)
    m["mean_delta"] = m["delta_sum"] / win
    m["steps"] = cs.steps.numpy().copy()
    m["delta"] = cs.delta.numpy().copy()
    m["failed"] = state.failed
    m["fell"] = m["fell"].astype(bool)
    m["sim_seconds"] = state.time.copy()
    return m


def _recordings(model, times, q, qd, fps, cmds, liqs, n):
    recs, speed = [], []
    mass = model.body_mass.numpy()
    for c in range(n):
        fk = forward_kinematics(model, q[:, c], qd[:, c])
        level = liqs[c % len(liqs)].at(times)[:, 0]
        recs.append(Recording(fps=fps, time=times, body_pos=fk["pos"], body_quat=fk["quat"], liquid_level=level))
        speed.append((fk["vel"] * mass[None, :, None]).sum(1) / mass.sum())
    com_vel = np.stack(speed, 1)  # (F, N, 3), world
    desired = np.stack([cmds[c % len(cmds)].at(times)[:, 0] for c in range(n)], 1)
    return recs, {"time": times, "com_velocity": com_vel, "desired_speed": desired}
