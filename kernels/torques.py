"""Joint torques of the walking controller (SPEC 6.3-6.5, 6.9): PD toward the targets, gravity
compensation, the virtual force for speed, the stance-hip rule, and tau = S^T T.

A joint torque T_j is the world torque on joint j's child body (its parent gets -T_j) [N m].
"""

import warp as wp

from .codes import FRAME_CHARACTER
from .controller import pd_torque, scale_torque
from .joints import joint_dof_count
from .spatial import ONE, ZERO, f64, force_at_point, vec3
from .types import DataArrays, ModelArrays
from .walk_types import (
    P_DRAG_COMPENSATION,
    P_HIP_DAMPING,
    P_HIP_MAX_TWIST,
    P_PELVIS_DRAG_PITCH,
    P_VF_ANKLE_MAX,
    P_VF_CORONAL_POS,
    P_VF_CORONAL_VEL,
    P_VF_DRAG_FEEDFORWARD,
    P_VF_MAX_CORONAL,
    P_VF_MAX_SAGITTAL,
    P_VF_SAGITTAL_GAIN,
    ROLE_BACK,
    ROLE_ROOT,
    ROLE_STANCE_ANKLE,
    ROLE_STANCE_HIP,
    ROLE_STANCE_KNEE,
    ROLE_STANCE_TOE,
    ROLE_SWING_ANKLE,
    ROLE_SWING_HIP,
    ROLE_SWING_TOE,
    ControllerArrays,
    ControllerDataArrays,
)
from .walker import Walker, foot_ground_force, joint_anchor, param, sagittal_drag_accel

wp.set_module_options({"enable_backward": False})


@wp.func
def compute_pd_torques(w: Walker, model: ModelArrays, ctrl: ControllerArrays, cdata: ControllerDataArrays, data: DataArrays):
    """PD torque of every joint toward its target, scaled per child axis; then bubble-up (IKVMC):
    every joint off the stance hip and knee adds its torque to its parent joint's, so each of those
    bodies feels its own PD torque as the net torque (SPEC 6.3).

    Reads: data (poses, twists), cdata.body_target / body_target_w / body_frame. Writes: cdata.joint_torque."""
    cid = w.cid
    nb = model.body_parent.shape[0]
    for i in range(1, nb):
        p = model.body_parent[i]
        rot = data.body_rot[cid, i]
        omega_child = wp.spatial_top(data.body_twist[cid, i])
        frame = data.body_rot[cid, p]
        omega_frame = wp.spatial_top(data.body_twist[cid, p])
        if cdata.body_frame[cid, i] == FRAME_CHARACTER:
            frame = w.char_rot
            omega_frame = vec3(ZERO, ZERO, ZERO)
        t = pd_torque(
            rot, wp.quat_inverse(frame) * rot, cdata.body_target[cid, i], omega_child - omega_frame, cdata.body_target_w[cid, i],
            ctrl.body_kp[i], ctrl.body_kd[i],
        )  # fmt: skip
        cdata.joint_torque[cid, i] = scale_torque(t, rot, ctrl.body_scale[i])
    stance_hip = ctrl.role_body[ROLE_STANCE_HIP, w.stance]
    stance_knee = ctrl.role_body[ROLE_STANCE_KNEE, w.stance]
    for ii in range(nb - 1):
        i = nb - 1 - ii
        p = model.body_parent[i]
        if i != stance_hip and i != stance_knee and p != 0:
            cdata.joint_torque[cid, p] = cdata.joint_torque[cid, p] + cdata.joint_torque[cid, i]


