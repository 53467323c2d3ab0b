"""Stance swap and learning per step (SPEC 6.1, 6.10): the phase's end, the velocity curves, the
instability test and the IPM offset Delta."""

import warp as wp

from .spatial import HALF, ONE, ZERO, f64
from .types import DataArrays, ModelArrays, StateArrays
from .walk_types import (
    CURVE_KNOTS,
    P_DELTA_KD,
    P_DELTA_KP,
    ROLE_STANCE_ANKLE,
    ROLE_STANCE_TOE,
    ROLE_SWING_ANKLE,
    ROLE_SWING_TOE,
    ControllerArrays,
    ControllerStateArrays,
    MetricArrays,
)
from .walker import Walker, body_slide, foot_ground_force, in_window, joint_anchor, param

wp.set_module_options({"enable_backward": False})

STABLE_RUN = wp.constant(5)  # stable steps in a row after which the instability threshold drops to its low value
SAGITTAL_LEARN_SPEED = wp.constant(f64(0.05))  # |V_d| above which the sagittal curve learns [m/s]
RESCALE_MIN_RATIO = wp.constant(f64(0.2))  # observed / desired mean speed above which the curve is rescaled
SAGITTAL_CURVE_MIN = wp.constant(f64(-1.0))  # bounds of the sagittal speed multipliers
SAGITTAL_CURVE_MAX = wp.constant(f64(3.0))
CORONAL_CURVE_MAX = wp.constant(f64(1.0))  # |coronal curve| bound [m/s]


@wp.func
def ipm_offset_update(delta: f64, err: f64, prev_err: f64, kp: f64, kd: f64, delta_max: f64, delta_rate: f64) -> f64:
    """IPM offset Delta after a step [m] (SPEC 6.10): a PD on the step's mean speed error ``err`` [m/s]
    (slower than desired: shorter steps), changing by at most ``delta_rate`` [m] per step, |Delta| <= delta_max."""
    change = wp.clamp(-kp * err - kd * (err - prev_err), -delta_rate, delta_rate)
    return wp.clamp(delta + change, -delta_max, delta_max)


@wp.func
def end_of_step_learning(w: Walker, ctrl: ControllerArrays, cs: ControllerStateArrays, metrics: MetricArrays, counted: bool):
    """Velocity-curve learning, instability detection and the IPM offset update (SPEC 6.10).

    Observed curve o_k: mean sagittal speed / V_d (coronal: m/s) near knot k.
    Mean variation e = mean_k |o_k - c_k| (sagittal and this stance's coronal curve).
    The threshold is curve_threshold_start until STABLE_RUN stable steps in a row (at the start,
    and again after every unstable step), then curve_threshold: the seed's fixed 0.4 with the
    higher start its sections 5.4 and 7.3 call for while the curves converge.
    e < threshold: c_k moves toward o_k by at most e, then the sagittal curve is
    rescaled by 1 / mean(o) and the coronal one shifted by V_c - (mean of the last two
    steps); e >= threshold: unstable (IPM for the whole next step); more than
    ``curve_reset_steps`` unstable steps in a row reset the curves. Delta follows a PD
    on the step's mean speed error, changing by at most delta_rate per step, |Delta| <= delta_max. ``counted``: the step is in the metrics window.

    Reads: cs (observations, curves, counters), w.command. Writes: cs (curves, unstable, unstable_run,
    stable_steps, prev_coronal_mean, delta, prev_speed_error), metrics.unstable_steps.
    """
    cid = w.cid
    if ctrl.learn == 0 or cs.step_duration[cid] <= ZERO:
        return
    vd = w.command[0]
    vc = w.command[1]
    stance = cs.stance[cid]
    cor = CURVE_KNOTS * stance
    sag_ok = wp.abs(vd) > SAGITTAL_LEARN_SPEED
    var = ZERO
    n = ZERO
    mean_sag = ZERO
    mean_cor = ZERO
    for k in range(CURVE_KNOTS):
        cnt = cs.obs_count[cid, k]
        if cnt > ZERO:
            os = cs.obs_sum[cid, k] / cnt
            oc = cs.obs_sum[cid, CURVE_KNOTS + k] / cnt
            if sag_ok:
                var = var + wp.abs(os / vd - cs.curve_sagittal[cid, k])
            var = var + wp.abs(oc - cs.curve_coronal[cid, cor + k])
            mean_sag = mean_sag + os
            mean_cor = mean_cor + oc
            n = n + ONE
    if n == ZERO:
        return
    mean_sag = mean_sag / n
    mean_cor = mean_cor / n
    if sag_ok:
        var = var / (n * f64(2.0))  # mean over both curves' points
    else:
        var = var / n  # the coronal curve's alone
    threshold = ctrl.curve_threshold
    if cs.stable_steps[cid] < STABLE_RUN:
        threshold = ctrl.curve_threshold_start
    if var < threshold:
        cs.unstable[cid] = 0
        cs.unstable_run[cid] = 0
        cs.stable_steps[cid] = cs.stable_steps[cid] + 1
        for k in range(CURVE_KNOTS):
            cnt = cs.obs_count[cid, k]
            if cnt > ZERO:
                if sag_ok:
                    c = cs.curve_sagittal[cid, k]
                    cs.curve_sagittal[cid, k] = c + wp.clamp(cs.obs_sum[cid, k] / cnt / vd - c, -var, var)
                c2 = cs.curve_coronal[cid, cor + k]
                cs.curve_coronal[cid, cor + k] = c2 + wp.clamp(cs.obs_sum[cid, CURVE_KNOTS + k] / cnt - c2, -var, var)
        if sag_ok and mean_sag / vd > RESCALE_MIN_RATIO:
            scale = vd / mean_sag
            for k in range(CURVE_KNOTS):
                cs.curve_sagittal[cid, k] = wp.clamp(cs.curve_sagittal[cid, k] * scale, SAGITTAL_CURVE_MIN, SAGITTAL_CURVE_MAX)
        shift = vc - HALF * (mean_cor + cs.prev_coronal_mean[cid])
        for k in range(CURVE_KNOTS):
            cs.curve_coronal[cid, cor + k] = wp.clamp(cs.curve_coronal[cid, cor + k] + shift, -CORONAL_CURVE_MAX, CORONAL_CURVE_MAX)
    else:
        cs.unstable[cid] = 1
        cs.unstable_run[cid] = cs.unstable_run[cid] + 1
        cs.stable_steps[cid] = 0
        if counted:
            metrics.unstable_steps[cid] = metrics.unstable_steps[cid] + 1
        if cs.unstable_run[cid] > ctrl.curve_reset_steps:
            for k in range(CURVE_KNOTS):
                cs.curve_sagittal[cid, k] = ONE
                cs.curve_coronal[cid, k] = vc
                cs.curve_coronal[cid, CURVE_KNOTS + k] = vc
            cs.unstable_run[cid] = 0
    cs.prev_coronal_mean[cid] = mean_cor
    # IPM offset: a PD on the step's mean speed error; slower than desired -> shorter steps
    err = vd - cs.step_speed_sum[cid] / cs.step_duration[cid]
    cs.delta[cid] = ipm_offset_update(
        cs.delta[cid], err, cs.prev_speed_error[cid], param(w, ctrl, P_DELTA_KP), param(w, ctrl, P_DELTA_KD), ctrl.delta_max,
        ctrl.delta_rate,
    )
    cs.prev_speed_error[cid] = err


