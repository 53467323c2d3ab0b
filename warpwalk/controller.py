"""Walking controller description (configs/controller/*.toml) and its kernel arrays.

The controller drives joints by *role* (SIMBICON): ``root`` (the pelvis
orientation target of the stance-hip rule), ``pelvis_torso``, ``torso_head``,
and ``STANCE_x`` / ``SWING_x`` for x in Shoulder, Elbow, Hip, Knee, Ankle,
ToeJoint, which resolve to the left or right joint by the current stance.
Trajectories are Catmull-Rom curves of the phase; the three swing-foot
curves (height, manual sagittal and coronal offsets) are stored as extra
curves in the same knot arrays, so a CMA-ES parameter vector writes into
one place (``knot_value``, one row per candidate).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import warp as wp

from . import tomlconfig
from .errors import UserError
from .kernels.codes import Frame, Reverse, by_name
from .kernels.walk_types import NUM_PARAMS, NUM_ROLES, ControllerArrays
from .model import Model, arr
from .runtime import DEVICE, copy_struct

Vec3 = tuple[float, float, float]
KnotList = tuple[tuple[float, float], ...]

SIDES = ("Shoulder", "Elbow", "Hip", "Knee", "Ankle", "ToeJoint")
ROLE_NAMES = ["root", "pelvis_torso", "torso_head"] + [f"{s}_{x}" for x in SIDES for s in ("STANCE", "SWING")]
FRAMES = by_name(Frame)
REVERSE = {None: Reverse.NEVER, "left": Reverse.LEFT, "right": Reverse.RIGHT}
MAX_KNOTS = 10  # knots per curve (the state combiner resamples to 10, SPEC 6.11)

# per-candidate scalars, in the column order of kernels/walk_types.py P_*: (name, config getter)
PARAMS = (
    ("step_time", lambda c: c.step_time),
    ("swing_plane_angle", lambda c: c.swing_plane_angle),
    ("ipm.sagittal_factor", lambda c: c.ipm.sagittal_factor),
    ("ipm.coronal_factor", lambda c: c.ipm.coronal_factor),
    ("ipm.speed_shortening", lambda c: c.ipm.speed_shortening),
    ("virtual_force.sagittal_gain", lambda c: c.virtual_force.sagittal_gain),
    ("virtual_force.coronal_position_gain", lambda c: c.virtual_force.coronal_position_gain),
    ("virtual_force.coronal_velocity_gain", lambda c: c.virtual_force.coronal_velocity_gain),
    ("virtual_force.max_sagittal", lambda c: c.virtual_force.max_sagittal),
    ("virtual_force.max_coronal", lambda c: c.virtual_force.max_coronal),
    ("virtual_force.max_ankle_torque", lambda c: c.virtual_force.max_ankle_torque),
    ("stance_hip.max_twist", lambda c: c.stance_hip.max_twist),
    ("stance_hip.damping", lambda c: c.stance_hip.damping),
    ("learning.delta_kp", lambda c: c.learning.delta_kp),
    ("learning.delta_kd", lambda c: c.learning.delta_kd),
    ("liquid.drag_compensation", lambda c: c.liquid.drag_compensation),
    ("liquid.drag_feedforward", lambda c: c.liquid.drag_feedforward),

)
PARAM_NAMES = [n for n, _ in PARAMS]
assert len(PARAMS) == NUM_PARAMS


def _check_knots(err, key, knots, lo=None):
    if not knots:
        err(key, "needs at least one knot")
    if len(knots) > MAX_KNOTS:
        err(key, f"at most {MAX_KNOTS} knots, got {len(knots)}")
    ph = [p for p, _ in knots]
    if any(b <= a for a, b in zip(ph, ph[1:])):
        err(key, f"knot phases must increase strictly, got {ph}")
    if any(p < 0 or p > 1 for p in ph):
        err(key, "knot phases must lie in [0, 1]")
    if lo is not None and any(v < lo for _, v in knots):
        err(key, f"values must be >= {lo}")


@dataclass(frozen=True)
class GainConfig:
    kp: float  # N m/rad
    kd: float  # N m s/rad
    scale: Vec3 = (1.0, 1.0, 1.0)  # per child axis

    def check(self, err):
        if self.kp < 0 or self.kd < 0:
            err("kp", "gains must be >= 0")


@dataclass(frozen=True)
class FeedbackConfig:
    """SIMBICON linear balance feedback: angle += cd d.axis + cv v.axis (character frame)."""

    axis: Vec3
    cd: float
    cv: float


@dataclass(frozen=True)
class ComponentConfig:
    axis: Vec3
    knots: KnotList
    reverse_on_stance: str | None = None
    feedback: FeedbackConfig | None = None

    def check(self, err):
        _check_knots(err, "knots", self.knots)
        if self.reverse_on_stance not in REVERSE:
            err("reverse_on_stance", f"must be 'left' or 'right', got {self.reverse_on_stance!r}")
        if abs(np.linalg.norm(self.axis) - 1) > 1e-9:
            err("axis", "must be a unit vector")


@dataclass(frozen=True)
class TrajectoryConfig:
    joint: str  # a role name
    frame: str  # "parent" or "character"
    component: tuple[ComponentConfig, ...]

    def check(self, err):
        if self.joint not in ROLE_NAMES:
            err("joint", f"unknown joint role {self.joint!r} (expected one of: {', '.join(ROLE_NAMES)})")
        if self.frame not in FRAMES:
            err("frame", f"must be 'parent' or 'character', got {self.frame!r}")


@dataclass(frozen=True)
class SwingConfig:
    height: KnotList  # swing ankle height above the ground [m]
    sagittal: KnotList  # manual swing ankle offset ahead of the swing hip [m]
    coronal: KnotList  # manual swing ankle offset outward of the swing hip [m]
    manual: bool  # use the manual trajectory while ascending and stable

    def check(self, err):
        _check_knots(err, "height", self.height, lo=0.0)
        _check_knots(err, "sagittal", self.sagittal)
        _check_knots(err, "coronal", self.coronal)


@dataclass(frozen=True)
class IpmConfig:
    sagittal_factor: float
    coronal_factor: float
    speed_shortening: float  # 1/s
    step_limit: float  # x leg_length
    leg_length: float  # m

    def check(self, err):
        for key in ("sagittal_factor", "coronal_factor", "step_limit", "leg_length"):
            if not getattr(self, key) > 0:
                err(key, f"must be > 0, got {getattr(self, key)}")


@dataclass(frozen=True)
class VirtualForceConfig:
    sagittal_gain: float  # 1/s
    coronal_position_gain: float  # 1/s^2
    coronal_velocity_gain: float  # 1/s
    max_sagittal: float  # N
    max_coronal: float  # N
    max_ankle_torque: float  # N m


@dataclass(frozen=True)
class StanceHipConfig:
    damping: float
    max_velocity: float  # rad/s
    max_twist: float  # N m
    ik_velocity_limit: float  # rad/s


@dataclass(frozen=True)
class LiquidCompensationConfig:
    drag_compensation: float = 0.0  # fraction of a non-stance link's drag its joints compensate
    drag_feedforward: float = 0.0  # fraction of the whole body's sagittal drag added to the virtual force


@dataclass(frozen=True)
class FallConfig:
    pelvis_height: float  # m
    torso_tilt: float  # rad

    def check(self, err):
        if not self.pelvis_height > 0:
            err("pelvis_height", f"must be > 0 m (the pelvis height below which the walk has fallen), got {self.pelvis_height}")
        if not 0 < self.torso_tilt <= np.pi:
            err("torso_tilt", f"must be in (0, pi] rad, got {self.torso_tilt}")


@dataclass(frozen=True)
class LearningConfig:
    enabled: bool
    threshold: float
    threshold_start: float
    reset_after: int
    delta_max: float  # m
    delta_kp: float
    delta_kd: float

    def check(self, err):
        for key in ("threshold", "threshold_start", "delta_max"):
            if not getattr(self, key) > 0:
                err(key, f"must be > 0, got {getattr(self, key)}")
        if self.reset_after < 1:
            err("reset_after", f"must be >= 1, got {self.reset_after}")
        if self.delta_kp < 0 or self.delta_kd < 0:
            err("delta_kp", "delta gains must be >= 0")


@dataclass(frozen=True)
class VariantConfig:
    """Knot values of some curves for one (desired speed, liquid level): a state-combiner set."""

    speed: float  # m/s
    level: float  # m
    knots: dict[str, tuple[float, ...]]  # curve name -> knot values at the base curve's knot phases


@dataclass(frozen=True)
class CombinerConfig:
    """The seed's rule for the combined controller: last pelvis_torso.x knot = slope * level + intercept."""

    back_level_slope: float = 0.4623  # rad/m
    back_level_intercept: float = -0.0156  # rad


