"""Kernels that expose single controller stages for unit tests (one thread per test case)."""

import warp as wp

from warpwalk.kernels.controller import catmull_rom
from warpwalk.kernels.drag import liquid_drag_factor
from warpwalk.kernels.learning import end_of_step_learning
from warpwalk.kernels.spatial import ZERO, f64, quat, vec3
from warpwalk.kernels.step import begin_step
from warpwalk.kernels.swing import drag_narrowing, leg_ik
from warpwalk.kernels.torques import (
    add_gravity_compensation,
    add_virtual_force,
    apply_stance_hip_rule,
    joint_torques_to_tau,
    pelvis_drag_pitch,
)
from warpwalk.kernels.trajectories import compute_targets, curve
from warpwalk.kernels.types import BallArrays, DataArrays, LiquidArrays, ModelArrays, StateArrays
from warpwalk.kernels.walk_types import CommandArrays, ControllerArrays, ControllerDataArrays, ControllerStateArrays, MetricArrays
from warpwalk.kernels.walker import Walker, deep_heavy_weight, heavy_weight, level_weight, make_walker, param, set_stance

wp.set_module_options({"enable_backward": False})

STAGE_GRAVITY = wp.constant(0)
STAGE_VIRTUAL_FORCE = wp.constant(1)
STAGE_STANCE_HIP = wp.constant(2)


@wp.kernel
def probe_curve(
    phases: wp.array3d(dtype=f64), values: wp.array3d(dtype=f64), n: int, query: wp.array(dtype=f64), out: wp.array(dtype=f64)
):
    """catmull_rom of curve 0 of row 0 at each query phase."""
    i = wp.tid()
    out[i] = catmull_rom(query[i], phases, values, 0, 0, n)


@wp.kernel
def probe_controller_curve(
    ctrl: ControllerArrays, c: int, speed: wp.array(dtype=f64), level: wp.array(dtype=f64), phase: wp.array(dtype=f64),
    out: wp.array(dtype=f64),
):
    """curve (the state combiner's blend when the controller has variants) of component c at each
    (desired speed [m/s], liquid level [m], phase)."""
    i = wp.tid()
    w = Walker()
    w.row = 0
    w.command = wp.vec4d(speed[i], f64(0.0), f64(0.0), f64(0.0))
    w.level = level[i]
    out[i] = curve(w, ctrl, c, phase[i])


@wp.kernel
def probe_liquid_sets(
    ctrl: ControllerArrays, liquid: wp.array(dtype=wp.vec4d), drag_model: wp.array(dtype=int), k: int, c: int,
    phase: wp.array(dtype=f64), speed: wp.array(dtype=f64), factor: wp.array(dtype=f64), weight: wp.array(dtype=f64), deep: wp.array(dtype=f64),
    deep_heavy: wp.array(dtype=f64), value: wp.array(dtype=f64), curve_value: wp.array(dtype=f64),
):  # fmt: skip
    """For each (liquid, drag model, phase): liquid_drag_factor, the heavy, deep and deep-heavy sets' weights
    (as make_walker), scalar k (param) and curve c at the phase, at the desired sagittal speed."""
    i = wp.tid()
    w = Walker()
    w.cid = 0
    w.row = 0
    w.level = liquid[i][0]
    w.heavy = heavy_weight(ctrl, liquid[i], drag_model[i])
    w.deep = level_weight(liquid[i], ctrl.deep_level_low, ctrl.deep_level_high)
    w.command = wp.vec4d(speed[i], ZERO, ZERO, ZERO)
    w.deep_heavy = deep_heavy_weight(ctrl, liquid[i], w.heavy, speed[i])
    factor[i] = liquid_drag_factor(liquid[i], drag_model[i])
    weight[i] = w.heavy
    deep[i] = w.deep
    deep_heavy[i] = w.deep_heavy
    value[i] = param(w, ctrl, k)
    curve_value[i] = curve(w, ctrl, c, phase[i])


