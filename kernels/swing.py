"""Swing foot (SPEC 6.7, 6.8): its target by the inverted pendulum (IPM) or the manual trajectory,
and the two-link IK of the swing hip and knee toward it. World frame y up [m]."""

import warp as wp

from .controller import frame_rotation, ipm_step_offset, signed_angle, swing_blend, two_link_knee
from .spatial import HALF, ONE, ZERO, f64, quat_rotvec, vec3
from .types import DataArrays, ModelArrays
from .walk_types import (
    P_IPM_CORONAL,
    P_IPM_SAGITTAL,
    P_IPM_SHORTENING,
    P_STEP_NARROWING,
    P_STEP_TIME,
    P_SWING_PLANE,
    ROLE_STANCE_ANKLE,
    ROLE_SWING_ANKLE,
    ROLE_SWING_HIP,
    ROLE_SWING_KNEE,
    ControllerArrays,
    ControllerDataArrays,
    ControllerStateArrays,
)
from .trajectories import curve
from .walker import Walker, joint_anchor, param, sagittal_drag_accel

wp.set_module_options({"enable_backward": False})

CALM_SPEED_ERROR = wp.constant(f64(0.1))  # coronal speed error below which the step width is kept fully [m/s]
CALM_SPEED_BAND = wp.constant(f64(0.2))  # ... fading to none over this band above it [m/s]
IK_LOOKAHEAD = wp.constant(f64(0.001))  # time ahead of the second IK that gives the desired rates [s]
MANUAL_SLEW_STEPS = wp.constant(f64(0.1))  # manual/IPM switch slewed over this fraction of a step


@wp.func
def drag_narrowing(w: Walker, ctrl: ControllerArrays) -> f64:
    """Factor in (0, 1] of the step width: 1 / (1 + s^4), s the step-averaged sagittal drag over the
    apparent weight in units of ``liquid.narrowing_drag`` (1 where that is 0)."""
    halving = param(w, ctrl, P_STEP_NARROWING)
    if halving <= ZERO:
        return ONE
    s = wp.abs(sagittal_drag_accel(w)) / (w.g_eff * halving)  # g_eff >= 0.2 g (apparent_gravity)
    return ONE / (ONE + (s * s) * (s * s))


@wp.func(inline=True)
def swing_ankle_target(
    w: Walker, ctrl: ControllerArrays, cs: ControllerStateArrays, phase: f64, com: vec3, hip: vec3, stance_foot_y: f64,
):  # fmt: skip
    """World target of the swing ankle at ``phase`` for a COM at ``com`` and the swing hip at ``hip``,
    and the desired coronal COM offset from the stance foot [m].

    IPM (character frame, relative to the COM): sagittal f_s d(v_z) - V_d / s + Delta,
    coronal f_c d(v_x) blended toward half the step width (narrowed by drag_narrowing while the
    coronal speed is calm); each bounded by
    step_limit * leg_length. Manual: offsets ahead of / outward of the swing hip.
    Both ends of the horizontal blend (see swing_blend) are offsets from the current COM in
    the character frame (Cartwheel-3D's initialStep and IPM step), so the foot is placed
    relative to where the body is; the height follows the swing curve.
    Reads cs.delta, cs.manual_weight, cs.swing_start.
    """
    cid = w.cid
    g = w.g_eff
    h = wp.abs(com[1] - stance_foot_y)
    lim = ctrl.step_limit * ctrl.leg_length
    sz = param(w, ctrl, P_IPM_SAGITTAL) * ipm_step_offset(w.v[2], h, g) - w.command[0] / param(w, ctrl, P_IPM_SHORTENING)
    sz = wp.clamp(sz + cs.delta[cid], -lim, lim)
    sx = param(w, ctrl, P_IPM_CORONAL) * ipm_step_offset(w.v[0] - w.command[1], h, g)
    # step width (after Cartwheel's adjustCoronalStepLocation): while the coronal speed is near its
    # command, place the foot half the width outward of the COM and keep the COM there; narrowed as
    # the liquid's drag grows (its yaw moment about the stance foot grows with the width)
    half_width = HALF * w.command[2] * w.side
    narrow = half_width * drag_narrowing(w, ctrl)
    calm = ONE - wp.clamp((wp.abs(w.v[0] - w.command[1]) - CALM_SPEED_ERROR) / CALM_SPEED_BAND, ZERO, ONE)
    sx = wp.clamp(calm * narrow + (ONE - calm) * (sx + half_width), -lim, lim)
    ipm = com + wp.quat_rotate(w.char_rot, vec3(sx, ZERO, sz))
    off = vec3(
        w.side * curve(w, ctrl, ctrl.swing_coronal_comp, phase), ZERO, curve(w, ctrl, ctrl.swing_sagittal_comp, phase)
    )
    manual = hip + wp.quat_rotate(w.char_rot, off)
    mw = cs.manual_weight[cid]
    # the start position moves with the COM: its offset from the COM at the start of the step
    start = com + wp.quat_rotate(w.char_rot, cs.swing_start[cid])
    p = swing_blend(phase, start, mw * manual + (ONE - mw) * ipm)
    return vec3(p[0], curve(w, ctrl, ctrl.swing_height_comp, phase), p[2]), calm * narrow


