"""Joint models: one switch on joint type per function (jcalc_* in Featherstone's terms).

Generalized coordinates follow MuJoCo (SPEC section 2):

- FREE  (root): q = position (3) + quaternion (w, x, y, z); qd = linear velocity
  of the body origin in world axes (3) + angular velocity in the body frame (3).
- BALL: q = quaternion (w, x, y, z) of child relative to parent; qd = angular
  velocity of child relative to parent in the child frame.
- HINGE: angle and rate about ``axis0`` (parent frame = child frame at rest).
- UNIVERSAL: rotation about ``axis0`` (parent frame), then about ``axis1``
  (child frame); two angles and rates.

Every body frame sits at the body's centre of mass and is aligned with the
world at the rest pose, so the rest relative orientation is the identity.
"""

import warp as wp

from .codes import BALL_DOFS, FREE_DOFS, HINGE_DOFS, JOINT_BALL, JOINT_FREE, JOINT_HINGE, JOINT_UNIVERSAL, UNIVERSAL_DOFS
from .spatial import HALF, ONE, PI, ZERO, f64, mat33, quat, quat_from_wxyz, quat_integrate, quat_rotvec, vec3

wp.set_module_options({"enable_backward": False})



@wp.func
def joint_dof_count(jtype: int) -> int:
    """Number of velocity DOFs of a joint type."""
    if jtype == JOINT_FREE:
        return FREE_DOFS
    if jtype == JOINT_BALL:
        return BALL_DOFS
    if jtype == JOINT_UNIVERSAL:
        return UNIVERSAL_DOFS
    return HINGE_DOFS


@wp.func
def joint_rotation(cid: int, jtype: int, q: wp.array2d(dtype=f64), qs: int, axis0: vec3, axis1: vec3) -> quat:
    """Orientation of the child relative to the parent (FREE: the root's world orientation)."""
    if jtype == JOINT_FREE:
        return wp.normalize(quat_from_wxyz(q[cid, qs + 3], q[cid, qs + 4], q[cid, qs + 5], q[cid, qs + 6]))
    if jtype == JOINT_BALL:
        return wp.normalize(quat_from_wxyz(q[cid, qs], q[cid, qs + 1], q[cid, qs + 2], q[cid, qs + 3]))
    if jtype == JOINT_HINGE:
        return wp.quat_from_axis_angle(axis0, q[cid, qs])
    return wp.quat_from_axis_angle(axis0, q[cid, qs]) * wp.quat_from_axis_angle(axis1, q[cid, qs + 1])


@wp.func
def joint_dof_axis(jtype: int, k: int, rot_parent: quat, rot_child: mat33, axis0: vec3, axis1: vec3) -> vec3:
    """World rotation axis of DOF k of a BALL, HINGE or UNIVERSAL joint (``rot_child``: the child's
    world rotation matrix). Only the first axis of a universal joint is fixed in the parent."""
    if jtype == JOINT_BALL:
        return vec3(rot_child[0, k], rot_child[1, k], rot_child[2, k])
    if jtype == JOINT_HINGE:
        return rot_child * axis0
    if k == 0:
        return wp.quat_rotate(rot_parent, axis0)
    return rot_child * axis1


@wp.func
def joint_integrate(
    cid: int, jtype: int, q: wp.array2d(dtype=f64), qd: wp.array2d(dtype=f64), qs: int, ds: int, dt: f64
):
    """Advance one joint's coordinates by dt [s] with its (already updated) velocities.

    Rotations use the exponential map and are renormalized.
    """
    if jtype == JOINT_FREE:
        for k in range(3):
            q[cid, qs + k] = q[cid, qs + k] + dt * qd[cid, ds + k]
        r = quat_from_wxyz(q[cid, qs + 3], q[cid, qs + 4], q[cid, qs + 5], q[cid, qs + 6])
        r = quat_integrate(r, vec3(qd[cid, ds + 3], qd[cid, ds + 4], qd[cid, ds + 5]), dt)
        q[cid, qs + 3] = r[3]
        q[cid, qs + 4] = r[0]
        q[cid, qs + 5] = r[1]
        q[cid, qs + 6] = r[2]
    elif jtype == JOINT_BALL:
        r = quat_from_wxyz(q[cid, qs], q[cid, qs + 1], q[cid, qs + 2], q[cid, qs + 3])
        r = quat_integrate(r, vec3(qd[cid, ds], qd[cid, ds + 1], qd[cid, ds + 2]), dt)
        q[cid, qs] = r[3]
        q[cid, qs + 1] = r[0]
        q[cid, qs + 2] = r[1]
        q[cid, qs + 3] = r[2]
    else:
        for k in range(joint_dof_count(jtype)):
            q[cid, qs + k] = q[cid, qs + k] + dt * qd[cid, ds + k]