@wp.func
def add_gravity_compensation(w: Walker, model: ModelArrays, ctrl: ControllerArrays, cdata: ControllerDataArrays, data: DataArrays):
    """Add, to every joint off the stance leg, the torque that holds its subtree's weight minus its
    buoyancy (each applied at its own point: CoM and centre of buoyancy), J^T F (SPEC 6.5), and the
    ``liquid.drag_compensation`` fraction of its subtree's drag wrench (this step's, about the origin).

    Reads: data (poses, body_buoyancy, body_drag). Writes: cdata.subtree_force (scratch), cdata.joint_torque (adds)."""
    cid = w.cid
    nb = model.body_parent.shape[0]
    for i in range(nb):
        lift = -model.body_mass[i] * model.gravity
        cdata.subtree_force[cid, i] = (
            force_at_point(data.body_pos[cid, i] - w.origin, lift) - data.body_buoyancy[cid, i]
            - param(w, ctrl, P_DRAG_COMPENSATION) * data.body_drag[cid, i]
        )  # fmt: skip
    for ii in range(nb - 1):
        i = nb - 1 - ii
        p = model.body_parent[i]
        cdata.subtree_force[cid, p] = cdata.subtree_force[cid, p] + cdata.subtree_force[cid, i]
    stance_thigh = ctrl.role_body[ROLE_STANCE_HIP, w.stance]
    stance_shank = ctrl.role_body[ROLE_STANCE_KNEE, w.stance]
    stance_foot = ctrl.role_body[ROLE_STANCE_ANKLE, w.stance]
    stance_toes = ctrl.role_body[ROLE_STANCE_TOE, w.stance]
    for i in range(1, nb):
        if i != stance_thigh and i != stance_shank and i != stance_foot and i != stance_toes:
            f = cdata.subtree_force[cid, i]
            a = joint_anchor(cid, data, i) - w.origin
            cdata.joint_torque[cid, i] = cdata.joint_torque[cid, i] + wp.spatial_top(f) - wp.cross(a, wp.spatial_bottom(f))


@wp.func
def virtual_force(w: Walker, ctrl: ControllerArrays, total_mass: f64) -> vec3:
    """World virtual force on the COM for speed control [N] (SPEC 6.9): a PD on the COM velocity error
    toward the learned targets, desired acceleration times the mass, bounded per axis; plus, beyond
    the bound, the ``liquid.drag_feedforward`` fraction of the step-averaged sagittal drag, opposed. ``total_mass`` [kg]."""
    cid = w.cid
    az = (w.target_speed[0] - w.v[2]) * param(w, ctrl, P_VF_SAGITTAL_GAIN)
    ax = (-w.d[0] + w.com_offset) * param(w, ctrl, P_VF_CORONAL_POS) + (w.target_speed[1] - w.v[0]) * param(w, ctrl, P_VF_CORONAL_VEL)
    fz = wp.clamp(az * total_mass, -param(w, ctrl, P_VF_MAX_SAGITTAL), param(w, ctrl, P_VF_MAX_SAGITTAL))
    fx = wp.clamp(ax * total_mass, -param(w, ctrl, P_VF_MAX_CORONAL), param(w, ctrl, P_VF_MAX_CORONAL))
    fz = fz - param(w, ctrl, P_VF_DRAG_FEEDFORWARD) * sagittal_drag_accel(w) * total_mass
    return wp.quat_rotate(w.char_rot, vec3(fx, ZERO, fz))