@wp.func
def advance_phase(
    w: Walker, model: ModelArrays, ctrl: ControllerArrays, cs: ControllerStateArrays, state: StateArrays,
    data: DataArrays, metrics: MetricArrays,
) -> int:  # fmt: skip
    """Stance swap (SPEC 6.1: swing-foot contact after transition_phase, or phase 1); learning at the end
    of a step.

    Reads: data.contact_normal_force, state.contact_slide, cs.
    Writes at a swap: state.contact_slide (reset), metrics.max_stance_slip, cs (stance, phase, steps, the
    step's observations, swing_start, and end_of_step_learning's).
    Returns the (possibly new) stance.
    """
    cid = w.cid
    stance = cs.stance[cid]
    swing_foot = ctrl.role_body[ROLE_SWING_ANKLE, stance]
    swing_toes = ctrl.role_body[ROLE_SWING_TOE, stance]
    phase = cs.phase[cid]
    contact = foot_ground_force(cid, model, data, swing_foot, swing_toes) > ctrl.transition_force
    if not ((phase > ctrl.transition_phase and contact) or phase >= ONE):
        return stance
    # ---- end of step: slip of the stance foot during the step
    stance_foot = ctrl.role_body[ROLE_STANCE_ANKLE, stance]
    stance_toes = ctrl.role_body[ROLE_STANCE_TOE, stance]
    slip = wp.max(body_slide(cid, model, state, stance_foot), body_slide(cid, model, state, stance_toes))
    for j in range(model.contact_body.shape[0]):
        state.contact_slide[cid, j] = ZERO
    if cs.steps[cid] > 0:  # the first step starts from a standing pose
        metrics.max_stance_slip[cid] = wp.max(metrics.max_stance_slip[cid], slip)
    end_of_step_learning(w, ctrl, cs, metrics, in_window(ctrl, state.time[cid], model.timestep))
    # ---- swap
    new_stance = 1 - stance
    cs.stance[cid] = new_stance
    cs.phase[cid] = ZERO
    cs.steps[cid] = cs.steps[cid] + 1
    cs.target_age[cid] = 0
    cs.step_speed_sum[cid] = ZERO
    cs.step_duration[cid] = ZERO
    for k in range(CURVE_KNOTS):
        cs.obs_sum[cid, k] = ZERO
        cs.obs_sum[cid, CURVE_KNOTS + k] = ZERO
        cs.obs_count[cid, k] = ZERO
    new_swing = ctrl.role_body[ROLE_SWING_ANKLE, new_stance]
    cs.swing_start[cid] = wp.quat_rotate_inv(w.char_rot, joint_anchor(cid, data, new_swing) - w.com)
    return new_stance


@wp.func
def observe(w: Walker, cs: ControllerStateArrays, dt: f64):
    """Record the COM speed at this phase for velocity-curve learning and the step's mean speed, over a
    control step of ``dt`` [s]. Writes cs.obs_sum, cs.obs_count, cs.step_speed_sum, cs.step_duration."""
    cid = w.cid
    k = wp.clamp(int(w.phase * f64(CURVE_KNOTS - 1) + HALF), 0, CURVE_KNOTS - 1)
    cs.obs_sum[cid, k] = cs.obs_sum[cid, k] + w.v[2]
    cs.obs_sum[cid, CURVE_KNOTS + k] = cs.obs_sum[cid, CURVE_KNOTS + k] + w.v[0]
    cs.obs_count[cid, k] = cs.obs_count[cid, k] + ONE
    cs.step_speed_sum[cid] = cs.step_speed_sum[cid] + w.v[2] * dt
    cs.step_duration[cid] = cs.step_duration[cid] + dt
