"""Per-candidate passes over the kinematic tree (bodies in topological order).

Each function handles one candidate ``cid`` and walks the bodies in the
depth-first order of the model, so one Warp thread owns one candidate and
never touches another's rows. Spatial quantities are world-aligned about the
reference point o = the root body's origin (see spatial.py).

- eval_kinematics: body poses, twists, velocity-product terms c, spatial
  inertias and motion subspaces S (Featherstone ch. 3-4).
- eval_rnea: recursive Newton-Euler inverse dynamics (RBDA Table 5.1).
- eval_crba: composite-rigid-body joint-space mass matrix (RBDA Table 6.2).
- eval_aba: articulated-body forward dynamics (RBDA Table 7.1).

Gravity enters as a fictitious base acceleration a_0 = -g.
"""

import warp as wp

from .joints import (
    JOINT_FREE,
    joint_dof_axis,
    joint_dof_count,
    joint_dof_moves_with_parent,
    joint_rotation,
)
from .spatial import ONE, ZERO, f64, outer6, quat, spatial_inertia, spatial_vector, spd_inverse, spmat, spvec, vec3
from .types import DataArrays, ModelArrays

wp.set_module_options({"enable_backward": False})


@wp.func
def eval_kinematics(cid: int, model: ModelArrays, q: wp.array2d(dtype=f64), qd: wp.array2d(dtype=f64), data: DataArrays):
    """Forward kinematics and velocities of candidate ``cid`` from (q, qd).

    Writes data.body_rot (world orientation), body_pos (world CoM [m]),
    body_twist (w [rad/s], v_o [m/s]), body_bias (velocity-product
    acceleration c = sum_k V_frame(k) x S_k qd_k), body_inertia_o (spatial
    inertia about o) and dof_motion (motion subspace columns S).
    """
    nb = model.body_parent.shape[0]
    origin = vec3(q[cid, 0], q[cid, 1], q[cid, 2])
    for i in range(nb):
        jt = model.body_jtype[i]
        qs = model.body_q_start[i]
        ds = model.body_qd_start[i]
        p = model.body_parent[i]
        ax0 = model.body_axis0[i]
        ax1 = model.body_axis1[i]
        rloc = joint_rotation(jt, q, cid, qs, ax0, ax1)
        rot = rloc
        rot_p = quat(ZERO, ZERO, ZERO, ONE)
        twist_p = spvec()
        pos = origin
        anchor = origin
        if p >= 0:
            rot_p = data.body_rot[cid, p]
            twist_p = data.body_twist[cid, p]
            rot = rot_p * rloc
            anchor = data.body_pos[cid, p] + wp.quat_rotate(rot_p, model.body_anchor_parent[i])
            pos = anchor - wp.quat_rotate(rot, model.body_anchor_child[i])
        twist = twist_p
        bias = spvec()
        if jt == JOINT_FREE:
            # columns: 3 world translations, then 3 body-frame rotations about the origin (= o)
            ang = spvec()
            for k in range(6):
                s = spvec()
                if k < 3:
                    s[3 + k] = ONE
                else:
                    e = vec3(ZERO, ZERO, ZERO)
                    e[k - 3] = ONE
                    s = spatial_vector(wp.quat_rotate(rot, e), vec3(ZERO, ZERO, ZERO))
                    ang = ang + s * qd[cid, ds + k]
                data.dof_motion[cid, ds + k] = s
                twist = twist + s * qd[cid, ds + k]
            bias = wp.spatial_cross(twist, ang)
        else:
            n = joint_dof_count(jt)
            for k in range(n):
                axis = joint_dof_axis(jt, k, rot_p, rot, ax0, ax1)
                s = spatial_vector(axis, wp.cross(anchor - origin, axis))
                data.dof_motion[cid, ds + k] = s
                twist = twist + s * qd[cid, ds + k]
            for k in range(n):
                vs = data.dof_motion[cid, ds + k] * qd[cid, ds + k]
                if joint_dof_moves_with_parent(jt, k):
                    bias = bias + wp.spatial_cross(twist_p, vs)
                else:
                    bias = bias + wp.spatial_cross(twist, vs)
        data.body_rot[cid, i] = rot
        data.body_pos[cid, i] = pos
        data.body_twist[cid, i] = twist
        data.body_bias[cid, i] = bias
        rm = wp.quat_to_matrix(rot)
        inertia_world = rm * wp.diag(model.body_inertia[i]) * wp.transpose(rm)
        data.body_inertia_o[cid, i] = spatial_inertia(model.body_mass[i], inertia_world, pos - origin)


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
        inertia = data.body_inertia_o[cid, i]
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
    for i in range(nb):
        data.body_composite[cid, i] = data.body_inertia_o[cid, i]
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
def eval_aba(cid: int, model: ModelArrays, tau: wp.array2d(dtype=f64), data: DataArrays, qdd_out: wp.array2d(dtype=f64)):
    """Forward dynamics qdd = M^-1 (tau - C + J^T f_ext) by the articulated-body algorithm.

    Needs eval_kinematics first; data.body_fext holds the external forces.
    """
    nb = model.body_parent.shape[0]
    for i in range(nb):
        inertia = data.body_inertia_o[cid, i]
        v = data.body_twist[cid, i]
        data.body_art_inertia[cid, i] = inertia
        data.body_art_bias[cid, i] = wp.spatial_cross_dual(v, inertia * v) - data.body_fext[cid, i]
    for ii in range(nb):
        i = nb - 1 - ii
        ds = model.body_qd_start[i]
        n = joint_dof_count(model.body_jtype[i])
        ia = data.body_art_inertia[cid, i]
        pa = data.body_art_bias[cid, i]
        d = spmat()
        for k in range(n):
            s = data.dof_motion[cid, ds + k]
            uk = ia * s
            data.dof_u_force[cid, ds + k] = uk
            data.dof_u[cid, ds + k] = tau[cid, ds + k] - wp.dot(s, pa)
            for l in range(n):
                d[l, k] = wp.dot(data.dof_motion[cid, ds + l], uk)
        dinv = spd_inverse(d, n)
        data.body_dinv[cid, i] = dinv
        p = model.body_parent[i]
        if p >= 0:
            # Ia = IA - U D^-1 U^T ;  pa = pA + Ia c + U D^-1 u
            ia_new = ia
            pa_new = pa
            for k in range(n):
                uk = data.dof_u_force[cid, ds + k]
                w = spvec()
                for l in range(n):
                    w = w + data.dof_u_force[cid, ds + l] * dinv[k, l]
                    pa_new = pa_new + uk * (dinv[k, l] * data.dof_u[cid, ds + l])
                ia_new = ia_new - outer6(uk, w)
            pa_new = pa_new + ia_new * data.body_bias[cid, i]
            data.body_art_inertia[cid, p] = data.body_art_inertia[cid, p] + ia_new
            data.body_art_bias[cid, p] = data.body_art_bias[cid, p] + pa_new
    a0 = gravity_base_acceleration(model.gravity)
    for i in range(nb):
        p = model.body_parent[i]
        a = a0
        if p >= 0:
            a = data.body_acc[cid, p]
        a = a + data.body_bias[cid, i]
        ds = model.body_qd_start[i]
        n = joint_dof_count(model.body_jtype[i])
        dinv = data.body_dinv[cid, i]
        for k in range(n):
            acc = ZERO
            for l in range(n):
                acc = acc + dinv[k, l] * (data.dof_u[cid, ds + l] - wp.dot(data.dof_u_force[cid, ds + l], a))
            qdd_out[cid, ds + k] = acc
        for k in range(n):
            a = a + data.dof_motion[cid, ds + k] * qdd_out[cid, ds + k]
        data.body_acc[cid, i] = a