@wp.func
def add_virtual_force(
    w: Walker, model: ModelArrays, ctrl: ControllerArrays, cdata: ControllerDataArrays, data: DataArrays, force: vec3
) -> vec3:  # fmt: skip
    """Map the virtual force onto the chain torso -> stance ankle (head excluded) with the
    mass-weighted Jacobian J_n = (1/M) sum_{0<i<=n} (P_i - P_{i-1}) M_i (P_0: torso CoM; P_1..P_4: back,
    stance hip, knee, ankle joints; M_i: the member between P_{i-1} and P_i). Reads data (poses); writes cdata.joint_torque of the back, stance knee and ankle (adds).
    Returns the stance-hip part [N m], world."""
    cid = w.cid
    torso = ctrl.role_body[ROLE_BACK, w.stance]
    thigh = ctrl.role_body[ROLE_STANCE_HIP, w.stance]
    shank = ctrl.role_body[ROLE_STANCE_KNEE, w.stance]
    foot = ctrl.role_body[ROLE_STANCE_ANKLE, w.stance]
    p0 = data.body_pos[cid, torso]
    p1 = joint_anchor(cid, data, torso)
    p2 = joint_anchor(cid, data, thigh)
    p3 = joint_anchor(cid, data, shank)
    p4 = joint_anchor(cid, data, foot)
    m1 = model.body_mass[torso]
    m2 = model.body_mass[0]
    m3 = model.body_mass[thigh]
    m4 = model.body_mass[shank]
    inv = ONE / (m1 + m2 + m3 + m4)
    # r_n = -J_n: the (weighted) lever from joint n up the chain; the torque on the part toward P_0 is r_n x F
    r1 = (p0 - p1) * (m1 * inv)
    r2 = r1 + (p1 - p2) * (m2 * inv)
    r3 = r2 + (p2 - p3) * (m3 * inv)
    r4 = r3 + (p3 - p4) * (m4 * inv)
    # the torso is the back joint's child; on the stance leg the part toward P_0 is each joint's parent
    cdata.joint_torque[cid, torso] = cdata.joint_torque[cid, torso] + wp.cross(r1, force)
    cdata.joint_torque[cid, shank] = cdata.joint_torque[cid, shank] - wp.cross(r3, force)
    ankle = -wp.cross(r4, force)
    frot = data.body_rot[cid, foot]
    a = wp.quat_rotate_inv(frot, ankle)
    lim = param(w, ctrl, P_VF_ANKLE_MAX)
    a = vec3(wp.clamp(a[0], -lim, lim), wp.clamp(a[1], -lim, lim), wp.clamp(a[2], -lim, lim))
    cdata.joint_torque[cid, foot] = cdata.joint_torque[cid, foot] + wp.quat_rotate(frot, a)
    return -wp.cross(r2, force)


@wp.func
def pelvis_drag_pitch(w: Walker, ctrl: ControllerArrays) -> f64:
    """Turn of the pelvis's pitch target about the character frame's x axis [rad]: ``liquid.pelvis_drag_pitch``
    times atan(a_z / g_eff), a_z the step-averaged drag per unit mass along the heading (negative against
    the walk), so that the pelvis pitches back by the angle whose tangent is drag over apparent weight (g_eff >= 0.2 g,
    apparent_gravity)."""
    return param(w, ctrl, P_PELVIS_DRAG_PITCH) * wp.atan(sagittal_drag_accel(w) / w.g_eff)


