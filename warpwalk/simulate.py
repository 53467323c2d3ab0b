"""Batched simulation under joint-space commands (SPEC section 9 ``simulate``).

All candidates advance together; one kernel launch advances every candidate
by a chunk of steps (no Python per step), split over the CPU cores.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from .errors import UserError
from .kernels import step as K
from .balls import NO_BALLS, ball_arrays
from .launch import launch
from .liquid import NO_LIQUID, LiquidSchedule, liquid_arrays
from .model import Model
from .state import State, make_data, make_joint_control


@dataclass
class SimResult:
    """Outcome of ``simulate``: final state and, if recorded, sampled trajectories."""

    q: np.ndarray  # final generalized coordinates (N, nq)
    qd: np.ndarray  # final generalized velocities (N, nv)
    failed: np.ndarray  # True where the state went non-finite and was frozen (N,)
    time: np.ndarray  # simulated time reached per candidate [s] (N,)
    contact_slide: np.ndarray  # accumulated anchor travel per contact point [m] (N, ncp)
    frames_time: np.ndarray  # sample times [s] (F,)
    frames_q: np.ndarray  # sampled q (F, N, nq), first frame = initial state
    frames_qd: np.ndarray  # sampled qd (F, N, nv)


def simulate(
    model: Model,
    q0,
    qd0=None,
    *,
    steps: int,
    tau=None,
    q_target=None,
    kp=0.0,
    kd=0.0,
    tau_fn: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    control_every: int = 1,
    record_every: int = 0,
    liquid: LiquidSchedule | list[LiquidSchedule] = NO_LIQUID,
    threads: int | None = None,
) -> SimResult:
    """Simulate N candidates for ``steps`` steps of model.timestep with ground contact.

    Generalized force per step: tau + kp (q_target - q) - kd qd, clamped to the
    actuator limits (the free root is unactuated), plus soft joint limits.
    ``tau`` (N|1, nv), ``q_target`` (N|1, nq), ``kp``/``kd`` scalars or (N|1, nv).
    ``tau_fn(t, q, qd) -> (N, nv)``, if given, replaces ``tau`` and is called
    every ``control_every`` steps (Python in the loop: for tests and scripts).
    ``record_every`` > 0 samples q, qd every that many steps. ``liquid``: one
    schedule for all candidates or one per candidate (default: none).
    """
    if steps < 0 or control_every < 1 or record_every < 0:
        raise UserError("simulate: steps >= 0, control_every >= 1 and record_every >= 0 required")
    state = State(model, q0, qd0)
    n = state.n
    data = make_data(model, n)
    if tau_fn is not None:
        tau = np.zeros((n, model.nv))
    control = make_joint_control(model, n, tau, q_target, kp, kd)
    fluid = liquid_arrays(liquid if isinstance(liquid, list) else [liquid])
    balls = ball_arrays([NO_BALLS], [0.0])
    chunk = steps if tau_fn is None else control_every
    if record_every:
        chunk = min(chunk, record_every) if tau_fn is None else np.gcd(chunk, record_every)
    chunk = max(1, chunk)
    frames_t, frames_q, frames_qd = [0.0], [state.q.copy()], [state.qd.copy()]
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        if tau_fn is not None and done % control_every == 0:
            t = np.asarray(tau_fn(done * model.timestep, state.q, state.qd), dtype=np.float64)
            if t.shape not in ((n, model.nv), (model.nv,)):
                raise UserError(f"tau_fn: expected shape ({n}, {model.nv}), got {t.shape}")
            control.ctrl_tau.assign(np.ascontiguousarray(np.broadcast_to(t, (n, model.nv))))
        launch(K.simulate_joint_control, n, [model.arrays, fluid, balls, control, state.arrays, data, k], threads=threads)
        done += k
        if record_every and done % record_every == 0:
            frames_t.append(done * model.timestep)
            frames_q.append(state.q.copy())
            frames_qd.append(state.qd.copy())
    return SimResult(
        q=state.q.copy(),
        qd=state.qd.copy(),
        failed=state.failed,
        time=state.time.copy(),
        contact_slide=state.arrays.contact_slide.numpy().copy(),
        frames_time=np.asarray(frames_t),
        frames_q=np.asarray(frames_q),
        frames_qd=np.asarray(frames_qd),
    )
