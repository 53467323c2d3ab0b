"""Per-candidate passes over the kinematic tree (bodies in topological order).

Each function handles one candidate ``cid`` and walks the bodies in the
depth-first order of the model, so one Warp thread owns one candidate and
never touches another's rows. Spatial quantities are world-aligned about the
reference point o = the root body's origin (see spatial.py). Body 0 is the
root and the only body with a FREE joint.

- eval_kinematics: body poses, twists, velocity-product terms c and motion
  subspaces S (Featherstone ch. 3-4).
- eval_rnea: recursive Newton-Euler inverse dynamics (RBDA Table 5.1).
- eval_crba: composite-rigid-body joint-space mass matrix (RBDA Table 6.2).
- eval_aba: articulated-body forward dynamics (RBDA Table 7.1), specialized per
  joint type: a ball joint is solved in world axes about its anchor (its three
  axes span every rotation there, so U D^-1 U^T needs only the 3x3 rotational
  articulated inertia about the anchor), hinges and universal joints with
  their 1 or 2 axes, and the free root by one 6x6 solve of I^A a = f.

Gravity enters as a fictitious base acceleration a_0 = -g.
"""

import warp as wp

from .codes import JOINT_BALL, JOINT_FREE, JOINT_UNIVERSAL
from .joints import joint_dof_axis, joint_dof_count, joint_rotation
from .spatial import (
    ONE,
    ZERO,
    f64,
    spatial_inertia,
    spatial_matrix_blocks,
    spatial_matrix_from_blocks,
    spatial_vector,
    spd_solve6,
    spmat,
    spvec,
    sub_outer6,
    vec3,
)
from .types import DataArrays, ModelArrays

wp.set_module_options({"enable_backward": False})


@wp.func
def eval_kinematics(cid: int, model: ModelArrays, q: wp.array2d(dtype=f64), qd: wp.array2d(dtype=f64), data: DataArrays):
    """Forward kinematics and velocities of candidate ``cid`` from (q, qd).

    Writes data.body_rot (world orientation), body_pos (world CoM [m]),
    body_anchor (world joint position [m]), body_twist (w [rad/s], v_o [m/s]),
    body_bias (velocity-product acceleration c = sum_k V_frame(k) x S_k qd_k)
    and dof_motion (motion subspace columns S).
    """
    nb = model.body_parent.shape[0]
    origin = vec3(q[cid, 0], q[cid, 1], q[cid, 2])
    for i in range(nb):
        jt = model.body_jtype[i]
        qs = model.body_q_start[i]
        ds = model.body_qd_start[i]
        p = model.body_parent[i]
        rot = joint_rotation(cid, jt, q, qs, model.body_axis0[i], model.body_axis1[i])
        pos = origin
        anchor = origin
        twist = spvec()
        bias = spvec()
        if jt == JOINT_FREE:
            # columns: 3 world translations, then 3 body-frame rotations about the origin (= o)
            rm = wp.quat_to_matrix(rot)
            for k in range(3):
                e = vec3(ZERO, ZERO, ZERO)
                e[k] = ONE
                data.dof_motion[cid, ds + k] = spatial_vector(vec3(ZERO, ZERO, ZERO), e)
                data.dof_motion[cid, ds + 3 + k] = spatial_vector(vec3(rm[0, k], rm[1, k], rm[2, k]), vec3(ZERO, ZERO, ZERO))
            w = rm * vec3(qd[cid, ds + 3], qd[cid, ds + 4], qd[cid, ds + 5])
            twist = spatial_vector(w, vec3(qd[cid, ds], qd[cid, ds + 1], qd[cid, ds + 2]))
            bias = wp.spatial_cross(twist, spatial_vector(w, vec3(ZERO, ZERO, ZERO)))
        else:
            rot_p = data.body_rot[cid, p]
            rot = rot_p * rot
            rm = wp.quat_to_matrix(rot)
            anchor = data.body_pos[cid, p] + wp.quat_rotate(rot_p, model.body_anchor_parent[i])
            pos = anchor - rm * model.body_anchor_child[i]
            r = anchor - origin
            vj = spvec()  # joint velocity sum_k S_k qd_k
            for k in range(joint_dof_count(jt)):
                axis = joint_dof_axis(jt, k, rot_p, rm, model.body_axis0[i], model.body_axis1[i])
                s = spatial_vector(axis, wp.cross(r, axis))
                data.dof_motion[cid, ds + k] = s
                vj = vj + s * qd[cid, ds + k]
            twist = data.body_twist[cid, p] + vj
            bias = wp.spatial_cross(twist, vj)
            if jt == JOINT_UNIVERSAL:
                # its first axis moves with the parent: (V_p - V) x S_0 qd_0 = (S_0 qd_0) x (S_1 qd_1)
                bias = bias + wp.spatial_cross(data.dof_motion[cid, ds] * qd[cid, ds], data.dof_motion[cid, ds + 1] * qd[cid, ds + 1])
        data.body_rot[cid, i] = rot
        data.body_pos[cid, i] = pos
        data.body_anchor[cid, i] = anchor
        data.body_twist[cid, i] = twist
        data.body_bias[cid, i] = bias


