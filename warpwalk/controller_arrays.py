"""A controller bound to a character: the kernel arrays (kernels/walk_types.py ControllerArrays) built
from a controller config (warpwalk/controller.py) and the model's joints, and per-candidate copies."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from .controller import (
    FRAMES,
    MAX_KNOTS,
    PARAM_NAMES,
    PARAMS,
    REVERSE,
    ROLE_NAMES,
    ControllerConfig,
    FeedbackConfig,
    load_controller_config,
)
from .errors import UserError
from .kernels.codes import Reverse
from .kernels.walk_types import NUM_ROLES, ControllerArrays
from .model import Model, arr
from .runtime import DEVICE, copy_struct, make_struct

NO_FEEDBACK = FeedbackConfig((0.0, 0.0, 0.0), 0.0, 0.0)
SWING_AXIS = (1.0, 0.0, 0.0)  # placeholder axis of the swing-foot curves (they drive no joint)


def _role_joints(role: str) -> tuple[str | None, str | None]:
    """(joint name at left stance, at right stance); None for the root."""
    if role == "root":
        return None, None
    if "_" in role and role.split("_")[0] in ("STANCE", "SWING"):
        kind, part = role.split("_", 1)
        left, right = f"l{part}", f"r{part}"
        return (left, right) if kind == "STANCE" else (right, left)
    return role, role


@dataclass
class Controller:
    """A controller bound to a model: its kernel arrays and the names of its curves."""

    config: ControllerConfig
    arrays: ControllerArrays
    curve_names: list[str]  # one per curve (trajectory components, then swing height/sagittal/coronal)
    knot_phase: np.ndarray  # (nc, K)
    knot_value: np.ndarray  # (nc, K) default values
    knot_count: np.ndarray  # (nc,)
    params: np.ndarray  # default per-candidate scalars (NUM_PARAMS,), names PARAM_NAMES

    def candidates(self, knot_value: np.ndarray | None = None, params: np.ndarray | None = None) -> ControllerArrays:
        """Kernel arrays with per-candidate knot values (N, nc, K) and/or scalars (N, NUM_PARAMS);
        knot phases stay the defaults."""
        a = copy_struct(ControllerArrays, self.arrays)
        if knot_value is not None:
            n = knot_value.shape[0]
            a.knot_phase = wp.array(np.broadcast_to(self.knot_phase, (n, *self.knot_phase.shape)).copy(), dtype=wp.float64, device=DEVICE)
            a.knot_value = wp.array(np.ascontiguousarray(knot_value), dtype=wp.float64, device=DEVICE)
        if params is not None:
            a.params = wp.array(np.ascontiguousarray(params, dtype=np.float64), dtype=wp.float64, device=DEVICE)
        return a

    def decode(self, names: list[str], values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Knot values (B, nc, K) and scalars (B, NUM_PARAMS) with the named entries of ``values``
        (B, P) replaced: a name is a scalar (PARAM_NAMES, e.g. ``ipm.sagittal_factor``) or a knot
        ``curve[j]`` (curve_names, e.g. ``STANCE_Knee.x[1]``); the rest keep the defaults."""
        values = np.atleast_2d(np.asarray(values, dtype=np.float64))
        knots = np.repeat(self.knot_value[None], len(values), 0)
        params = np.repeat(self.params[None], len(values), 0)
        for i, name in enumerate(names):
            if name in PARAM_NAMES:
                params[:, PARAM_NAMES.index(name)] = values[:, i]
                continue
            curve, _, rest = name.partition("[")
            if curve not in self.curve_names or not rest.endswith("]") or not rest[:-1].isdigit():
                raise UserError(f"unknown controller parameter {name!r}")
            c, j = self.curve_names.index(curve), int(rest[:-1])
            if j >= self.knot_count[c]:
                raise UserError(f"{name}: curve {curve!r} has {self.knot_count[c]} knots")
            knots[:, c, j] = values[:, i]
        return knots, params


