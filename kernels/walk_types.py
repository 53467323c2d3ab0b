"""Kernel-side data of the walking controller (SPEC section 6), kept apart as Model/State/Data.

- ControllerArrays: the controller's static description (joint roles, gains,
  trajectory components) plus per-candidate parameters (trajectory knots,
  swing-foot trajectories, step time); rows 1|N, read as ``a[cid % rows]``.
- CommandArrays: user commands over time (desired sagittal and coronal speed,
  step width, heading), piecewise linear like the liquid schedules.
- ControllerStateArrays: the controller's own time-varying state (stance,
  phase, swing start, learned velocity curves, IPM offset, instability).
- ControllerDataArrays: per-step scratch (joint targets and torques).
- MetricArrays: per-candidate measurements accumulated during the walk.

Roles name the joints a SIMBICON controller drives; STANCE_/SWING_ roles
resolve to the left or right body by the current stance (column 0: left
stance, column 1: right stance). A role's body is the child of its joint.
"""

import warp as wp

from .spatial import f64, quat, vec3

wp.set_module_options({"enable_backward": False})

ROLE_ROOT = wp.constant(0)  # the pelvis itself (virtual pelvis target of the stance-hip rule)
ROLE_BACK = wp.constant(1)  # pelvis_torso
ROLE_NECK = wp.constant(2)  # torso_head
ROLE_STANCE_SHOULDER = wp.constant(3)
ROLE_SWING_SHOULDER = wp.constant(4)
ROLE_STANCE_ELBOW = wp.constant(5)
ROLE_SWING_ELBOW = wp.constant(6)
ROLE_STANCE_HIP = wp.constant(7)
ROLE_SWING_HIP = wp.constant(8)
ROLE_STANCE_KNEE = wp.constant(9)
ROLE_SWING_KNEE = wp.constant(10)
ROLE_STANCE_ANKLE = wp.constant(11)
ROLE_SWING_ANKLE = wp.constant(12)
ROLE_STANCE_TOE = wp.constant(13)
ROLE_SWING_TOE = wp.constant(14)
NUM_ROLES = wp.constant(15)

CURVE_KNOTS = wp.constant(10)  # velocity-curve learning points over the phase (SPEC section 6.10)

# Columns of ControllerArrays.params: scalar parameters that may differ per candidate
P_STEP_TIME = wp.constant(0)  # step duration T [s]
P_SWING_PLANE = wp.constant(1)  # swing-leg IK plane turned about the vertical [rad] (the free DOF)
P_IPM_SAGITTAL = wp.constant(2)  # IPM step scale, sagittal
P_IPM_CORONAL = wp.constant(3)  # IPM step scale, coronal
P_IPM_SHORTENING = wp.constant(4)  # sagittal step shortened by V_d / this [1/s]
P_VF_SAGITTAL_GAIN = wp.constant(5)  # desired COM acceleration per m/s of sagittal speed error [1/s]
P_VF_CORONAL_POS = wp.constant(6)  # per m of coronal COM offset [1/s^2]
P_VF_CORONAL_VEL = wp.constant(7)  # per m/s of coronal speed error [1/s]
P_VF_MAX_SAGITTAL = wp.constant(8)  # |F_z| bound [N]
P_VF_MAX_CORONAL = wp.constant(9)  # |F_x| bound [N]
P_VF_ANKLE_MAX = wp.constant(10)  # bound of the virtual-force torque on the stance ankle [N m]
P_HIP_MAX_TWIST = wp.constant(11)  # bound of the stance hip's twist torque [N m]
P_HIP_DAMPING = wp.constant(12)  # stance-hip relative-rotation damping [N m s^2/rad^2]
P_DELTA_KP = wp.constant(13)  # IPM offset PD gain on the step speed error [m per m/s]
P_DELTA_KD = wp.constant(14)  # IPM offset PD gain on its change [m per m/s]
P_DRAG_COMPENSATION = wp.constant(15)  # fraction of each non-stance link's liquid drag compensated by its joints
P_VF_DRAG_FEEDFORWARD = wp.constant(16)  # fraction of the whole body's sagittal drag added to the virtual force
P_STEP_NARROWING = wp.constant(17)  # step-averaged sagittal drag / apparent weight at which the step width halves (0: never narrowed)
P_PELVIS_DRAG_PITCH = wp.constant(18)  # pelvis pitch target turned by this x atan(step-averaged sagittal drag / apparent weight)
NUM_PARAMS = 19