@wp.func
def body_inertia(cid: int, model: ModelArrays, data: DataArrays, i: int, origin: vec3) -> spmat:
    """Spatial inertia of body ``i`` about o (needs eval_kinematics first)."""
    rm = wp.quat_to_matrix(data.body_rot[cid, i])
    return spatial_inertia(model.body_mass[i], model.body_inertia[i], rm, data.body_pos[cid, i] - origin)


@wp.func
def gravity_base_acceleration(gravity: vec3) -> spvec:
    """Fictitious base acceleration a_0 = (0, -g) that applies gravity to every body."""
    return spatial_vector(vec3(ZERO, ZERO, ZERO), -gravity)


@wp.func
def eval_rnea(cid: int, model: ModelArrays, qdd: wp.array2d(dtype=f64), data: DataArrays, tau_out: wp.array2d(dtype=f64)):
    """Inverse dynamics tau = M(q) qdd + C(q, qd) - J^T f_ext (gravity included).

    Needs eval_kinematics first; data.body_fext holds the external forces.
    """
    nb = model.body_parent.shape[0]
    a0 = gravity_base_acceleration(model.gravity)
    origin = data.body_pos[cid, 0]
    for i in range(nb):
        p = model.body_parent[i]
        a = a0
        if p >= 0:
            a = data.body_acc[cid, p]
        a = a + data.body_bias[cid, i]
        ds = model.body_qd_start[i]
        for k in range(joint_dof_count(model.body_jtype[i])):
            a = a + data.dof_motion[cid, ds + k] * qdd[cid, ds + k]
        data.body_acc[cid, i] = a
        inertia = body_inertia(cid, model, data, i, origin)
        v = data.body_twist[cid, i]
        data.body_force[cid, i] = inertia * a + wp.spatial_cross_dual(v, inertia * v) - data.body_fext[cid, i]
    for ii in range(nb):
        i = nb - 1 - ii
        f = data.body_force[cid, i]
        ds = model.body_qd_start[i]
        for k in range(joint_dof_count(model.body_jtype[i])):
            tau_out[cid, ds + k] = wp.dot(data.dof_motion[cid, ds + k], f)
        p = model.body_parent[i]
        if p >= 0:
            data.body_force[cid, p] = data.body_force[cid, p] + f


@wp.func
def eval_crba(cid: int, model: ModelArrays, data: DataArrays, mass_out: wp.array3d(dtype=f64)):
    """Joint-space mass matrix M(q) by composite rigid bodies (needs eval_kinematics first)."""
    nb = model.body_parent.shape[0]
    origin = data.body_pos[cid, 0]
    for i in range(nb):
        data.body_composite[cid, i] = body_inertia(cid, model, data, i, origin)
    for ii in range(nb):
        i = nb - 1 - ii
        p = model.body_parent[i]
        if p >= 0:
            data.body_composite[cid, p] = data.body_composite[cid, p] + data.body_composite[cid, i]
    for i in range(nb):
        ds = model.body_qd_start[i]
        for k in range(joint_dof_count(model.body_jtype[i])):
            f = data.body_composite[cid, i] * data.dof_motion[cid, ds + k]
            j = i
            while j >= 0:
                dj = model.body_qd_start[j]
                for l in range(joint_dof_count(model.body_jtype[j])):
                    m = wp.dot(data.dof_motion[cid, dj + l], f)
                    mass_out[cid, ds + k, dj + l] = m
                    mass_out[cid, dj + l, ds + k] = m
                j = model.body_parent[j]


