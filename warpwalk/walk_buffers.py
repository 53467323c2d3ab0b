"""The walk kernel's buffers for N candidates, beside ``State`` and ``make_data``: the controller's
state and scratch, the metrics, and ``WalkBuffers``, which holds them with the walk's inputs and
assembles the argument list of ``kernels/walk.py simulate_walk``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import warp as wp

from .dynamics import forward_kinematics, quat_rotate
from .kernels import walk as K
from .kernels.types import BallArrays, DataArrays, LiquidArrays
from .kernels.walk_types import (
    CURVE_KNOTS,
    NUM_ROLES,
    ROLE_SWING_ANKLE,
    CommandArrays,
    ControllerArrays,
    ControllerDataArrays,
    ControllerStateArrays,
    MetricArrays,
)
from .launch import launch
from .liquid import liquid_arrays
from .model import Model
from .runtime import DEVICE, clone_struct, make_struct, zeros
from .schedule import schedule_arrays, values_at
from .state import State, make_data


def joint_anchor(model: Model, fk: dict, body: int) -> np.ndarray:
    """World position of the joint between ``body`` and its parent [m] (N, 3), from ``forward_kinematics``."""
    parent = model.body_parent.numpy()[body]
    return fk["pos"][:, parent] + quat_rotate(fk["quat"][:, parent], model.body_anchor_parent.numpy()[body])


def center_of_mass(model: Model, fk: dict) -> np.ndarray:
    """Whole-character centre of mass [m] (N, 3), world, from ``forward_kinematics``."""
    mass = model.body_mass.numpy()
    return (fk["pos"] * mass[None, :, None]).sum(1) / mass.sum()


def make_controller_state(model: Model, controller, state: State, commands: list) -> ControllerStateArrays:
    """The controller's state at the start of the walks from ``state``: left stance at phase 0, the swing
    (right) ankle's offset from the COM in the character frame, velocity curves at the commands (``commands``:
    CommandSchedule per candidate, repeating)."""
    n = state.n
    _, first, pose_of = np.unique(state.q, axis=0, return_index=True, return_inverse=True)  # a few start poses
    fk = forward_kinematics(model, state.q[first])  # one row per pose
    pose_of = pose_of.reshape(-1)
    ankle = joint_anchor(model, fk, controller.arrays.role_body.numpy()[ROLE_SWING_ANKLE, 0])
    heading = 2 * np.arctan2(state.q[:, 5], state.q[:, 3])  # at the start the root is only turned about y
    off = (ankle - center_of_mass(model, fk))[pose_of]
    start = np.stack([np.cos(heading) * off[:, 0] - np.sin(heading) * off[:, 2], off[:, 1],
                      np.sin(heading) * off[:, 0] + np.cos(heading) * off[:, 2]], -1)  # fmt: skip
    vc = values_at(commands, 0.0, n)[:, 1]
    return make_struct(
        ControllerStateArrays,
        stance=zeros(n, wp.int32),
        phase=zeros(n, wp.float64),
        swing_start=wp.array(start, dtype=wp.vec3d, device=DEVICE),
        steps=zeros(n, wp.int32),
        curve_sagittal=wp.array(np.ones((n, CURVE_KNOTS)), dtype=wp.float64, device=DEVICE),
        curve_coronal=wp.array(np.repeat(vc[:, None], 2 * CURVE_KNOTS, 1), dtype=wp.float64, device=DEVICE),
        obs_sum=zeros((n, 2 * CURVE_KNOTS), wp.float64),
        obs_count=zeros((n, CURVE_KNOTS), wp.float64),
        prev_coronal_mean=wp.array(vc, dtype=wp.float64, device=DEVICE),
        step_speed_sum=zeros(n, wp.float64),
        step_duration=zeros(n, wp.float64),
        delta=zeros(n, wp.float64),
        prev_speed_error=zeros(n, wp.float64),
        unstable=zeros(n, wp.int32),
        unstable_run=zeros(n, wp.int32),
        stable_steps=zeros(n, wp.int32),
        prev_target=zeros((n, 2 * NUM_ROLES), wp.vec3d),
        target_age=zeros(n, wp.int32),
        manual_weight=zeros(n, wp.float64),
        fallen=zeros(n, wp.int32),
        mean_drag=zeros(n, wp.vec3d),
    )


def make_controller_data(model: Model, n: int) -> ControllerDataArrays:
    """The controller's per-step scratch for n candidates."""
    return make_struct(
        ControllerDataArrays,
        role_target=zeros((n, NUM_ROLES), wp.quatd),
        body_target=zeros((n, model.nb), wp.quatd),
        body_target_w=zeros((n, model.nb), wp.vec3d),
        body_frame=zeros((n, model.nb), wp.int32),
        joint_torque=zeros((n, model.nb), wp.vec3d),
        subtree_force=zeros((n, model.nb), wp.spatial_vectord),
        swing_target=zeros(n, wp.vec3d),
        effort=zeros(n, wp.float64),
        demand=zeros(n, wp.float64),
        target_accel=zeros(n, wp.float64),
    )