@wp.kernel
def probe_drag_terms(
    ctrl: ControllerArrays, heading: wp.array(dtype=quat), drag_accel: wp.array(dtype=vec3), g_eff: wp.array(dtype=f64),
    narrowing: wp.array(dtype=f64), pitch: wp.array(dtype=f64),
):  # fmt: skip
    """drag_narrowing and pelvis_drag_pitch for each (character frame, step-averaged drag per unit mass
    [m/s^2], apparent gravity [m/s^2])."""
    i = wp.tid()
    w = Walker()
    w.cid = 0
    w.char_rot = heading[i]
    w.drag_accel = drag_accel[i]
    w.g_eff = g_eff[i]
    narrowing[i] = drag_narrowing(w, ctrl)
    pitch[i] = pelvis_drag_pitch(w, ctrl)


@wp.kernel
def probe_leg_ik(
    model: ModelArrays, thigh: int, shank: int, foot: int, hip: wp.array(dtype=vec3), target: wp.array(dtype=vec3),
    normal: wp.array(dtype=vec3), rot_out: wp.array(dtype=quat), angle_out: wp.array(dtype=f64),
):  # fmt: skip
    """leg_ik for each (hip, target, normal) triple: world thigh orientation and knee angle."""
    i = wp.tid()
    r, a = leg_ik(model, thigh, shank, foot, hip[i], target[i], normal[i])
    rot_out[i] = r
    angle_out[i] = a


@wp.kernel
def probe_stage(
    model: ModelArrays, liquid: LiquidArrays, balls: BallArrays, ctrl: ControllerArrays, cmd: CommandArrays,
    cs: ControllerStateArrays, cdata: ControllerDataArrays, state: StateArrays, data: DataArrays, stage: int, stance: int,
    force: vec3, hip_out: wp.array(dtype=vec3), cid_offset: int,
):  # fmt: skip
    """One controller stage on the current state with the given stance, joint torques -> data.tau.

    STAGE_GRAVITY: gravity compensation alone; STAGE_VIRTUAL_FORCE: ``force`` mapped by the
    virtual-force Jacobian (its stance-hip part in hip_out); STAGE_STANCE_HIP: the stance-hip
    rule on the joint torques already in cdata.joint_torque, toward the trajectories' pelvis target
    (hip_out: the pelvis PD torque).
    """
    cid = wp.tid() + cid_offset
    liquid_now = begin_step(cid, model, liquid, balls, state, data)
    drag_model = liquid.drag_model[cid % liquid.knot_time.shape[0]]
    w = make_walker(cid, model, ctrl, cmd, cs, state, data, liquid_now, drag_model)
    w = set_stance(w, ctrl, cs, data, stance)
    if stage != STAGE_STANCE_HIP:
        for i in range(model.body_parent.shape[0]):
            cdata.joint_torque[cid, i] = vec3(f64(0.0), f64(0.0), f64(0.0))
    if stage == STAGE_GRAVITY:
        add_gravity_compensation(w, model, ctrl, cdata, data)
    if stage == STAGE_VIRTUAL_FORCE:
        hip_out[cid] = add_virtual_force(w, model, ctrl, cdata, data, force)
    if stage == STAGE_STANCE_HIP:
        compute_targets(w, model, ctrl, cdata)
        hip_out[cid] = apply_stance_hip_rule(w, model, ctrl, cdata, data, vec3(f64(0.0), f64(0.0), f64(0.0)))
    joint_torques_to_tau(cid, model, cdata, data)


@wp.kernel
def probe_learning(
    ctrl: ControllerArrays,
    cmd: CommandArrays,
    cs: ControllerStateArrays,
    metrics: MetricArrays,
    counted: int,
    cid_offset: int,
):
    """end_of_step_learning on the observations already in cs (commands: their first knot), the step in the
    metrics window when ``counted`` is not 0."""
    cid = wp.tid() + cid_offset
    w = Walker()
    w.cid = cid
    w.stance = cs.stance[cid]
    w.command = cmd.knot_value[cid % cmd.knot_value.shape[0], 0]
    end_of_step_learning(w, ctrl, cs, metrics, counted != 0)
