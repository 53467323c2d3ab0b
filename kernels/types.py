"""Kernel-side data groups, kept apart as in Newton and mujoco_warp.

- ModelArrays: static character data, shared by all candidates (read only).
- StateArrays: time-varying state of N candidates, advanced by the step kernels.
- DataArrays: per-candidate scratch computed from the state each step.

Array shapes: nb bodies, nq / nv generalized coordinates / velocities, ncp
contact points, N candidates (first dimension). Units SI; world frame y up.
"""

import warp as wp

from .spatial import f64, quat, spmat, spvec, vec3

wp.set_module_options({"enable_backward": False})


@wp.struct
class SurfaceElement:
    """One surface patch of a shape for liquid drag (body frame)."""

    line: spvec  # (n, r x n): outward unit normal n at the centroid r, as line coordinates [1, m]
    pos: vec3  # centroid r [m]
    area: f64  # [m^2]
    half_size: f64  # half the larger patch edge [m]


@wp.struct
class ModelArrays:
    """Static character data."""

    body_parent: wp.array(dtype=int)  # parent body, -1 for the root (nb,)
    body_jtype: wp.array(dtype=int)  # joint type of the body's parent joint (nb,)
    body_q_start: wp.array(dtype=int)  # first qpos index of that joint (nb,)
    body_qd_start: wp.array(dtype=int)  # first qvel index of that joint (nb,)
    body_anchor_parent: wp.array(dtype=vec3)  # joint anchor in the parent frame [m] (nb,)
    body_anchor_child: wp.array(dtype=vec3)  # joint anchor in the child frame [m] (nb,)
    body_axis0: wp.array(dtype=vec3)  # hinge / universal first / ball swing axis (nb,)
    body_axis1: wp.array(dtype=vec3)  # universal second / ball twist axis (nb,)
    body_mass: wp.array(dtype=f64)  # [kg] (nb,)
    body_inertia: wp.array(dtype=vec3)  # principal inertia about the CoM, body axes [kg m^2] (nb,)
    dof_limit_lower: wp.array(dtype=f64)  # [rad] (nv,)
    dof_limit_upper: wp.array(dtype=f64)  # [rad] (nv,)
    dof_tau_max: wp.array(dtype=f64)  # actuator torque limit [N m], 0 = unactuated (nv,)
    contact_body: wp.array(dtype=int)  # body of each contact sphere (ncp,)
    contact_pos: wp.array(dtype=vec3)  # contact sphere centre, body frame [m] (ncp,)
    contact_radius: wp.array(dtype=f64)  # contact sphere radius [m] (ncp,)
    contact_mu: wp.array(dtype=f64)  # Coulomb friction coefficient (ncp,)
    body_contact_start: wp.array(dtype=int)  # first contact sphere of each body (contact spheres sorted by body) (nb,)
    body_contact_count: wp.array(dtype=int)  # contact spheres of each body (nb,)
    contact_kn: f64  # normal stiffness [N/m]
    contact_cn: f64  # normal damping [N s/m]
    contact_kt: f64  # tangential stiffness [N/m]
    contact_ct: f64  # tangential damping [N s/m]
    contact_slide_load: f64  # normal force at which a sliding point counts fully in contact_slide [N]
    limit_stiffness: f64  # soft joint-limit stiffness [N m/rad]
    limit_damping: f64  # soft joint-limit damping [N m s/rad]
    gravity: vec3  # [m/s^2]
    timestep: f64  # [s]
    # liquid model (kernels/liquid.py): surface elements sorted by body, shapes, box voxels
    elements: wp.array(dtype=SurfaceElement)  # surface elements but a sphere's and a capsule's cylinder, by body (ne,)
    body_group_start: wp.array(dtype=int)  # first element group of each body (nb,)
    body_group_count: wp.array(dtype=int)  # element groups of each body (nb,)
    group_elem_start: wp.array(dtype=int)  # first element of each group (ng,)
    group_elem_count: wp.array(dtype=int)  # elements of each group (ng,)
    group_center: wp.array(dtype=vec3)  # bounding-sphere centre of a group, body frame [m] (ng,)
    group_reach: wp.array(dtype=f64)  # its radius plus the group's largest element half-size [m] (ng,)
    group_length: wp.array(dtype=f64)  # characteristic length of the group's shape for Re [m] (ng,)
    body_bound_radius: wp.array(dtype=f64)  # radius about the CoM enclosing the body's shapes [m] (nb,)
    shape_body: wp.array(dtype=int)  # (ns,), sorted by body
    body_shape_start: wp.array(dtype=int)  # first shape of each body (nb,)
    body_shape_count: wp.array(dtype=int)  # shapes of each body (nb,)
    shape_type: wp.array(dtype=int)  # 0 sphere, 1 capsule, 2 box (ns,)
    shape_a: wp.array(dtype=vec3)  # sphere centre / capsule p1 / box corner_min, body frame [m] (ns,)
    shape_b: wp.array(dtype=vec3)  # capsule p2 / box corner_max, body frame [m] (ns,)
    shape_radius: wp.array(dtype=f64)  # sphere / capsule radius [m] (ns,)
    shape_volume: wp.array(dtype=f64)  # exact volume [m^3] (ns,)
    shape_voxel_grid: wp.array(dtype=wp.vec3i)  # voxels per axis of a box's buoyancy grid, 0 otherwise (ns,)
    shape_voxel_volume: wp.array(dtype=f64)  # volume of one voxel [m^3] (ns,)
    capsule_slices: int  # slabs along a capsule's cylinder for its buoyancy