def make_metrics(n: int) -> MetricArrays:
    """Zeroed metrics of n walks (fall_time -1: not fallen)."""
    counts = ("fell", "unstable_steps")
    return make_struct(
        MetricArrays,
        **{k: zeros(n, wp.int32) for k in counts},
        **{k: zeros(n, wp.float64) for k in MetricArrays.vars if k not in counts and k != "fall_time"},
        fall_time=wp.array(np.full(n, -1.0), dtype=wp.float64, device=DEVICE),
    )


@dataclass
class WalkBuffers:
    """Everything ``simulate_walk`` reads and writes for N candidates, in its argument order."""

    model: Model
    liquid: LiquidArrays  # inputs, row cid % rows for candidate cid
    balls: BallArrays
    ctrl: ControllerArrays
    commands: CommandArrays
    cs: ControllerStateArrays  # advanced by the kernel
    cdata: ControllerDataArrays
    state: State
    data: DataArrays
    metrics: MetricArrays

    @classmethod
    def create(cls, model: Model, controller, ctrl: ControllerArrays, commands: list, liquids: list,
               balls: BallArrays, q0: np.ndarray, qd0: np.ndarray) -> WalkBuffers:  # fmt: skip
        """Buffers of walks from (q0, qd0) (N rows) with the controller's kernel arrays ``ctrl`` (see
        Controller.candidates), one CommandSchedule and LiquidSchedule per candidate (or shared), ``balls``."""
        state = State(model, q0, qd0, nballs=balls.ball_launch_time.shape[1])
        n = state.n
        return cls(
            model, liquid_arrays(liquids), balls, ctrl, schedule_arrays(commands, CommandArrays),
            make_controller_state(model, controller, state, commands), make_controller_data(model, n), state,
            make_data(model, n), make_metrics(n),
        )  # fmt: skip

    @property
    def n(self) -> int:
        return self.state.n

    def kernel_args(self) -> list:
        """simulate_walk's arguments before ``nsteps`` and ``cid_offset``."""
        return [self.model.arrays, self.liquid, self.balls, self.ctrl, self.commands, self.cs, self.cdata,
                self.state.arrays, self.data, self.metrics]  # fmt: skip

    def copy(self) -> WalkBuffers:
        """Buffers with their own copies of everything ``simulate_walk`` writes (the inputs are shared)."""
        return dataclasses.replace(
            self, cs=clone_struct(ControllerStateArrays, self.cs), cdata=clone_struct(ControllerDataArrays, self.cdata),
            state=self.state.copy(), data=clone_struct(DataArrays, self.data), metrics=clone_struct(MetricArrays, self.metrics),
        )  # fmt: skip

    def advance(self, steps: int, threads: int | None = None) -> None:
        """Walk every candidate ``steps`` physics steps (one launch split over ``threads``)."""
        launch(K.simulate_walk, self.n, [*self.kernel_args(), steps], threads=threads)