@dataclass(frozen=True)
class ControllerConfig:
    """A walking controller: timing, gains, trajectories, swing foot, IPM, virtual force, learning."""

    name: str
    step_time: float  # s
    transition_phase: float
    transition_force: float  # N
    swing_plane_angle: float  # rad
    warmup: float  # s
    gains: dict[str, GainConfig]
    trajectory: tuple[TrajectoryConfig, ...]
    swing: SwingConfig
    ipm: IpmConfig
    virtual_force: VirtualForceConfig
    stance_hip: StanceHipConfig
    fall: FallConfig
    learning: LearningConfig
    variant: tuple[VariantConfig, ...] = ()
    combiner: CombinerConfig = CombinerConfig()
    liquid: LiquidCompensationConfig = LiquidCompensationConfig()

    def check(self, err):
        if self.step_time <= 0:
            err("step_time", f"must be > 0, got {self.step_time}")
        if self.warmup < 0:
            err("warmup", f"must be >= 0, got {self.warmup}")
        roles = [t.joint for t in self.trajectory]
        for r in roles:
            if roles.count(r) > 1:
                err("trajectory", f"two trajectories for {r!r}")
        grid = {(v.speed, v.level) for v in self.variant}
        speeds, levels = sorted({v.speed for v in self.variant}), sorted({v.level for v in self.variant})
        if len(grid) != len(self.variant) or len(grid) != len(speeds) * len(levels):
            err("variant", "variants must form a full grid of distinct (speed, level) pairs")