def build_controller(model: Model, cfg: ControllerConfig) -> Controller:
    """Resolve roles and joints against the model and build the kernel arrays."""
    joint_body = {j: i for i, j in enumerate(model.joint_names)}

    def body_of(joint, what):
        if joint is None:
            return 0
        if joint not in joint_body:
            raise UserError(f"controller {cfg.name!r}: {what} needs joint {joint!r}, which the character lacks")
        return joint_body[joint]

    role_body = np.zeros((NUM_ROLES, 2), dtype=np.int32)
    for r, name in enumerate(ROLE_NAMES):
        left, right = _role_joints(name)
        role_body[r] = body_of(left, name), body_of(right, name)
    missing = [j for j in model.joint_names if j not in cfg.gains]
    if missing:  # a joint without gains would hang limp
        raise UserError(f"controller {cfg.name!r}: gains.{missing[0]}: missing (every joint of the character needs "
                        f"gains; missing: {', '.join(missing)})")  # fmt: skip
    nb = model.nb
    kp, kd, scale = np.zeros(nb), np.zeros(nb), np.ones((nb, 3))
    for joint, g in cfg.gains.items():
        b = body_of(None if joint == "root" else joint, f"gains.{joint}")
        kp[b], kd[b], scale[b] = g.kp, g.kd, g.scale
    role_frame = np.zeros(NUM_ROLES, dtype=np.int32)
    comps, names = [], []
    for t in cfg.trajectory:
        r = ROLE_NAMES.index(t.joint)
        role_frame[r] = FRAMES[t.frame]
        for c in t.component:
            fb = c.feedback or NO_FEEDBACK
            comps.append((r, c.axis, REVERSE[c.reverse_on_stance], fb, c.knots))
            axis = "xyz"[int(np.argmax(np.abs(c.axis)))]
            names.append(f"{t.joint}.{axis}")
    for label, knots in (("height", cfg.swing.height), ("sagittal", cfg.swing.sagittal), ("coronal", cfg.swing.coronal)):
        comps.append((-1, SWING_AXIS, Reverse.NEVER, NO_FEEDBACK, knots))
        names.append(f"swing.{label}")
    nc = len(comps)
    phase = np.zeros((nc, MAX_KNOTS))
    value = np.zeros((nc, MAX_KNOTS))
    count = np.zeros(nc, dtype=np.int32)
    for c, (_, _, _, _, knots) in enumerate(comps):
        count[c] = len(knots)
        phase[c, : len(knots)] = [p for p, _ in knots]
        value[c, : len(knots)] = [v for _, v in knots]
        phase[c, len(knots) :] = 1.0 + np.arange(1, MAX_KNOTS - len(knots) + 1)  # unused padding, increasing
    params = np.array([get(cfg) for _, get in PARAMS], dtype=np.float64)
    ip, sh, lr = cfg.ipm, cfg.stance_hip, cfg.learning
    a = make_struct(
        ControllerArrays,
        role_body=wp.array(role_body, dtype=wp.int32, device=DEVICE),
        role_frame=arr(role_frame, int),
        body_kp=arr(kp, wp.float64),
        body_kd=arr(kd, wp.float64),
        body_scale=arr(scale, wp.vec3d),
        comp_role=arr([c[0] for c in comps], int),
        comp_axis=arr([c[1] for c in comps], wp.vec3d),
        comp_reverse=arr([c[2] for c in comps], int),
        comp_fb_axis=arr([c[3].axis for c in comps], wp.vec3d),
        comp_fb_gain_d=arr([c[3].cd for c in comps], wp.float64),
        comp_fb_gain_v=arr([c[3].cv for c in comps], wp.float64),
        comp_knots=arr(count, int),
        knot_phase=wp.array(phase[None], dtype=wp.float64, device=DEVICE),
        knot_value=wp.array(value[None], dtype=wp.float64, device=DEVICE),
        swing_height_comp=nc - 3,
        swing_sagittal_comp=nc - 2,
        swing_coronal_comp=nc - 1,
        params=wp.array(params[None], dtype=wp.float64, device=DEVICE),
        **_combiner_arrays(cfg, names, phase, value, count),
        **_value_set_arrays(cfg, names, params, value, count),
        transition_phase=cfg.transition_phase,
        transition_force=cfg.transition_force,
        step_limit=ip.step_limit,
        leg_length=ip.leg_length,
        stance_hip_max_velocity=sh.max_velocity,
        ik_velocity_limit=sh.ik_velocity_limit,
        fall_height=cfg.fall.pelvis_height,
        fall_tilt_cos=float(np.cos(cfg.fall.torso_tilt)),
        delta_max=lr.delta_max,
        delta_rate=lr.delta_rate,
        curve_threshold=lr.threshold,
        curve_threshold_start=lr.threshold_start,
        curve_reset_steps=lr.reset_after,
        learn=int(lr.enabled),
        manual_swing=int(cfg.swing.manual),
        warmup=cfg.warmup,
    )
    return Controller(
        config=cfg, arrays=a, curve_names=names, knot_phase=phase, knot_value=value, knot_count=count, params=params
    )