@wp.struct
class ControllerArrays:
    """Walking controller description and parameters."""

    role_body: wp.array2d(dtype=int)  # child body of each role's joint, per stance (NUM_ROLES, 2)
    role_frame: wp.array(dtype=int)  # FRAME_PARENT or FRAME_CHARACTER target frame of each role (NUM_ROLES,)
    body_kp: wp.array(dtype=f64)  # PD stiffness of the body's parent joint (root: virtual pelvis PD) [N m/rad] (nb,)
    body_kd: wp.array(dtype=f64)  # PD damping [N m s/rad] (nb,)
    body_scale: wp.array(dtype=vec3)  # per-axis torque scale in the child frame (nb,)
    comp_role: wp.array(dtype=int)  # role driven by each component, -1 for the swing-foot curves (nc,)
    comp_axis: wp.array(dtype=vec3)  # rotation axis of the component (role frame) (nc,)
    comp_reverse: wp.array(dtype=int)  # negate the angle on stance: 0 never, 1 left stance, 2 right stance (nc,)
    comp_fb_axis: wp.array(dtype=vec3)  # balance feedback projection axis, character frame (nc,)
    comp_fb_gain_d: wp.array(dtype=f64)  # balance feedback gain c_d on d [rad/m] (nc,)
    comp_fb_gain_v: wp.array(dtype=f64)  # balance feedback gain c_v on v [rad s/m] (nc,)
    comp_knots: wp.array(dtype=int)  # number of knots of each component (nc,)
    knot_phase: wp.array3d(dtype=f64)  # knot phases (1|N, nc, K)
    knot_value: wp.array3d(dtype=f64)  # knot angles [rad] (1|N, nc, K)
    swing_height_comp: int  # curve: swing ankle height above the ground [m] over the phase
    swing_sagittal_comp: int  # curve: manual swing ankle offset ahead of the swing hip [m]
    swing_coronal_comp: int  # curve: manual swing ankle offset outward of the swing hip [m]
    params: wp.array2d(dtype=f64)  # per-candidate scalars, columns P_* above (1|N, NUM_PARAMS)
    # heavy-liquid set: offsets added to the scalars and knot values, weighted by heavy_weight (walker.py)
    heavy_params: wp.array(dtype=f64)  # offsets of the scalars, columns P_* (NUM_PARAMS,)
    heavy_knot_value: wp.array3d(dtype=f64)  # offsets of the knot values (1, nc, K)
    heavy_factor_low: f64  # liquid drag factor (drag.py liquid_drag_factor) at and below which the weight is 0
    heavy_factor_high: f64  # ... at and above which it is 1 (both 0: no heavy-liquid set)
    # deep-liquid set: offsets added to the scalars and knot values, weighted by level_weight (walker.py)
    deep_params: wp.array(dtype=f64)  # offsets of the scalars, columns P_* (NUM_PARAMS,)
    deep_knot_value: wp.array3d(dtype=f64)  # offsets of the knot values (1, nc, K)
    deep_level_low: f64  # liquid level [m] at and below which the weight is 0
    deep_level_high: f64  # ... at and above which it is 1 (both 0: no deep-liquid set)
    # deep-heavy-liquid set: offsets added after the deep set's, weighted by deep_heavy_weight (walker.py)
    deep_heavy_params: wp.array(dtype=f64)  # offsets of the scalars, columns P_* (NUM_PARAMS,)
    deep_heavy_knot_value: wp.array3d(dtype=f64)  # offsets of the knot values (1, nc, K)
    deep_heavy_level_low: f64  # liquid level [m] at and below which its level weight is 0
    deep_heavy_level_high: f64  # ... at and above which it is 1 (both 0: no deep-heavy-liquid set)
    deep_heavy_speed_low: f64  # desired sagittal speed [m/s] up to which its speed weight is 1
    deep_heavy_speed_high: f64  # ... from which it is 0
    # state combiner (SPEC 6.11): trajectory sets on a grid of desired speeds x liquid levels
    variant_count: int  # 0: no variants, the knot arrays above are used
    variant_speeds: wp.array(dtype=f64)  # increasing [m/s] (NS,)
    variant_levels: wp.array(dtype=f64)  # increasing [m] (NL,)
    variant_phase: wp.array3d(dtype=f64)  # knot phases of variant s * NL + l (NS NL, nc, K)
    variant_value: wp.array3d(dtype=f64)  # knot values (NS NL, nc, K)
    back_level_slope: f64  # last pelvis_torso.x knot = slope * level + intercept when variants exist [rad/m]
    back_level_intercept: f64  # [rad]
    back_comp: int  # the pelvis_torso.x curve the level rule sets (-1: none, or the rule off)
    back_basis: wp.array3d(dtype=f64)  # 1 at back_comp's last knot, else 0 (1, nc, K): that knot's cardinal function
    transition_phase: f64  # earliest phase for a foot-contact stance swap
    transition_force: f64  # swing-foot vertical ground force that swaps stance [N]
    step_limit: f64  # |IPM step| <= step_limit * leg_length
    leg_length: f64  # [m]
    stance_hip_max_velocity: f64  # [rad/s]
    ik_velocity_limit: f64  # bound of IK desired joint rates [rad/s]
    fall_height: f64  # pelvis height below which the character has fallen [m]
    fall_tilt_cos: f64  # cos of the torso tilt from vertical beyond which it has fallen
    delta_max: f64  # |IPM offset| bound [m] (SPEC: 0.09)
    delta_rate: f64  # bound of the IPM offset's change in one step [m]
    curve_threshold: f64  # velocity-curve instability threshold (mean relative variation)
    curve_threshold_start: f64  # threshold until 5 stable steps in a row (at the start, after every unstable step)
    curve_reset_steps: int  # reset the curves after more than this many unstable steps in a row
    learn: int  # 1: learn velocity curves and IPM offset; 0: fixed curves at V_d, Delta = 0
    manual_swing: int  # 1: manual swing-foot trajectory during ascent when stable
    warmup: f64  # metrics (energy, speed, ...) accumulate after this time [s]