def default_controller_path() -> Path:
    return Path(str(resources.files("warpwalk.configs") / "controller" / "walk.toml"))


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Load and validate a controller TOML (default: configs/controller/walk.toml)."""
    return tomlconfig.load(ControllerConfig, path or default_controller_path())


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
            fb = c.feedback or FeedbackConfig((0.0, 0.0, 0.0), 0.0, 0.0)
            comps.append((r, c.axis, REVERSE[c.reverse_on_stance], fb, c.knots))
            axis = "xyz"[int(np.argmax(np.abs(c.axis)))]
            names.append(f"{t.joint}.{axis}")
    zero_fb = FeedbackConfig((0.0, 0.0, 0.0), 0.0, 0.0)
    for label, knots in (("height", cfg.swing.height), ("sagittal", cfg.swing.sagittal), ("coronal", cfg.swing.coronal)):
        comps.append((-1, (1.0, 0.0, 0.0), 0, zero_fb, knots))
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
    a = ControllerArrays()
    a.role_body = wp.array(role_body, dtype=wp.int32, device=DEVICE)
    a.role_frame = arr(role_frame, int)
    a.body_kp, a.body_kd, a.body_scale = arr(kp, wp.float64), arr(kd, wp.float64), arr(scale, wp.vec3d)
    a.comp_role = arr([c[0] for c in comps], int)
    a.comp_axis = arr([c[1] for c in comps], wp.vec3d)
    a.comp_reverse = arr([c[2] for c in comps], int)
    a.comp_fb_axis = arr([c[3].axis for c in comps], wp.vec3d)
    a.comp_fb_gain_d = arr([c[3].cd for c in comps], wp.float64)
    a.comp_fb_gain_v = arr([c[3].cv for c in comps], wp.float64)
    a.comp_knots = arr(count, int)
    a.knot_phase = wp.array(phase[None], dtype=wp.float64, device=DEVICE)
    a.knot_value = wp.array(value[None], dtype=wp.float64, device=DEVICE)
    a.swing_height_comp, a.swing_sagittal_comp, a.swing_coronal_comp = nc - 3, nc - 2, nc - 1
    _combiner_arrays(a, cfg, names, phase, value, count)
    params = np.array([get(cfg) for _, get in PARAMS], dtype=np.float64)
    a.params = wp.array(params[None], dtype=wp.float64, device=DEVICE)
    a.transition_phase, a.transition_force = cfg.transition_phase, cfg.transition_force
    ip, sh, lr = cfg.ipm, cfg.stance_hip, cfg.learning
    a.step_limit, a.leg_length = ip.step_limit, ip.leg_length
    a.stance_hip_max_velocity, a.ik_velocity_limit = sh.max_velocity, sh.ik_velocity_limit
    a.fall_height, a.fall_tilt_cos = cfg.fall.pelvis_height, float(np.cos(cfg.fall.torso_tilt))
    a.delta_max = lr.delta_max
    a.curve_threshold, a.curve_threshold_start, a.curve_reset_steps = lr.threshold, lr.threshold_start, lr.reset_after
    a.learn, a.manual_swing = int(lr.enabled), int(cfg.swing.manual)
    a.warmup = cfg.warmup
    return Controller(
        config=cfg, arrays=a, curve_names=names, knot_phase=phase, knot_value=value, knot_count=count, params=params
    )


def _combiner_arrays(a: ControllerArrays, cfg: ControllerConfig, names, phase, value, count) -> None:
    """State-combiner arrays: every variant's knots (the base's where a variant is silent)."""
    speeds = sorted({v.speed for v in cfg.variant}) or [0.0]
    levels = sorted({v.level for v in cfg.variant}) or [0.0]
    vv = np.repeat(value[None], len(speeds) * len(levels), 0)
    for v in cfg.variant:
        k = speeds.index(v.speed) * len(levels) + levels.index(v.level)
        for curve, knots in v.knots.items():
            if curve not in names:
                raise UserError(f"controller {cfg.name!r}: variant ({v.speed}, {v.level}): unknown curve {curve!r}")
            c = names.index(curve)
            if len(knots) != count[c]:
                raise UserError(f"controller {cfg.name!r}: variant curve {curve!r} needs {count[c]} knot values")
            vv[k, c, : count[c]] = knots
    a.variant_count = len(cfg.variant)
    a.variant_speeds, a.variant_levels = arr(speeds, wp.float64), arr(levels, wp.float64)
    a.variant_phase = wp.array(np.repeat(phase[None], len(vv), 0), dtype=wp.float64, device=DEVICE)
    a.variant_value = wp.array(vv, dtype=wp.float64, device=DEVICE)
    a.back_level_slope, a.back_level_intercept = cfg.combiner.back_level_slope, cfg.combiner.back_level_intercept
    a.back_comp = names.index("pelvis_torso.x") if "pelvis_torso.x" in names else -1
    basis = np.zeros((1, *value.shape))
    if a.back_comp >= 0:
        basis[0, a.back_comp, count[a.back_comp] - 1] = 1.0  # the key the level rule sets (SPEC 6.11)
    a.back_basis = wp.array(basis, dtype=wp.float64, device=DEVICE)


def load_controller(model: Model, path: str | Path | None = None) -> Controller:
    """Load a controller TOML and bind it to ``model``."""
    return build_controller(model, load_controller_config(path))
