"""The walking controller's control step in SPEC 6's order, and the kernel that walks many steps.

Per control step of one candidate (the order of Cartwheel-3D's IKVMCController):

    walker    = sensing: COM, character frame, commands, liquid (walker.py)
    stance    = swap on swing-foot contact once phi > 0.5, or at phi = 1; then learning (learning.py)
    targets   = trajectories(phi) + stance-ankle balance feedback (trajectories.py)
    swing hip, knee = two-link IK to the swing-ankle target, manual or IPM + Delta (swing.py)
    T_j       = PD(target_j), bubbled up off the stance leg; += gravity compensation;
                += J_n^T F_vf (virtual force); hips by the SIMBICON rule (torques.py)
    tau       = S^T T
    metrics   = f_energ, f_acc, f_drag, speed window, falls (metrics.py)
"""

import warp as wp

from .learning import advance_phase, observe
from .metrics import target_acceleration, update_metrics
from .step import begin_step, finish_step
from .swing import compute_swing_ik, update_manual_weight
from .torques import (
    actuator_effort,
    add_gravity_compensation,
    add_virtual_force,
    apply_stance_hip_rule,
    compute_pd_torques,
    joint_torques_to_tau,
    torque_demand,
    virtual_force,
)
from .trajectories import compute_targets
from .spatial import ZERO
from .types import BallArrays, DataArrays, LiquidArrays, ModelArrays, StateArrays
from .walk_types import P_STEP_TIME, CommandArrays, ControllerArrays, ControllerDataArrays, ControllerStateArrays, MetricArrays
from .walker import in_window, make_walker, model_mass, param, set_stance

wp.set_module_options({"enable_backward": False})


@wp.func(inline=True)
def eval_walk_controller(
    cid: int, model: ModelArrays, ctrl: ControllerArrays, cmd: CommandArrays, cs: ControllerStateArrays,
    cdata: ControllerDataArrays, state: StateArrays, data: DataArrays, metrics: MetricArrays, liquid: wp.vec4d,
    drag_model: int,
):  # fmt: skip
    """One control step of candidate ``cid`` in ``liquid`` = (level, density, viscosity, C_d) of
    ``drag_model`` (after begin_step).

    Reads: model, ctrl, cmd, state (time, contact_slide), data (kinematics, contact and liquid forces).
    Writes: cs (phase, stance, learning), cdata (targets, joint torques, effort, demand, target_accel),
    data.tau, state.contact_slide (reset at a stance swap), metrics.max_stance_slip / unstable_steps.
    """
    w = make_walker(cid, model, ctrl, cmd, cs, state, data, liquid, drag_model)
    w = set_stance(w, ctrl, cs, data, advance_phase(w, model, ctrl, cs, state, data, metrics))
    update_manual_weight(w, model, ctrl, cs)
    compute_targets(w, model, ctrl, cdata)
    w.com_offset = compute_swing_ik(w, model, ctrl, cs, cdata, data)
    compute_pd_torques(w, model, ctrl, cdata, data)
    add_gravity_compensation(w, model, ctrl, cdata, data)
    hip_vf = add_virtual_force(w, model, ctrl, cdata, data, virtual_force(w, ctrl, model_mass(model)))
    apply_stance_hip_rule(w, model, ctrl, cdata, data, hip_vf)
    joint_torques_to_tau(cid, model, cdata, data)
    cdata.effort[cid] = actuator_effort(cid, model, data)
    cdata.demand[cid] = torque_demand(cid, model, data)
    dt = model.timestep
    observe(w, cs, dt)
    cs.phase[cid] = w.phase + dt / param(w, ctrl, P_STEP_TIME)
    acc = target_acceleration(w, ctrl, cs, cdata, dt)
    cdata.target_accel[cid] = ZERO
    if in_window(ctrl, state.time[cid], dt):
        cdata.target_accel[cid] = acc


@wp.kernel
def simulate_walk(
    model: ModelArrays,
    liquid: LiquidArrays,
    balls: BallArrays,
    ctrl: ControllerArrays,
    cmd: CommandArrays,
    cs: ControllerStateArrays,
    cdata: ControllerDataArrays,
    state: StateArrays,
    data: DataArrays,
    metrics: MetricArrays,
    nsteps: int,
    cid_offset: int,
):
    """Advance each candidate's walk by ``nsteps`` steps (stops at a fall or a non-finite state)."""
    cid = wp.tid() + cid_offset
    for s in range(nsteps):
        if state.failed[cid] != 0 or cs.fallen[cid] != 0:
            return
        liquid_now = begin_step(cid, model, liquid, balls, state, data)
        drag_model = liquid.drag_model[cid % liquid.knot_time.shape[0]]
        eval_walk_controller(cid, model, ctrl, cmd, cs, cdata, state, data, metrics, liquid_now, drag_model)
        finish_step(cid, model, state, data)
        update_metrics(cid, model, ctrl, cmd, cs, cdata, state, data, metrics)