@wp.struct
class CommandArrays:
    """Commands over time: (sagittal speed [m/s], coronal speed [m/s], step width [m], heading [rad])."""

    knot_time: wp.array2d(dtype=f64)  # (1|N, K)
    knot_value: wp.array2d(dtype=wp.vec4d)  # (1|N, K)


@wp.struct
class ControllerStateArrays:
    """Time-varying controller state of N candidates."""

    stance: wp.array(dtype=int)  # 0 left stance, 1 right stance (N,)
    phase: wp.array(dtype=f64)  # phase in the step, 0..1 (N,)
    swing_start: wp.array(dtype=vec3)  # swing ankle minus COM at the start of the step, character frame [m] (N,)
    steps: wp.array(dtype=int)  # completed steps (N,)
    curve_sagittal: wp.array2d(dtype=f64)  # learned sagittal speed multipliers at CURVE_KNOTS phases (N, 10)
    curve_coronal: wp.array2d(dtype=f64)  # learned coronal speeds [m/s], left stance then right (N, 20)
    obs_sum: wp.array2d(dtype=f64)  # this step's sagittal (0..9) and coronal (10..19) speed sums per knot (N, 20)
    obs_count: wp.array2d(dtype=f64)  # samples per knot (N, 10)
    prev_coronal_mean: wp.array(dtype=f64)  # mean observed coronal speed of the previous step [m/s] (N,)
    step_speed_sum: wp.array(dtype=f64)  # integral of sagittal COM speed over this step [m] (N,)
    step_duration: wp.array(dtype=f64)  # elapsed time in this step [s] (N,)
    delta: wp.array(dtype=f64)  # learned IPM sagittal offset [m] (N,)
    prev_speed_error: wp.array(dtype=f64)  # last step's mean sagittal speed error [m/s] (N,)
    unstable: wp.array(dtype=int)  # 1: the last step was unstable -> IPM for this whole step (N,)
    unstable_run: wp.array(dtype=int)  # consecutive unstable steps (N,)
    stable_steps: wp.array(dtype=int)  # consecutive stable steps (N,)
    prev_target: wp.array2d(dtype=vec3)  # last two steps' joint targets by role (rotation vectors), f_acc (N, 2 NUM_ROLES)
    target_age: wp.array(dtype=int)  # control steps since the last stance swap (targets are continuous after 2) (N,)
    manual_weight: wp.array(dtype=f64)  # blend of the manual swing target (1) vs the IPM target (0) (N,)
    fallen: wp.array(dtype=int)  # 1 once fallen; the candidate is then frozen (N,)
    mean_drag: wp.array(dtype=vec3)  # total liquid drag on the character, averaged over ~a step [N], world (N,)