@wp.func
def ball_articulate(cid: int, ia: spmat, pa: spvec, r: vec3, tau_w: vec3, data: DataArrays, ds: int):
    """Ball-joint step of the ABA reverse pass in world axes about the anchor r (relative to o).

    With T = [1; [r]x] (rotations about the anchor) and U = I^A T: J = T^T I^A T,
    W = U J^-1, y = J^-1 (tau_w - T^T p^A); stores W (columns) in data.dof_aba_w
    and y in data.dof_aba_y, and returns I^a = I^A - W U^T and p^A + W u (the
    caller adds I^a c). ``tau_w``: the joint torque in world axes [N m].
    """
    a, b, c, d = spatial_matrix_blocks(ia)
    rx = wp.skew(r)
    tp = a - rx * c  # T^T I^A = [tp, tq]
    tq = b - rx * d
    jinv = wp.inverse(tp + tq * rx)
    u = tau_w - (wp.spatial_top(pa) - wp.cross(r, wp.spatial_bottom(pa)))
    y = jinv * u
    wt = wp.transpose(tp) * jinv
    wb = wp.transpose(tq) * jinv
    for k in range(3):
        data.dof_aba_w[cid, ds + k] = spatial_vector(vec3(wt[0, k], wt[1, k], wt[2, k]), vec3(wb[0, k], wb[1, k], wb[2, k]))
        data.dof_aba_y[cid, ds + k] = y[k]
    ia_new = spatial_matrix_from_blocks(a - wt * tp, b - wt * tq, c - wb * tp, d - wb * tq)
    return ia_new, pa + spatial_vector(wt * u, wb * u)


@wp.func
def axes_articulate(cid: int, ia: spmat, pa: spvec, tau: wp.array2d(dtype=f64), data: DataArrays, ds: int, n: int):
    """Hinge (n = 1) or universal (n = 2) step of the ABA reverse pass with the joint's axes S.

    U = I^A S, D = S^T U, g = tau - S^T p^A; stores W = U D^-1 in data.dof_aba_w
    and y = D^-1 g in data.dof_aba_y; returns I^A - W U^T and p^A + W g.
    """
    s0 = data.dof_motion[cid, ds]
    u0 = ia * s0
    g0 = tau[cid, ds] - wp.dot(s0, pa)
    d00 = wp.dot(s0, u0)
    if n == 1:
        w0 = u0 / d00
        data.dof_aba_w[cid, ds] = w0
        data.dof_aba_y[cid, ds] = g0 / d00
        return sub_outer6(ia, w0, u0), pa + w0 * g0
    s1 = data.dof_motion[cid, ds + 1]
    u1 = ia * s1
    g1 = tau[cid, ds + 1] - wp.dot(s1, pa)
    d01 = wp.dot(s0, u1)
    d11 = wp.dot(s1, u1)
    det = d00 * d11 - d01 * d01
    i00 = d11 / det
    i01 = -d01 / det
    i11 = d00 / det
    w0 = u0 * i00 + u1 * i01
    w1 = u0 * i01 + u1 * i11
    data.dof_aba_w[cid, ds] = w0
    data.dof_aba_w[cid, ds + 1] = w1
    data.dof_aba_y[cid, ds] = i00 * g0 + i01 * g1
    data.dof_aba_y[cid, ds + 1] = i01 * g0 + i11 * g1
    return sub_outer6(sub_outer6(ia, w0, u0), w1, u1), pa + w0 * g0 + w1 * g1


