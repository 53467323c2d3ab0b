"""Walking controller description (configs/controller/*.toml); controller_arrays.py builds its kernel arrays.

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

import functools
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from . import tomlconfig
from .kernels.codes import Frame, Reverse, by_name
from .kernels.walk_types import NUM_PARAMS, NUM_ROLES

Vec3 = tuple[float, float, float]
KnotList = tuple[tuple[float, float], ...]

SIDES = ("Shoulder", "Elbow", "Hip", "Knee", "Ankle", "ToeJoint")
ROLE_NAMES = ["root", "pelvis_torso", "torso_head"] + [f"{s}_{x}" for x in SIDES for s in ("STANCE", "SWING")]
assert len(ROLE_NAMES) == NUM_ROLES  # in the order of kernels/walk_types.py ROLE_*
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
    ("liquid.narrowing_drag", lambda c: c.liquid.narrowing_drag),
    ("liquid.pelvis_drag_pitch", lambda c: c.liquid.pelvis_drag_pitch),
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
    narrowing_drag: float = 0.0  # step-averaged sagittal drag / apparent weight at which the step width halves (0: never narrowed)
    pelvis_drag_pitch: float = 0.0  # pelvis pitch target turned by this x atan(step-averaged sagittal drag / apparent weight)


@dataclass(frozen=True)
class HeavyLiquidConfig:
    """A second set of scalars and knot values for liquids that drag far more than water (warpwalk's addition
    to SPEC 6), weighted by the liquid's drag factor relative to the seed's water (kernels/drag.py
    liquid_drag_factor, read every control step): 0 at and below drag_factor[0], 1 at and above
    drag_factor[1], linear between. The kernels add weight x (set value - base value) to each value, so a
    sweep's per-candidate values keep their effect in heavy liquids."""

    drag_factor: tuple[float, float]
    params: dict[str, float] = field(default_factory=dict)  # scalar name (PARAM_NAMES) -> value
    knots: dict[str, tuple[float, ...]] = field(default_factory=dict)  # curve name -> values at the base's knot phases

    def check(self, err):
        check_value_set(err, "drag_factor", self.drag_factor, self.params)


@dataclass(frozen=True)
class DeepLiquidConfig:
    """A set of scalars and knot values for liquid that reaches the arms (warpwalk's addition to SPEC 6),
    weighted by the liquid level [m]: 0 at and below level[0], 1 at and above level[1], linear between (0 on
    land). Added as the heavy-liquid set's are (weight x (set value - base value)), after it."""

    level: tuple[float, float]  # m
    params: dict[str, float] = field(default_factory=dict)  # scalar name (PARAM_NAMES) -> value
    knots: dict[str, tuple[float, ...]] = field(default_factory=dict)  # curve name -> values at the base's knot phases

    def check(self, err):
        check_value_set(err, "level", self.level, self.params)


@dataclass(frozen=True)
class DeepHeavyLiquidConfig:
    """A set of scalars and knot values for liquid that is both deep and heavy (warpwalk's addition to SPEC 6):
    values that replace the heavy-liquid set's where the liquid is deep and the walk not fast, weighted by the
    heavy set's weight times its own weight by the liquid level [m] (0 at and below level[0], 1 at and above
    level[1], linear between, as the deep set's) times its weight by the desired sagittal speed (1 up to
    speed[0], 0 from speed[1]); it needs the heavy and deep sets. The kernels add its weight x (set value - the
    value the base and the heavy set give at the heavy set's full weight), after the deep set's: the deep set's
    offsets (the raised forearms) still add on top."""

    level: tuple[float, float]  # m
    speed: tuple[float, float]  # m/s: the desired sagittal speed's weight, 1 up to speed[0], 0 from speed[1], linear between
    params: dict[str, float] = field(default_factory=dict)  # scalar name (PARAM_NAMES) -> value
    knots: dict[str, tuple[float, ...]] = field(default_factory=dict)  # curve name -> values at the base's knot phases

    def check(self, err):
        check_value_set(err, "level", self.level, self.params)
        check_value_set(err, "speed", self.speed, {})


def check_value_set(err, key: str, bounds: tuple[float, float], params: dict[str, float]):
    """A liquid set's checks: its weight's ``bounds`` ``key`` = [low, high] and scalar names."""
    if not 0 <= bounds[0] < bounds[1]:
        err(key, f"must be [low, high] with 0 <= low < high, got {list(bounds)}")
    for name in params:
        if name not in PARAM_NAMES:
            err(f"params.{name}", f"unknown controller scalar (expected one of: {', '.join(PARAM_NAMES)})")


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
    delta_rate: float  # m per step
    delta_kp: float
    delta_kd: float

    def check(self, err):
        for key in ("threshold", "threshold_start", "delta_max", "delta_rate"):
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
    """The seed's level rule for the combined controller (SPEC 6.11): with variants, every set's last
    pelvis_torso.x knot = slope * level + intercept; with the rule off each set keeps its own."""

    back_level_rule: bool = True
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
    heavy_liquid: HeavyLiquidConfig | None = None
    deep_liquid: DeepLiquidConfig | None = None
    deep_heavy_liquid: DeepHeavyLiquidConfig | None = None

    def check(self, err):
        if self.deep_heavy_liquid is not None and (self.heavy_liquid is None or self.deep_liquid is None):
            err("deep_heavy_liquid", "needs both a [heavy_liquid] and a [deep_liquid] set (its values replace the heavy set's in deep liquid)")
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


@functools.cache
def default_delta_max() -> float:
    """|IPM offset Delta| bound of the default controller [m], the walk plot's Delta band where no bound is given."""
    return load_controller_config().learning.delta_max