@wp.func
def ball_swing_twist_angles(r: quat, swing_axis: vec3, twist_axis: vec3) -> vec3:
    """(swing1, swing2, twist) angles [rad] of a ball joint rotation r.

    Swing-twist decomposition r = swing * twist with the twist about
    ``twist_axis`` (child frame); swing angles are the components of the swing
    rotation vector along ``swing_axis`` and ``swing_axis x twist_axis``.
    """
    v = vec3(r[0], r[1], r[2])
    p = wp.dot(v, twist_axis)
    tw = wp.normalize(quat(p * twist_axis[0], p * twist_axis[1], p * twist_axis[2], r[3]))
    if wp.abs(p) + wp.abs(r[3]) < f64(1.0e-12):
        tw = quat(ZERO, ZERO, ZERO, ONE)
    sw = r * wp.quat_inverse(tw)
    s = quat_rotvec(sw)
    t = quat_rotvec(tw)
    return vec3(wp.dot(s, swing_axis), wp.dot(s, wp.cross(swing_axis, twist_axis)), wp.dot(t, twist_axis))


@wp.func
def ball_angle_jacobian(r: quat, swing_axis: vec3, twist_axis: vec3, angles: vec3) -> mat33:
    """J[i, k] = d angle_i / d phi_k [rad/rad]: the swing-twist angles' derivatives for a small rotation
    phi_k of the child about its axis k (r -> r exp(phi)), by forward differences from ``angles``
    (relative error ~1e-7)."""
    eps = f64(1.0e-7)
    jac = mat33()
    for k in range(3):
        axis = vec3(ZERO, ZERO, ZERO)
        axis[k] = ONE
        d = (ball_swing_twist_angles(r * wp.quat_from_axis_angle(axis, eps), swing_axis, twist_axis) - angles) / eps
        for i in range(3):
            jac[i, k] = d[i]
    return jac


@wp.func
def soft_limit_torque(x: f64, rate: f64, lower: f64, upper: f64, stiffness: f64, damping: f64) -> f64:
    """Penalty torque [N m] of a one-sided soft limit: k * violation - d * rate, only while violated
    and never pulling the coordinate further out of range."""
    t = ZERO
    if x < lower:
        t = stiffness * (lower - x) - damping * rate
        t = wp.max(t, ZERO)
    elif x > upper:
        t = stiffness * (upper - x) - damping * rate
        t = wp.min(t, ZERO)
    return t