@wp.func
def eval_aba(cid: int, model: ModelArrays, tau: wp.array2d(dtype=f64), data: DataArrays, qdd_out: wp.array2d(dtype=f64)):
    """Forward dynamics qdd = M^-1 (tau - C + J^T f_ext) by the articulated-body algorithm.

    Needs eval_kinematics first; data.body_fext holds the external forces and, while
    data.added_mass_on, data.body_added_inertia the liquid's added mass (kernels/buoyancy.py).
    Per DOF, data.dof_aba_w holds W = U D^-1 and data.dof_aba_y y = D^-1 u (for
    ball joints in world axes), so the forward pass is qdd = y - W^T a.
    """
    nb = model.body_parent.shape[0]
    origin = data.body_pos[cid, 0]
    a0 = gravity_base_acceleration(model.gravity)
    for i in range(nb):
        inertia = body_inertia(cid, model, data, i, origin)
        v = data.body_twist[cid, i]
        bias = wp.spatial_cross_dual(v, inertia * v) - data.body_fext[cid, i]
        if data.added_mass_on[cid] != 0:
            added = data.body_added_inertia[cid, i]
            if added[5, 5] > ZERO:  # a wet body
                # the liquid's added mass moves with the body but has no weight: -I_a a_0 cancels its share of a_0
                inertia = inertia + added
                bias = bias + wp.spatial_cross_dual(v, added * v) - added * a0
        data.body_art_inertia[cid, i] = inertia
        data.body_art_bias[cid, i] = bias
    for ii in range(nb - 1):
        i = nb - 1 - ii
        ds = model.body_qd_start[i]
        jt = model.body_jtype[i]
        ia = data.body_art_inertia[cid, i]
        pa = data.body_art_bias[cid, i]
        if jt == JOINT_BALL:
            rot = data.body_rot[cid, i]
            r = data.body_pos[cid, i] + wp.quat_rotate(rot, model.body_anchor_child[i]) - origin
            tau_w = wp.quat_rotate(rot, vec3(tau[cid, ds], tau[cid, ds + 1], tau[cid, ds + 2]))
            ia, pa = ball_articulate(cid, ia, pa, r, tau_w, data, ds)
        else:
            ia, pa = axes_articulate(cid, ia, pa, tau, data, ds, joint_dof_count(jt))
        # I^A_p += I^a ;  p^A_p += I^a c + U D^-1 u
        p = model.body_parent[i]
        data.body_art_inertia[cid, p] = data.body_art_inertia[cid, p] + ia
        data.body_art_bias[cid, p] = data.body_art_bias[cid, p] + pa + ia * data.body_bias[cid, i]
    # free root: with S^T g = tau, its acceleration solves I^A a = g - p^A; qdd = S^-1 (a - a_0 - c)
    a_in = a0 + data.body_bias[cid, 0]
    rot = data.body_rot[cid, 0]
    g = spatial_vector(wp.quat_rotate(rot, vec3(tau[cid, 3], tau[cid, 4], tau[cid, 5])), vec3(tau[cid, 0], tau[cid, 1], tau[cid, 2]))
    a = spd_solve6(data.body_art_inertia[cid, 0], g - data.body_art_bias[cid, 0])
    rel = a - a_in
    w = wp.quat_rotate_inv(rot, wp.spatial_top(rel))
    for k in range(3):
        qdd_out[cid, k] = rel[3 + k]
        qdd_out[cid, 3 + k] = w[k]
    data.body_acc[cid, 0] = a
    for i in range(1, nb):
        a = data.body_acc[cid, model.body_parent[i]] + data.body_bias[cid, i]
        ds = model.body_qd_start[i]
        jt = model.body_jtype[i]
        n = joint_dof_count(jt)
        if jt == JOINT_BALL:
            x = vec3(ZERO, ZERO, ZERO)  # angular acceleration across the joint, world axes
            for k in range(3):
                x[k] = data.dof_aba_y[cid, ds + k] - wp.dot(data.dof_aba_w[cid, ds + k], a)
            x = wp.quat_rotate_inv(data.body_rot[cid, i], x)
            for k in range(3):
                qdd_out[cid, ds + k] = x[k]
        else:
            for k in range(n):
                qdd_out[cid, ds + k] = data.dof_aba_y[cid, ds + k] - wp.dot(data.dof_aba_w[cid, ds + k], a)
        for k in range(n):
            a = a + data.dof_motion[cid, ds + k] * qdd_out[cid, ds + k]
        data.body_acc[cid, i] = a