@wp.func
def apply_stance_hip_rule(
    w: Walker, model: ModelArrays, ctrl: ControllerArrays, cdata: ControllerDataArrays, data: DataArrays, hip_vf: vec3
) -> vec3:  # fmt: skip
    """SIMBICON: the hips make the net torque on the pelvis equal the pelvis PD torque toward its
    target (trajectory in the heading-turned character frame, its pitch turned by pelvis_drag_pitch). The makeup torque
    -T_pelvis - sum of the pelvis joints goes to the stance and swing hips in the ratio of the
    vertical ground forces on the two feet (Cartwheel's computeHipTorques; all to the stance hip
    while neither foot touches), so a foot that has just landed takes its torque as it takes
    load. The stance hip adds its share of the virtual force and Cartwheel's stance-hip damping.
    Reads: data (poses, twists, contact_normal_force), cdata.role_target, cdata.joint_torque.
    Writes: cdata.joint_torque of both hips. Returns the pelvis PD torque [N m], world."""
    cid = w.cid
    nb = model.body_parent.shape[0]
    stance_hip = ctrl.role_body[ROLE_STANCE_HIP, w.stance]
    swing_hip = ctrl.role_body[ROLE_SWING_HIP, w.stance]
    f_stance = foot_ground_force(
        cid, model, data, ctrl.role_body[ROLE_STANCE_ANKLE, w.stance], ctrl.role_body[ROLE_STANCE_TOE, w.stance]
    )
    f_swing = foot_ground_force(
        cid, model, data, ctrl.role_body[ROLE_SWING_ANKLE, w.stance], ctrl.role_body[ROLE_SWING_TOE, w.stance]
    )
    ratio = ONE
    if f_stance + f_swing > ZERO:
        ratio = f_stance / (f_stance + f_swing)
    pelvis_rot = data.body_rot[cid, 0]
    omega_pelvis = wp.spatial_top(data.body_twist[cid, 0])
    heading = wp.quat_from_axis_angle(vec3(ZERO, ONE, ZERO), w.command[3])
    pitch = wp.quat_from_axis_angle(vec3(ONE, ZERO, ZERO), pelvis_drag_pitch(w, ctrl))
    target = heading * pitch * cdata.role_target[cid, ROLE_ROOT]
    t_pelvis = pd_torque(pelvis_rot, pelvis_rot, target, omega_pelvis, vec3(ZERO, ZERO, ZERO), ctrl.body_kp[0], ctrl.body_kd[0])
    t_pelvis = scale_torque(t_pelvis, pelvis_rot, ctrl.body_scale[0])
    makeup = -t_pelvis
    for i in range(1, nb):
        if model.body_parent[i] == 0:
            makeup = makeup - cdata.joint_torque[cid, i]
    cdata.joint_torque[cid, swing_hip] = cdata.joint_torque[cid, swing_hip] + makeup * (ONE - ratio)
    t = cdata.joint_torque[cid, stance_hip] + makeup * ratio
    omega_rel = omega_pelvis - wp.spatial_top(data.body_twist[cid, stance_hip])
    speed = wp.length(omega_rel)
    if speed > ctrl.stance_hip_max_velocity:
        omega_rel = omega_rel * (ctrl.stance_hip_max_velocity / speed)
    t = t + hip_vf + omega_rel * (param(w, ctrl, P_HIP_DAMPING) * speed)
    # the leg below the hip has no twist DOF: the hip's twist torque goes straight into the
    # foot's torsional friction, so bound it to what the foot can hold without pivoting
    rot = data.body_rot[cid, stance_hip]
    tl = wp.quat_rotate_inv(rot, t)
    tl = vec3(tl[0], wp.clamp(tl[1], -param(w, ctrl, P_HIP_MAX_TWIST), param(w, ctrl, P_HIP_MAX_TWIST)), tl[2])
    cdata.joint_torque[cid, stance_hip] = wp.quat_rotate(rot, tl)
    return t_pelvis


@wp.func
def joint_torques_to_tau(cid: int, model: ModelArrays, cdata: ControllerDataArrays, data: DataArrays):
    """Generalized forces tau = S^T T of the joint torques (the free root gets none).

    Reads: cdata.joint_torque, data.dof_motion. Writes: data.tau."""
    for k in range(6):
        data.tau[cid, k] = ZERO
    for i in range(1, model.body_parent.shape[0]):
        ds = model.body_qd_start[i]
        t = cdata.joint_torque[cid, i]
        for k in range(joint_dof_count(model.body_jtype[i])):
            data.tau[cid, ds + k] = wp.dot(wp.spatial_top(data.dof_motion[cid, ds + k]), t)


@wp.func
def actuator_effort(cid: int, model: ModelArrays, data: DataArrays) -> f64:
    """Sum of |tau| over the actuated DOFs after the torque limits [N m] (the joint limits' passive
    torques, added later by finish_step, are not effort)."""
    e = ZERO
    for k in range(6, data.tau.shape[1]):
        m = model.dof_tau_max[k]
        e = e + wp.abs(wp.clamp(data.tau[cid, k], -m, m))
    return e


@wp.func
def torque_demand(cid: int, model: ModelArrays, data: DataArrays) -> f64:
    """Largest actuator torque the controller asks for, as a fraction of its DOF's limit (before the
    limits clamp it): above 1 the walk asks for more than the character has."""
    d = ZERO
    for k in range(6, data.tau.shape[1]):
        d = wp.max(d, wp.abs(data.tau[cid, k]) / model.dof_tau_max[k])
    return d
