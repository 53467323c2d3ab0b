"""Walker state and sensing: what every controller stage of one control step reads (SPEC 6).

``Walker`` holds the quantities of the current control step of one candidate (COM, character
frame, commands, stance, liquid); the other funcs here are the sensors it is built from
(joint anchors, ground forces, foot slide, centre of mass). World frame y up [m, m/s].
"""

import warp as wp

from .controller import apparent_gravity, heading_of, uniform_curve
from .drag import liquid_drag_factor
from .schedule import schedule_at
from .spatial import ONE, ZERO, f64, quat, vec3
from .types import DataArrays, ModelArrays, StateArrays
from .walk_types import (
    CURVE_KNOTS,
    P_STEP_TIME,
    ROLE_STANCE_ANKLE,
    CommandArrays,
    ControllerArrays,
    ControllerStateArrays,
)

wp.set_module_options({"enable_backward": False})

@wp.struct
class Walker:
    """Quantities of the current control step shared by the stages (one candidate)."""

    cid: int
    row: int  # parameter row (cid % rows)
    stance: int
    phase: f64
    origin: vec3  # reference point o of the spatial quantities
    com: vec3  # [m]
    com_vel: vec3  # [m/s], world
    d: vec3  # COM minus stance foot, character frame [m]
    v: vec3  # COM velocity, character frame [m/s]
    char_rot: quat  # character frame (pelvis heading)
    command: wp.vec4d  # (V_sagittal, V_coronal, step width, heading)
    target_speed: wp.vec2d  # learned instantaneous targets (sagittal, coronal) [m/s]
    level: f64  # liquid level now [m]
    heavy: f64  # weight in [0, 1] of the heavy-liquid offsets on the scalars and curves (heavy_weight)
    deep: f64  # weight in [0, 1] of the deep-liquid offsets on the scalars and curves (level_weight)
    deep_heavy: f64  # weight in [0, 1] of the deep-heavy-liquid offsets (deep_heavy_weight)
    g_eff: f64  # apparent gravity (weight minus buoyancy, per unit mass) [m/s^2]
    drag_accel: vec3  # averaged liquid drag per unit mass, world, horizontal [m/s^2]
    side: f64  # +1 if the swing leg is the left one
    com_offset: f64  # desired coronal COM offset from the stance foot [m]


@wp.func
def heavy_weight(ctrl: ControllerArrays, liquid: wp.vec4d, drag_model: int) -> f64:
    """Weight of the heavy-liquid set in ``liquid`` = (level, density, viscosity, C_d): 0 without liquid
    (level <= 0) or without a set, else the liquid's drag factor (liquid_drag_factor) mapped linearly
    from 0 at heavy_factor_low to 1 at heavy_factor_high, clamped."""
    if liquid[0] <= ZERO or ctrl.heavy_factor_high <= ctrl.heavy_factor_low:
        return ZERO
    f = liquid_drag_factor(liquid, drag_model)
    return wp.clamp((f - ctrl.heavy_factor_low) / (ctrl.heavy_factor_high - ctrl.heavy_factor_low), ZERO, ONE)


@wp.func
def level_weight(liquid: wp.vec4d, low: f64, high: f64) -> f64:
    """Weight of a level-weighted liquid set in ``liquid`` = (level [m], density, viscosity, C_d): 0 without
    liquid (level or density <= 0) or without a set (high <= low), else the level mapped linearly from 0 at
    ``low`` to 1 at ``high``, clamped."""
    if liquid[0] <= ZERO or liquid[1] <= ZERO or high <= low:
        return ZERO
    return wp.clamp((liquid[0] - low) / (high - low), ZERO, ONE)


@wp.func
def deep_heavy_weight(ctrl: ControllerArrays, liquid: wp.vec4d, heavy: f64, speed: f64) -> f64:
    """Weight of the deep-heavy-liquid set: the heavy set's weight ``heavy`` times its level weight (level_weight
    over deep_heavy_level_low/high) times its speed weight, 1 up to a desired sagittal ``speed`` [m/s] of
    deep_heavy_speed_low, 0 from deep_heavy_speed_high, linear between."""
    level = level_weight(liquid, ctrl.deep_heavy_level_low, ctrl.deep_heavy_level_high)
    if heavy <= ZERO or level <= ZERO:  # also without a set (level 0)
        return ZERO
    fade = wp.clamp((ctrl.deep_heavy_speed_high - speed) / (ctrl.deep_heavy_speed_high - ctrl.deep_heavy_speed_low), ZERO, ONE)
    return heavy * level * fade


@wp.func
def param(w: Walker, ctrl: ControllerArrays, k: int) -> f64:
    """Controller scalar k (columns P_* of ControllerArrays.params) of candidate w.cid, plus w.heavy
    times its heavy-liquid offset, w.deep times its deep-liquid offset and w.deep_heavy times its
    deep-heavy-liquid offset."""
    v = ctrl.params[w.cid % ctrl.params.shape[0], k] + w.heavy * ctrl.heavy_params[k] + w.deep * ctrl.deep_params[k]
    if w.deep_heavy > ZERO:
        v = v + w.deep_heavy * ctrl.deep_heavy_params[k]
    return v


@wp.func
def in_window(ctrl: ControllerArrays, t: f64, dt: f64) -> bool:
    """Whether the step of ``dt`` [s] starting at time ``t`` [s] is in the metrics window: its index
    round(t / dt) is at least round(warmup / dt), so that the rounding of the accumulated time
    neither adds a step to the window nor drops one."""
    return wp.round(t / dt) >= wp.round(ctrl.warmup / dt)


@wp.func
def joint_anchor(cid: int, data: DataArrays, body: int) -> vec3:
    """World position of the joint between ``body`` and its parent [m] (from eval_kinematics)."""
    return data.body_anchor[cid, body]


