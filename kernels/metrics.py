"""Objective metrics of a walk (SPEC 7), accumulated per candidate after the warm-up: the terms of
f = sum_t (alpha f_energ + beta f_acc + gamma f_drag) (...) + f_speed + f_balance, as time integrals."""

import warp as wp

from .controller import heading_of
from .schedule import schedule_at
from .spatial import ONE, ZERO, f64, quat, quat_rotvec, vec3
from .types import DataArrays, ModelArrays, StateArrays
from .walk_types import (
    NUM_ROLES,
    ROLE_BACK,
    ROLE_ROOT,
    CommandArrays,
    ControllerArrays,
    ControllerDataArrays,
    ControllerStateArrays,
    MetricArrays,
)
from .walker import Walker, center_of_mass, in_window, joint_anchor

wp.set_module_options({"enable_backward": False})

F_ACC_DESIRED = wp.constant(f64(0.25))  # weight of sum |theta_d''| in f_acc
F_ACC_OBSERVED = wp.constant(f64(0.75))  # weight of sum |theta''| in f_acc


@wp.func
def target_acceleration(w: Walker, ctrl: ControllerArrays, cs: ControllerStateArrays, cdata: ControllerDataArrays, dt: f64) -> f64:
    """sum_joints |theta_d''| [rad/s^2] by second differences over control steps of ``dt`` [s] of every
    joint's target (rotation vectors; the swing hip and knee: their IK targets; the root: the pelvis
    target), 0 in the first two steps after a stance swap (where roles change bodies).

    Reads cdata.role_target, cdata.body_target; writes cs.prev_target, cs.target_age."""
    cid = w.cid
    age = cs.target_age[cid]
    acc = ZERO
    for r in range(NUM_ROLES):
        target = cdata.role_target[cid, r]
        if r != ROLE_ROOT:
            target = cdata.body_target[cid, ctrl.role_body[r, w.stance]]
        x = quat_rotvec(target)
        if age >= 2:
            a = (x - f64(2.0) * cs.prev_target[cid, r] + cs.prev_target[cid, NUM_ROLES + r]) / (dt * dt)
            acc = acc + wp.abs(a[0]) + wp.abs(a[1]) + wp.abs(a[2])
        cs.prev_target[cid, NUM_ROLES + r] = cs.prev_target[cid, r]
        cs.prev_target[cid, r] = x
    cs.target_age[cid] = age + 1
    return acc


@wp.func
def accumulate_f_acc(cid: int, metrics: MetricArrays, desired: f64, observed: f64, dt: f64):
    """f_acc = 0.25 sum |theta_d''| + 0.75 sum |theta''| over a step of ``dt`` [s] into metrics.accel [rad/s]
    (``desired``, ``observed``: the two sums [rad/s^2], 0 where not counted), added term by term."""
    metrics.accel[cid] = metrics.accel[cid] + F_ACC_DESIRED * desired * dt
    metrics.accel[cid] = metrics.accel[cid] + F_ACC_OBSERVED * observed * dt


@wp.func
def joint_acceleration(cid: int, data: DataArrays) -> f64:
    """sum |theta''| over the internal DOFs [rad/s^2] (the root's 6 excluded)."""
    acc = ZERO
    for k in range(6, data.qdd.shape[1]):
        acc = acc + wp.abs(data.qdd[cid, k])
    return acc


@wp.func
def accumulate_f_energ(cid: int, cdata: ControllerDataArrays, metrics: MetricArrays, dt: f64):
    """f_energ = sum_joints |tau| (metrics.energy [N m s]), with the torque demand and the time some
    actuator asks for more than its limit. Reads cdata.effort, cdata.demand."""
    metrics.energy[cid] = metrics.energy[cid] + cdata.effort[cid] * dt
    metrics.torque_demand[cid] = metrics.torque_demand[cid] + cdata.demand[cid] * dt
    if cdata.demand[cid] > ONE:
        metrics.saturated_time[cid] = metrics.saturated_time[cid] + dt


@wp.func
def accumulate_f_drag(cid: int, model: ModelArrays, cdata: ControllerDataArrays, data: DataArrays, metrics: MetricArrays, dt: f64):
    """f_drag = sum_joints |sum_elements (P_j - P_i) x F_j|: the moment of each joint's subtree drag
    about the joint anchor, integrated into metrics.drag [N m s]. Uses cdata.subtree_force as scratch."""
    nb = model.body_parent.shape[0]
    origin = data.body_pos[cid, 0]
    for i in range(nb):
        cdata.subtree_force[cid, i] = data.body_drag[cid, i]
    drag = ZERO
    for ii in range(nb - 1):
        i = nb - 1 - ii
        p = model.body_parent[i]
        f = cdata.subtree_force[cid, i]
        cdata.subtree_force[cid, p] = cdata.subtree_force[cid, p] + f
        a = joint_anchor(cid, data, i) - origin
        drag = drag + wp.length(wp.spatial_top(f) - wp.cross(a, wp.spatial_bottom(f)))
    metrics.drag[cid] = metrics.drag[cid] + drag * dt