@wp.struct
class ControllerDataArrays:
    """Per-step controller scratch."""

    role_target: wp.array2d(dtype=quat)  # composed target orientation per role (N, NUM_ROLES)
    body_target: wp.array2d(dtype=quat)  # target orientation of each body's joint, in its frame (N, nb)
    body_target_w: wp.array2d(dtype=vec3)  # desired relative angular velocity [rad/s], world (N, nb)
    body_frame: wp.array2d(dtype=int)  # frame of the target: FRAME_PARENT / FRAME_CHARACTER (N, nb)
    joint_torque: wp.array2d(dtype=vec3)  # torque on each body from its parent joint, world [N m] (N, nb)
    subtree_force: wp.array2d(dtype=wp.spatial_vectord)  # scratch spatial force sums (N, nb)
    swing_target: wp.array(dtype=vec3)  # world target of the swing ankle [m] (N,)
    effort: wp.array(dtype=f64)  # sum of |actuator torque| after the torque limits, this step [N m] (N,)
    demand: wp.array(dtype=f64)  # largest |actuator torque| asked for / its limit, this step (N,)
    target_accel: wp.array(dtype=f64)  # sum |theta_d''| this step [rad/s^2], 0 before the warm-up (f_acc) (N,)


@wp.struct
class MetricArrays:
    """Per-candidate measurements (accumulated after ``warmup`` unless noted)."""

    fell: wp.array(dtype=int)  # 1 if the character fell (N,)
    fall_time: wp.array(dtype=f64)  # [s], -1 if it did not fall (N,)
    unstable_steps: wp.array(dtype=int)  # unstable steps after the warm-up (N,)
    max_stance_slip: wp.array(dtype=f64)  # largest stance-foot anchor travel in one step [m] (every step after the first) (N,)
    energy: wp.array(dtype=f64)  # integral of sum |actuator torque| (limited; no joint-limit torque) [N m s] (N,)
    drag: wp.array(dtype=f64)  # integral of sum over joints |drag torque about the joint| [N m s] (N,)
    accel: wp.array(dtype=f64)  # integral of 0.25 sum |theta_d''| + 0.75 sum |theta''| [rad/s] (N,)
    window_time: wp.array(dtype=f64)  # time accumulated in the metric window [s] (N,)
    distance: wp.array(dtype=f64)  # integral of sagittal COM speed (character frame) [m] (N,)
    coronal_distance: wp.array(dtype=f64)  # integral of coronal COM speed [m] (N,)
    desired_distance: wp.array(dtype=f64)  # integral of the commanded sagittal speed [m] (N,)
    delta_sum: wp.array(dtype=f64)  # integral of |Delta| [m s] (N,)
    torque_demand: wp.array(dtype=f64)  # integral of the largest |actuator torque| asked for / its limit [s] (N,)
    saturated_time: wp.array(dtype=f64)  # time some actuator torque asked for exceeds its limit [s] (N,)
    drag_force: wp.array(dtype=f64)  # integral of the whole body's drag along the character's forward axis [N s] (N,)
    ground_force: wp.array(dtype=f64)  # integral of the ground's normal force on the character [N s] (N,)