@wp.struct
class StateArrays:
    """Time-varying state of N candidates."""

    q: wp.array2d(dtype=f64)  # generalized coordinates, MuJoCo qpos layout (N, nq)
    qd: wp.array2d(dtype=f64)  # generalized velocities, MuJoCo qvel layout (N, nv)
    contact_disp: wp.array2d(dtype=vec3)  # contact point minus its anchor [m] (N, ncp)
    contact_slide: wp.array2d(dtype=f64)  # accumulated anchor travel [m] (N, ncp)
    time: wp.array(dtype=f64)  # simulated time [s] (N,)
    failed: wp.array(dtype=int)  # 1 once the state went non-finite; then frozen (N,)
    ball_pos: wp.array2d(dtype=vec3)  # thrown balls' centres [m] (N, nballs)
    ball_vel: wp.array2d(dtype=vec3)  # [m/s] (N, nballs)
    ball_rot: wp.array2d(dtype=quat)  # (N, nballs)
    ball_omega: wp.array2d(dtype=vec3)  # angular velocity, world [rad/s] (N, nballs)


@wp.struct
class DataArrays:
    """Per-step scratch derived from the state (world axes, spatial quantities about o)."""

    body_rot: wp.array2d(dtype=quat)  # world orientation (N, nb)
    body_pos: wp.array2d(dtype=vec3)  # world CoM position [m] (N, nb)
    body_anchor: wp.array2d(dtype=vec3)  # world position of the joint to the parent [m] (root: its origin) (N, nb)
    body_twist: wp.array2d(dtype=spvec)  # spatial velocity (w, v_o) (N, nb)
    body_bias: wp.array2d(dtype=spvec)  # velocity-product acceleration c (N, nb)
    dof_motion: wp.array2d(dtype=spvec)  # motion subspace columns S (N, nv)
    body_fext: wp.array2d(dtype=spvec)  # external spatial force about o [N m, N] (N, nb)
    body_art_inertia: wp.array2d(dtype=spmat)  # ABA articulated inertia (N, nb)
    body_art_bias: wp.array2d(dtype=spvec)  # ABA articulated bias force (N, nb)
    dof_aba_w: wp.array2d(dtype=spvec)  # ABA W = U D^-1 (U = I^A S; ball joints: world axes) (N, nv)
    dof_aba_y: wp.array2d(dtype=f64)  # ABA y = D^-1 (tau - S^T p^A) (ball joints: world axes) (N, nv)
    body_acc: wp.array2d(dtype=spvec)  # spatial acceleration + a_0 (N, nb)
    body_force: wp.array2d(dtype=spvec)  # RNEA body force (N, nb)
    body_composite: wp.array2d(dtype=spmat)  # CRBA composite inertia (N, nb)
    contact_normal_force: wp.array2d(dtype=f64)  # ground normal force per contact point [N] (N, ncp)
    body_drag: wp.array2d(dtype=spvec)  # liquid drag on each body, spatial force about o (N, nb)
    body_buoyancy: wp.array2d(dtype=spvec)  # buoyancy on each body, spatial force about o (N, nb)
    body_added_inertia: wp.array2d(dtype=spmat)  # liquid added mass as a spatial inertia about o (N, nb)
    added_mass_on: wp.array(dtype=int)  # 1 while body_added_inertia holds this step's added mass (N,)
    tau: wp.array2d(dtype=f64)  # applied generalized force (N, nv)
    qdd: wp.array2d(dtype=f64)  # generalized acceleration (N, nv)