@wp.func
def leg_ik(model: ModelArrays, thigh: int, shank: int, foot: int, hip: vec3, target: vec3, normal: vec3):
    """Two-link IK of a leg: world thigh orientation and knee angle [rad] putting the ankle at ``target``
    with the knee axis along ``normal`` (projected orthogonal to the hip-ankle line)."""
    u_thigh = model.body_anchor_parent[shank] - model.body_anchor_child[thigh]
    u_shank = model.body_anchor_parent[foot] - model.body_anchor_child[shank]
    knee, reached = two_link_knee(hip, target, normal, wp.length(u_thigh), wp.length(u_shank))
    line = wp.normalize(target - hip)
    n = wp.normalize(normal - wp.dot(normal, line) * line)
    axis = model.body_axis0[shank]
    rot = frame_rotation(knee - hip, n, u_thigh, axis)
    angle = signed_angle(knee - hip, reached - knee, n) - signed_angle(u_thigh, u_shank, axis)
    return rot, angle


@wp.func
def update_manual_weight(w: Walker, model: ModelArrays, ctrl: ControllerArrays, cs: ControllerStateArrays):
    """Manual swing target while ascending (COM vertical velocity > 0) and stable, else IPM (SPEC 6.7);
    the switch is slewed over MANUAL_SLEW_STEPS of a step. Reads cs.unstable; writes cs.manual_weight."""
    cid = w.cid
    goal = ZERO
    if ctrl.manual_swing != 0 and cs.unstable[cid] == 0 and w.com_vel[1] > ZERO:
        goal = ONE
    rate = model.timestep / (MANUAL_SLEW_STEPS * param(w, ctrl, P_STEP_TIME))
    cs.manual_weight[cid] = cs.manual_weight[cid] + wp.clamp(goal - cs.manual_weight[cid], -rate, rate)


@wp.func(inline=True)
def compute_swing_ik(
    w: Walker, model: ModelArrays, ctrl: ControllerArrays, cs: ControllerStateArrays, cdata: ControllerDataArrays,
    data: DataArrays,
) -> f64:  # fmt: skip
    """Swing hip and knee targets (and desired rates) from IK to the swing-ankle target.

    Reads: data (poses, twists), cs (see swing_ankle_target).
    Writes: cdata.swing_target, cdata.body_target / body_target_w / body_frame of the swing thigh and shank.
    Returns the desired coronal COM offset from the stance foot [m].
    """
    cid = w.cid
    thigh = ctrl.role_body[ROLE_SWING_HIP, w.stance]
    shank = ctrl.role_body[ROLE_SWING_KNEE, w.stance]
    foot = ctrl.role_body[ROLE_SWING_ANKLE, w.stance]
    stance_foot = ctrl.role_body[ROLE_STANCE_ANKLE, w.stance]
    pelvis_rot = data.body_rot[cid, 0]
    hip = joint_anchor(cid, data, thigh)
    hip_vel = wp.spatial_bottom(data.body_twist[cid, 0]) + wp.cross(wp.spatial_top(data.body_twist[cid, 0]), hip - w.origin)
    foot_y = data.body_pos[cid, stance_foot][1]
    # knee axis in the character (heading) frame, turned about the vertical by the (mirrored)
    # swing-plane angle: the swing foot keeps pointing along the heading when the pelvis twists
    plane = wp.quat_from_axis_angle(vec3(ZERO, ONE, ZERO), w.side * param(w, ctrl, P_SWING_PLANE))
    normal = wp.quat_rotate(w.char_rot * plane, model.body_axis0[shank])
    target, com_offset = swing_ankle_target(w, ctrl, cs, w.phase, w.com, hip, foot_y)
    cdata.swing_target[cid] = target
    thigh_rot, knee = leg_ik(model, thigh, shank, foot, hip, target, normal)
    # desired rates: the same IK a short time ahead (COM and hip moving, phase advancing)
    dt = IK_LOOKAHEAD
    t_ahead = param(w, ctrl, P_STEP_TIME)
    target2, off2 = swing_ankle_target(
        w, ctrl, cs, wp.min(w.phase + dt / t_ahead, ONE), w.com + w.com_vel * dt, hip + hip_vel * dt, foot_y
    )
    thigh_rot2, knee2 = leg_ik(model, thigh, shank, foot, hip + hip_vel * dt, target2, normal)
    lim = ctrl.ik_velocity_limit
    omega_thigh = quat_rotvec(thigh_rot2 * wp.quat_inverse(thigh_rot)) / dt - wp.spatial_top(data.body_twist[cid, 0])
    omega_thigh = vec3(
        wp.clamp(omega_thigh[0], -lim, lim), wp.clamp(omega_thigh[1], -lim, lim), wp.clamp(omega_thigh[2], -lim, lim)
    )
    knee_rate = wp.clamp((knee2 - knee) / dt, -lim, lim)
    cdata.body_target[cid, thigh] = wp.quat_inverse(pelvis_rot) * thigh_rot
    cdata.body_frame[cid, thigh] = 0
    cdata.body_target_w[cid, thigh] = omega_thigh
    axis = model.body_axis0[shank]
    cdata.body_target[cid, shank] = wp.quat_from_axis_angle(axis, knee)
    cdata.body_frame[cid, shank] = 0
    cdata.body_target_w[cid, shank] = knee_rate * wp.quat_rotate(data.body_rot[cid, thigh], axis)
    return com_offset