@wp.func
def body_ground_force(cid: int, model: ModelArrays, data: DataArrays, body: int) -> f64:
    """Vertical ground force on one body [N] (sum over its contact points)."""
    f = ZERO
    start = model.body_contact_start[body]
    for j in range(start, start + model.body_contact_count[body]):
        f = f + data.contact_normal_force[cid, j]
    return f


@wp.func
def foot_ground_force(cid: int, model: ModelArrays, data: DataArrays, foot: int, toes: int) -> f64:
    """Vertical ground force on a foot and its toes [N]."""
    return body_ground_force(cid, model, data, foot) + body_ground_force(cid, model, data, toes)


@wp.func
def body_slide(cid: int, model: ModelArrays, state: StateArrays, body: int) -> f64:
    """Largest accumulated slide of one body's contact points since the last reset [m]."""
    slide = ZERO
    start = model.body_contact_start[body]
    for j in range(start, start + model.body_contact_count[body]):
        slide = wp.max(slide, state.contact_slide[cid, j])
    return slide


@wp.func
def center_of_mass(cid: int, model: ModelArrays, data: DataArrays, origin: vec3):
    """COM position [m] and velocity [m/s] of the whole character, world."""
    m = ZERO
    p = vec3(ZERO, ZERO, ZERO)
    v = vec3(ZERO, ZERO, ZERO)
    for i in range(model.body_parent.shape[0]):
        mi = model.body_mass[i]
        pos = data.body_pos[cid, i]
        tw = data.body_twist[cid, i]
        m = m + mi
        p = p + mi * pos
        v = v + mi * (wp.spatial_bottom(tw) + wp.cross(wp.spatial_top(tw), pos - origin))
    return p / m, v / m


@wp.func
def model_mass(model: ModelArrays) -> f64:
    """Total mass of the character [kg]."""
    m = ZERO
    for i in range(model.body_parent.shape[0]):
        m = m + model.body_mass[i]
    return m


@wp.func
def make_walker(
    cid: int, model: ModelArrays, ctrl: ControllerArrays, cmd: CommandArrays, cs: ControllerStateArrays,
    state: StateArrays, data: DataArrays, liquid: wp.vec4d, drag_model: int,
) -> Walker:  # fmt: skip
    """The shared quantities of this control step of ``cid`` in ``liquid`` = (level [m], density, viscosity,
    C_d) of ``drag_model``.

    Reads: data (poses, twists, liquid forces), cmd at state.time, cs.stance, cs.phase, the curves.
    Writes: cs.mean_drag (the liquid drag on the character, averaged over about a step).
    """
    w = Walker()
    w.cid = cid
    w.level = liquid[0]
    w.heavy = heavy_weight(ctrl, liquid, drag_model)
    w.deep = level_weight(liquid, ctrl.deep_level_low, ctrl.deep_level_high)
    w.row = cid % ctrl.knot_phase.shape[0]
    w.origin = data.body_pos[cid, 0]
    com, com_vel = center_of_mass(cid, model, data, w.origin)
    w.com = com
    w.com_vel = com_vel
    w.char_rot = heading_of(data.body_rot[cid, 0])
    w.command = schedule_at(state.time[cid], cmd.knot_time, cmd.knot_value, cid % cmd.knot_time.shape[0])
    w.deep_heavy = deep_heavy_weight(ctrl, liquid, w.heavy, w.command[0])
    w.v = wp.quat_rotate_inv(w.char_rot, com_vel)
    # liquid forces on the whole character: buoyancy now, drag averaged over about a step
    drag = vec3(ZERO, ZERO, ZERO)
    lift = ZERO
    for i in range(model.body_parent.shape[0]):
        drag = drag + wp.spatial_bottom(data.body_drag[cid, i])
        lift = lift + wp.spatial_bottom(data.body_buoyancy[cid, i])[1]
    mass = model_mass(model)
    rate = wp.min(model.timestep / param(w, ctrl, P_STEP_TIME), ONE)
    f = cs.mean_drag[cid]
    f = f + (vec3(drag[0], ZERO, drag[2]) - f) * rate
    cs.mean_drag[cid] = f
    w.drag_accel = f / mass
    w.g_eff = apparent_gravity(wp.length(model.gravity), lift, mass)
    return set_stance(w, ctrl, cs, data, cs.stance[cid])


@wp.func
def sagittal_drag_accel(w: Walker) -> f64:
    """The step-averaged liquid drag per unit mass along the heading (character frame z) [m/s^2]:
    negative where it opposes a forward walk."""
    return wp.quat_rotate_inv(w.char_rot, w.drag_accel)[2]


@wp.func
def set_stance(w: Walker, ctrl: ControllerArrays, cs: ControllerStateArrays, data: DataArrays, stance: int) -> Walker:
    """``w`` for ``stance``: the swing side, d (COM minus stance foot, character frame), phase and the
    speed targets (learned velocity curves when learning is on). Reads cs.phase and the curves."""
    w.stance = stance
    w.phase = cs.phase[w.cid]
    w.side = ONE
    if stance == 0:
        w.side = -ONE  # left stance: the swing leg is the right one (-x)
    w.d = wp.quat_rotate_inv(w.char_rot, w.com - data.body_pos[w.cid, ctrl.role_body[ROLE_STANCE_ANKLE, stance]])
    w.target_speed = wp.vec2d(w.command[0], w.command[1])
    if ctrl.learn != 0:
        w.target_speed = wp.vec2d(
            w.command[0] * uniform_curve(w.phase, cs.curve_sagittal, w.cid, 0, CURVE_KNOTS),
            uniform_curve(w.phase, cs.curve_coronal, w.cid, CURVE_KNOTS * stance, CURVE_KNOTS),
        )
    return w