def _combiner_arrays(cfg: ControllerConfig, names, phase, value, count) -> dict:
    """State-combiner fields of ControllerArrays: every variant's knots (the base's where a variant is silent)."""
    speeds = sorted({v.speed for v in cfg.variant}) or [0.0]
    levels = sorted({v.level for v in cfg.variant}) or [0.0]
    vv = np.repeat(value[None], len(speeds) * len(levels), 0)
    for v in cfg.variant:
        k = speeds.index(v.speed) * len(levels) + levels.index(v.level)
        for curve, knots in v.knots.items():
            c = _curve_values(cfg, f"variant ({v.speed}, {v.level})", curve, knots, names, count)
            vv[k, c, : count[c]] = knots
    back = names.index("pelvis_torso.x") if cfg.combiner.back_level_rule and "pelvis_torso.x" in names else -1
    basis = np.zeros((1, *value.shape))
    if back >= 0:
        basis[0, back, count[back] - 1] = 1.0  # the key the level rule sets (SPEC 6.11)
    return dict(
        variant_count=len(cfg.variant),
        variant_speeds=arr(speeds, wp.float64),
        variant_levels=arr(levels, wp.float64),
        variant_phase=wp.array(np.repeat(phase[None], len(vv), 0), dtype=wp.float64, device=DEVICE),
        variant_value=wp.array(vv, dtype=wp.float64, device=DEVICE),
        back_level_slope=cfg.combiner.back_level_slope,
        back_level_intercept=cfg.combiner.back_level_intercept,
        back_comp=back,
        back_basis=wp.array(basis, dtype=wp.float64, device=DEVICE),
    )


def _curve_values(cfg: ControllerConfig, what: str, curve: str, knots, names, count) -> int:
    """Index of curve ``curve`` of ``names``, after checking that ``knots`` has one value per knot of it."""
    if curve not in names:
        raise UserError(f"controller {cfg.name!r}: {what}: unknown curve {curve!r}")
    c = names.index(curve)
    if len(knots) != count[c]:
        raise UserError(f"controller {cfg.name!r}: {what} curve {curve!r} needs {count[c]} knot values")
    return c


def _value_set_arrays(cfg: ControllerConfig, names, params, value, count) -> dict:
    """Heavy-, deep- and deep-heavy-liquid fields of ControllerArrays: each set's offsets (zero where the set is
    silent, and everywhere without a set) and their weights' bounds (the deep-heavy set's speed bounds too).
    The heavy and deep sets' offsets are from the base values; the deep-heavy set's from the values the base
    and the heavy set give where the heavy set's weight is 1."""
    out = {}
    heavy_params, heavy_value = params, value  # the base with the heavy set's offsets, after its turn below
    for key, s, low, high, bounds in (("heavy", cfg.heavy_liquid, "factor_low", "factor_high", "drag_factor"),
                                      ("deep", cfg.deep_liquid, "level_low", "level_high", "level"),
                                      ("deep_heavy", cfg.deep_heavy_liquid, "level_low", "level_high", "level")):  # fmt: skip
        dp, dv = np.zeros_like(params), np.zeros((1, *value.shape))
        ref_params, ref_value = (heavy_params, heavy_value) if key == "deep_heavy" else (params, value)
        for name, v in (s.params.items() if s else ()):
            k = PARAM_NAMES.index(name)
            dp[k] = v - ref_params[k]
        for curve, knots in (s.knots.items() if s else ()):
            c = _curve_values(cfg, f"{key}_liquid.knots", curve, knots, names, count)
            dv[0, c, : count[c]] = np.asarray(knots) - ref_value[c, : count[c]]
        if key == "heavy":
            heavy_params, heavy_value = params + dp, value + dv[0]
        lo, hi = getattr(s, bounds) if s else (0.0, 0.0)
        out |= {f"{key}_params": arr(dp, wp.float64), f"{key}_knot_value": wp.array(dv, dtype=wp.float64, device=DEVICE),
                f"{key}_{low}": lo, f"{key}_{high}": hi}  # fmt: skip
    s = cfg.deep_heavy_liquid
    out["deep_heavy_speed_low"], out["deep_heavy_speed_high"] = s.speed if s else (0.0, 0.0)
    return out


def load_controller(model: Model, path: str | Path | None = None) -> Controller:
    """Load a controller TOML and bind it to ``model``."""
    return build_controller(model, load_controller_config(path))
