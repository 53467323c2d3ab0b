"""Joint targets from the trajectories (SPEC 6.2, 6.6, 6.11): Catmull-Rom curves of the phase,
the state combiner over desired speeds and liquid levels, the stance-ankle balance feedback."""

import warp as wp

from .codes import REVERSE_LEFT, REVERSE_RIGHT
from .controller import catmull_rom, combiner_weights
from .spatial import ONE, ZERO, f64, quat, vec3
from .types import ModelArrays
from .walk_types import NUM_ROLES, ControllerArrays, ControllerDataArrays
from .walker import Walker

wp.set_module_options({"enable_backward": False})


@wp.func
def bracket(values: wp.array(dtype=f64), x: f64):
    """Indices of the two grid values around x and their state-combiner weights (nearest outside)."""
    n = values.shape[0]
    i = int(0)
    while i + 2 < n and values[i + 1] < x:
        i = i + 1
    j = wp.min(i + 1, n - 1)
    if i == j:
        return i, j, ONE, ZERO
    wt = combiner_weights(x, values[i], values[j])
    return i, j, wt[0], wt[1]


@wp.func
def variant_blend(w: Walker, ctrl: ControllerArrays, c: int, phase: f64) -> f64:
    """The state combiner's blend of curve ``c`` at ``phase`` over the sets around the desired speed
    and the liquid level, with second-order weights per dimension (SPEC 6.11). Blending the curves'
    values at the phase is the limit of the seed's blend of k resampled keys as k grows."""
    s1, s2, ws1, ws2 = bracket(ctrl.variant_speeds, w.command[0])
    l1, l2, wl1, wl2 = bracket(ctrl.variant_levels, w.level)
    nl = ctrl.variant_levels.shape[0]
    n = ctrl.comp_knots[c]
    v = ws1 * (wl1 * catmull_rom(phase, ctrl.variant_phase, ctrl.variant_value, s1 * nl + l1, c, n)
               + wl2 * catmull_rom(phase, ctrl.variant_phase, ctrl.variant_value, s1 * nl + l2, c, n))  # fmt: skip
    v = v + ws2 * (wl1 * catmull_rom(phase, ctrl.variant_phase, ctrl.variant_value, s2 * nl + l1, c, n)
                   + wl2 * catmull_rom(phase, ctrl.variant_phase, ctrl.variant_value, s2 * nl + l2, c, n))  # fmt: skip
    return v


@wp.func(inline=True)
def curve(w: Walker, ctrl: ControllerArrays, c: int, phase: f64) -> f64:
    """Value of controller curve ``c`` at ``phase``: the candidate's curve, or with variants their
    blend (variant_blend), in which, with the level rule on (back_comp >= 0), every set's last
    pelvis-torso key is theta_d = slope h + intercept [rad] at the liquid level h now (its other keys
    stay the sets').
    The spline is linear in its key values and the blend's weights sum to 1, so that is the blend
    plus (rule - the blended last key) times the last key's cardinal function.
    Either way w.heavy, w.deep and w.deep_heavy times the curves of the heavy-, deep- and deep-heavy-liquid
    offsets are added (the same knot phases)."""
    n = ctrl.comp_knots[c]
    if ctrl.variant_count == 0:
        v = catmull_rom(phase, ctrl.knot_phase, ctrl.knot_value, w.row, c, n)
    else:
        v = variant_blend(w, ctrl, c, phase)
        if c == ctrl.back_comp:
            rule = ctrl.back_level_slope * w.level + ctrl.back_level_intercept
            last = variant_blend(w, ctrl, c, ctrl.variant_phase[0, c, n - 1])
            v = v + (rule - last) * catmull_rom(phase, ctrl.variant_phase, ctrl.back_basis, 0, c, n)
    if w.heavy > ZERO:
        v = v + w.heavy * catmull_rom(phase, ctrl.knot_phase, ctrl.heavy_knot_value, 0, c, n)
    if w.deep > ZERO:
        v = v + w.deep * catmull_rom(phase, ctrl.knot_phase, ctrl.deep_knot_value, 0, c, n)
    if w.deep_heavy > ZERO:
        v = v + w.deep_heavy * catmull_rom(phase, ctrl.knot_phase, ctrl.deep_heavy_knot_value, 0, c, n)
    return v


@wp.func
def balance_feedback(angle: f64, fb_axis: vec3, gain_d: f64, gain_v: f64, d: vec3, v: vec3) -> f64:
    """Balance feedback theta_d = theta_d0 + c_d d + c_v v [rad] (SPEC 6.6): d, v the COM offset [m]
    and velocity [m/s] relative to the stance foot, character frame, projected on ``fb_axis``."""
    return angle + gain_d * wp.dot(d, fb_axis) + gain_v * wp.dot(v, fb_axis)


@wp.func
def compute_targets(w: Walker, model: ModelArrays, ctrl: ControllerArrays, cdata: ControllerDataArrays):
    """Compose every role's target from its trajectory components; map roles to bodies.

    Reads: the trajectories (ctrl), w (phase, stance, d, v, command, level).
    Writes: cdata.role_target, cdata.body_target, cdata.body_target_w (zero), cdata.body_frame.
    """
    cid = w.cid
    nb = model.body_parent.shape[0]
    for r in range(NUM_ROLES):
        cdata.role_target[cid, r] = quat(ZERO, ZERO, ZERO, ONE)
    for c in range(ctrl.comp_role.shape[0]):
        r = ctrl.comp_role[c]
        if r >= 0:
            angle = curve(w, ctrl, c, w.phase)
            rev = ctrl.comp_reverse[c]
            if (rev == REVERSE_LEFT and w.stance == 0) or (rev == REVERSE_RIGHT and w.stance == 1):
                angle = -angle
            angle = balance_feedback(angle, ctrl.comp_fb_axis[c], ctrl.comp_fb_gain_d[c], ctrl.comp_fb_gain_v[c], w.d, w.v)
            cdata.role_target[cid, r] = wp.quat_from_axis_angle(ctrl.comp_axis[c], angle) * cdata.role_target[cid, r]
    for i in range(nb):
        cdata.body_target[cid, i] = quat(ZERO, ZERO, ZERO, ONE)
        cdata.body_target_w[cid, i] = vec3(ZERO, ZERO, ZERO)
        cdata.body_frame[cid, i] = 0
    for r in range(1, NUM_ROLES):
        b = ctrl.role_body[r, w.stance]
        cdata.body_target[cid, b] = cdata.role_target[cid, r]
        cdata.body_frame[cid, b] = ctrl.role_frame[r]