@wp.func
def joint_limit_forces(
    cid: int,
    jtype: int,
    q: wp.array2d(dtype=f64),
    qd: wp.array2d(dtype=f64),
    qs: int,
    ds: int,
    axis0: vec3,
    axis1: vec3,
    dof_limit_lower: wp.array(dtype=f64),
    dof_limit_upper: wp.array(dtype=f64),
    limit_stiffness: f64,
    limit_damping: f64,
    tau: wp.array2d(dtype=f64),
):
    """Add soft joint-limit torques to ``tau`` (stated model, see README).

    HINGE / UNIVERSAL: per angle. BALL: swing-twist angles, each limited
    separately; the angles' torques f reach the joint's child-frame DOFs as
    J^T f (J = ball_angle_jacobian, the angle rates are J qd), minus the gradient
    of the limit springs' energy. FREE joints have no limits.
    """
    if jtype == JOINT_BALL:
        r = quat_from_wxyz(q[cid, qs], q[cid, qs + 1], q[cid, qs + 2], q[cid, qs + 3])
        # every angle of the decomposition is at most the rotation angle 2 acos(|w|): below the
        # smallest distance from 0 to a limit, no limit is reached and the torques are zero
        margin = wp.min(-dof_limit_lower[ds], dof_limit_upper[ds])
        for k in range(1, 3):
            margin = wp.min(margin, wp.min(-dof_limit_lower[ds + k], dof_limit_upper[ds + k]))
        if margin >= PI:
            return
        if margin > ZERO:
            c = wp.cos(HALF * margin)
            if r[3] * r[3] > c * c * wp.length_sq(r):
                return
        ang = ball_swing_twist_angles(r, axis0, axis1)
        inside = True
        for k in range(3):
            if ang[k] < dof_limit_lower[ds + k] or ang[k] > dof_limit_upper[ds + k]:
                inside = False
        if inside:
            return
        jac = ball_angle_jacobian(r, axis0, axis1, ang)
        rate = jac * vec3(qd[cid, ds], qd[cid, ds + 1], qd[cid, ds + 2])
        f = vec3(ZERO, ZERO, ZERO)
        for k in range(3):
            f[k] = soft_limit_torque(ang[k], rate[k], dof_limit_lower[ds + k], dof_limit_upper[ds + k], limit_stiffness, limit_damping)
        t = wp.transpose(jac) * f
        for k in range(3):
            tau[cid, ds + k] = tau[cid, ds + k] + t[k]
    elif jtype != JOINT_FREE:
        for k in range(joint_dof_count(jtype)):
            tau[cid, ds + k] = tau[cid, ds + k] + soft_limit_torque(
                q[cid, qs + k],
                qd[cid, ds + k],
                dof_limit_lower[ds + k],
                dof_limit_upper[ds + k],
                limit_stiffness,
                limit_damping,
            )


@wp.func
def joint_pd_forces(
    cid: int,
    jtype: int,
    q: wp.array2d(dtype=f64),
    qd: wp.array2d(dtype=f64),
    q_target: wp.array2d(dtype=f64),
    target_row: int,
    qs: int,
    ds: int,
    dof_kp: wp.array2d(dtype=f64),
    dof_kd: wp.array2d(dtype=f64),
    gain_row: int,
    tau: wp.array2d(dtype=f64),
):
    """Add joint-space PD torques tau = kp (q_target - q) - kd qd (BALL: rotation-vector error
    in the child frame). ``target_row`` / ``gain_row`` index the per-candidate target and gain rows. FREE: none.
    A joint whose gains are all zero is skipped."""
    n = joint_dof_count(jtype)
    if jtype == JOINT_FREE:
        return
    gains = ZERO
    for k in range(n):
        gains = gains + wp.abs(dof_kp[gain_row, ds + k]) + wp.abs(dof_kd[gain_row, ds + k])
    if gains == ZERO:
        return
    if jtype == JOINT_BALL:
        r = quat_from_wxyz(q[cid, qs], q[cid, qs + 1], q[cid, qs + 2], q[cid, qs + 3])
        rt = quat_from_wxyz(q_target[target_row, qs], q_target[target_row, qs + 1], q_target[target_row, qs + 2], q_target[target_row, qs + 3])
        e = quat_rotvec(wp.quat_inverse(r) * rt)
        for k in range(3):
            tau[cid, ds + k] = tau[cid, ds + k] + dof_kp[gain_row, ds + k] * e[k] - dof_kd[gain_row, ds + k] * qd[cid, ds + k]
    else:
        for k in range(n):
            err = q_target[target_row, qs + k] - q[cid, qs + k]
            tau[cid, ds + k] = tau[cid, ds + k] + dof_kp[gain_row, ds + k] * err - dof_kd[gain_row, ds + k] * qd[cid, ds + k]