@wp.func
def accumulate_speed_window(
    cid: int, model: ModelArrays, cmd: CommandArrays, cs: ControllerStateArrays, data: DataArrays, metrics: MetricArrays,
    char_rot: quat, t: f64, dt: f64,
):  # fmt: skip
    """Distances for f_speed's window means [m] (COM speed in the character frame ``char_rot``, and the
    commanded speed at time ``t`` [s]), the window's time and the integral of |Delta| [m s]."""
    com, com_vel = center_of_mass(cid, model, data, data.body_pos[cid, 0])
    v = wp.quat_rotate_inv(char_rot, com_vel)
    command = schedule_at(t, cmd.knot_time, cmd.knot_value, cid % cmd.knot_time.shape[0])
    metrics.window_time[cid] = metrics.window_time[cid] + dt
    metrics.distance[cid] = metrics.distance[cid] + v[2] * dt
    metrics.coronal_distance[cid] = metrics.coronal_distance[cid] + v[0] * dt
    metrics.desired_distance[cid] = metrics.desired_distance[cid] + command[0] * dt
    metrics.delta_sum[cid] = metrics.delta_sum[cid] + wp.abs(cs.delta[cid]) * dt


@wp.func
def accumulate_gait_forces(cid: int, model: ModelArrays, data: DataArrays, metrics: MetricArrays, char_rot: quat, dt: f64):
    """Integrals of the liquid's drag on the whole body along the character frame's forward axis
    [N s] and of the ground's normal force on all contact points [N s]. Over a steady walk's window
    their means are the drag the feet's friction must balance and the force that bounds it."""
    drag = vec3(ZERO, ZERO, ZERO)
    for i in range(model.body_parent.shape[0]):
        drag = drag + wp.spatial_bottom(data.body_drag[cid, i])
    normal = ZERO
    for j in range(data.contact_normal_force.shape[1]):
        normal = normal + data.contact_normal_force[cid, j]
    metrics.drag_force[cid] = metrics.drag_force[cid] + wp.quat_rotate_inv(char_rot, drag)[2] * dt
    metrics.ground_force[cid] = metrics.ground_force[cid] + normal * dt


@wp.func
def has_fallen(cid: int, ctrl: ControllerArrays, data: DataArrays) -> bool:
    """f_balance's fall: the pelvis below fall_height [m] or the torso tilted beyond fall_tilt_cos."""
    pelvis = data.body_pos[cid, 0]
    up = wp.quat_rotate(data.body_rot[cid, ctrl.role_body[ROLE_BACK, 0]], vec3(ZERO, ONE, ZERO))
    return pelvis[1] < ctrl.fall_height or up[1] < ctrl.fall_tilt_cos


@wp.func
def update_metrics(
    cid: int, model: ModelArrays, ctrl: ControllerArrays, cmd: CommandArrays, cs: ControllerStateArrays,
    cdata: ControllerDataArrays, state: StateArrays, data: DataArrays, metrics: MetricArrays,
):  # fmt: skip
    """After a physics step: fall detection and (after the warm-up) the objective's terms.

    Reads: state.time, data (poses, twists, qdd, body_drag, contact_normal_force), cdata (effort, demand, target_accel), cs.delta.
    Writes: metrics; cs.fallen and metrics.fell / fall_time at a fall.
    """
    t = state.time[cid]
    dt = model.timestep
    fell = has_fallen(cid, ctrl, data)
    counted = not fell and in_window(ctrl, t - dt, dt)
    observed = ZERO
    if counted:
        observed = joint_acceleration(cid, data)
    accumulate_f_acc(cid, metrics, cdata.target_accel[cid], observed, dt)
    if fell:
        cs.fallen[cid] = 1
        metrics.fell[cid] = 1
        metrics.fall_time[cid] = t
    if counted:
        accumulate_f_energ(cid, cdata, metrics, dt)
        accumulate_f_drag(cid, model, cdata, data, metrics, dt)
        char_rot = heading_of(data.body_rot[cid, 0])
        accumulate_speed_window(cid, model, cmd, cs, data, metrics, char_rot, t, dt)
        accumulate_gait_forces(cid, model, data, metrics, char_rot, dt)
