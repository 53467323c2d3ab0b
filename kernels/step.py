"""The simulation step of one candidate, and the kernel that advances many steps.

A step (semi-implicit Euler, dt = model.timestep):

    kinematics(q, qd)                   # poses, twists, inertias
    f_ext = liquid(t) + contacts(...) + balls(...)   # drag, buoyancy, added mass; ground; thrown balls
    tau = clamp(controller(...)) + soft_limits(q, qd)
    qdd = ABA(q, qd, tau, f_ext)        # M qdd = tau - C + J^T f_ext
    qd += dt qdd ; q = integrate(q, qd, dt)   # exponential map for rotations

Semi-implicit (symplectic) Euler is first order, costs one dynamics
evaluation per step and, unlike explicit Euler, keeps the energy of stiff
contact and PD springs bounded at dt = 5e-4 s. A candidate whose qdd is not
finite is flagged ``failed`` and frozen (its state is left as the last finite
one); the others are unaffected since each thread owns one candidate.
"""

import warp as wp

from .balls import eval_balls
from .contact import eval_ground_contacts
from .joints import joint_integrate, joint_limit_forces, joint_pd_forces
from .liquid import eval_liquid_forces
from .schedule import schedule_at
from .spatial import spvec
from .tree import eval_aba, eval_kinematics
from .types import BallArrays, DataArrays, JointControlArrays, LiquidArrays, ModelArrays, StateArrays

wp.set_module_options({"enable_backward": False})


@wp.func
def begin_step(
    cid: int, model: ModelArrays, liquid: LiquidArrays, balls: BallArrays, state: StateArrays, data: DataArrays
) -> wp.vec4d:
    """Kinematics and external forces (liquid, ground, thrown balls) of the current state; advances the balls.

    Returns the liquid (level, density, viscosity, C_d) at the current time.
    """
    eval_kinematics(cid, model, state.q, state.qd, data)
    origin = data.body_pos[cid, 0]
    for i in range(model.body_parent.shape[0]):
        data.body_fext[cid, i] = spvec()
    row = cid % liquid.knot_time.shape[0]
    liquid_now = schedule_at(state.time[cid], liquid.knot_time, liquid.knot_value, row)
    eval_liquid_forces(cid, model, data, origin, liquid_now, liquid.drag_model[row], liquid.added_mass[row])
    eval_ground_contacts(cid, model, state, data, origin)
    eval_balls(cid, model, balls, state, data, origin, liquid_now, liquid.drag_model[row], liquid.added_mass[row])
    return liquid_now


@wp.func
def eval_joint_dynamics(cid: int, model: ModelArrays, state: StateArrays, data: DataArrays) -> bool:
    """Clamp the actuator torques in data.tau, add joint limits and run ABA into data.qdd.

    Returns whether the torques and accelerations are finite.
    """
    nv = state.qd.shape[1]
    finite = bool(True)
    for k in range(nv):
        m = model.dof_tau_max[k]
        t = data.tau[cid, k]
        if not wp.isfinite(t):
            finite = False
        data.tau[cid, k] = wp.clamp(t, -m, m)
    for i in range(model.body_parent.shape[0]):
        joint_limit_forces(
            cid, model.body_jtype[i], state.q, state.qd, model.body_q_start[i], model.body_qd_start[i],
            model.body_axis0[i], model.body_axis1[i], model.dof_limit_lower, model.dof_limit_upper,
            model.limit_stiffness, model.limit_damping, data.tau,
        )  # fmt: skip
    eval_aba(cid, model, data.tau, data, data.qdd)
    for k in range(nv):
        if not wp.isfinite(data.qdd[cid, k]):
            finite = False
    return finite


@wp.func
def integrate_step(cid: int, model: ModelArrays, state: StateArrays, data: DataArrays):
    """Semi-implicit Euler by dt = model.timestep [s]: qd += dt data.qdd, then q and the time from qd."""
    dt = model.timestep
    for k in range(state.qd.shape[1]):
        state.qd[cid, k] = state.qd[cid, k] + dt * data.qdd[cid, k]
    for i in range(model.body_parent.shape[0]):
        joint_integrate(cid, model.body_jtype[i], state.q, state.qd, model.body_q_start[i], model.body_qd_start[i], dt)
    state.time[cid] = state.time[cid] + dt


@wp.func
def finish_step(cid: int, model: ModelArrays, state: StateArrays, data: DataArrays):
    """Clamp the actuator torques in data.tau, add joint limits, run ABA and integrate.

    A non-finite torque or acceleration flags the candidate failed and leaves its state untouched.
    """
    if not eval_joint_dynamics(cid, model, state, data):
        state.failed[cid] = 1
        return
    integrate_step(cid, model, state, data)


@wp.kernel
def simulate_joint_control(
    model: ModelArrays,
    liquid: LiquidArrays,
    balls: BallArrays,
    control: JointControlArrays,
    state: StateArrays,
    data: DataArrays,
    nsteps: int,
    cid_offset: int,
):
    """Advance each candidate by ``nsteps`` steps under joint-space commands (JointControlArrays)."""
    cid = wp.tid() + cid_offset
    tau_row = cid % control.ctrl_tau.shape[0]
    target_row = cid % control.ctrl_q_target.shape[0]
    gain_row = cid % control.ctrl_kp.shape[0]
    for s in range(nsteps):
        if state.failed[cid] != 0:
            return
        begin_step(cid, model, liquid, balls, state, data)
        for k in range(state.qd.shape[1]):
            data.tau[cid, k] = control.ctrl_tau[tau_row, k]
        for i in range(model.body_parent.shape[0]):
            joint_pd_forces(
                cid, model.body_jtype[i], state.q, state.qd, control.ctrl_q_target, target_row,
                model.body_q_start[i], model.body_qd_start[i], control.ctrl_kp, control.ctrl_kd, gain_row, data.tau,
            )  # fmt: skip
        finish_step(cid, model, state, data)