@wp.struct
class JointControlArrays:
    """Joint-space commands; rows are per candidate or one shared row (index cid % rows).

    tau = ctrl_tau + ctrl_kp (ctrl_q_target - q) - ctrl_kd qd, then clamped to the
    actuator limits (the root's 6 DOFs are unactuated).
    """

    ctrl_tau: wp.array2d(dtype=f64)  # feed-forward generalized force (1|N, nv)
    ctrl_q_target: wp.array2d(dtype=f64)  # PD target pose, qpos layout (1|N, nq)
    ctrl_kp: wp.array2d(dtype=f64)  # PD stiffness [N m/rad] (1|N, nv)
    ctrl_kd: wp.array2d(dtype=f64)  # PD damping [N m s/rad] (1|N, nv)


@wp.struct
class LiquidArrays:
    """Liquid schedules: piecewise linear in time, one row per candidate or one shared row.

    knot_value = (level [m], density [kg/m^3], viscosity, drag coefficient); the viscosity is the
    ratio to water's in the seed's drag model, the dynamic viscosity [Pa s] in the Reynolds model.
    """

    knot_time: wp.array2d(dtype=f64)  # [s], increasing along a row (1|N, K)
    knot_value: wp.array2d(dtype=wp.vec4d)  # (1|N, K)
    drag_model: wp.array(dtype=int)  # 0 the seed's (C_d mu), 1 Reynolds-number C_d(Re) (1|N,), rows as knot_time
    added_mass: wp.array(dtype=int)  # 1: immersed bodies and balls carry added mass (1|N,)


@wp.struct
class BallArrays:
    """Thrown balls (kernels/balls.py); candidate cid reads row cid % rows (one row per candidate, one shared
    row, or a repeating period of rows)."""

    ball_launch_time: wp.array2d(dtype=f64)  # [s] (1|N, nballs)
    ball_launch_offset: wp.array2d(dtype=vec3)  # start position from the pelvis, character frame [m] (1|N, nballs)
    ball_launch_velocity: wp.array2d(dtype=vec3)  # character frame [m/s] (1|N, nballs)
    ball_radius: wp.array(dtype=f64)  # [m] (1|N,)
    ball_mass: wp.array(dtype=f64)  # [kg] (1|N,)
    ball_friction: wp.array(dtype=f64)  # Coulomb coefficient against the character and ground (1|N,)
    ball_stiffness: wp.array(dtype=f64)  # contact spring [N/m] (1|N,)
    ball_damping: wp.array(dtype=f64)  # contact damper [N s/m] (1|N,)
