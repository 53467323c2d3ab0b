"""Character description (configs/character/*.toml) as frozen dataclasses.

Frames: every body frame has its origin at the body's centre of mass and is
aligned with the world at the rest pose (y up, character faces +z, x = its
left). Lengths in m, masses in kg, inertias in kg m^2, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from . import tomlconfig

Vec3 = tuple[float, float, float]

SHAPE_KEYS = {
    "sphere": ("center", "radius"),
    "capsule": ("p1", "p2", "radius"),
    "box": ("corner_min", "corner_max"),
}
JOINT_KEYS = {
    "ball": ("swing_axis", "twist_axis"),
    "hinge": ("axis",),
    "universal": ("axis_parent", "axis_child"),
}
JOINT_LIMIT_COUNT = {"ball": 6, "hinge": 2, "universal": 4}


def _unit(v: Vec3) -> bool:
    return abs(sum(x * x for x in v) - 1.0) < 1e-9


@dataclass(frozen=True)
class ShapeConfig:
    """Collision shape in its body's frame: sphere(center, radius), capsule(p1-p2, radius),
    box(corner_min, corner_max), axis aligned."""

    type: str
    center: Vec3 | None = None
    radius: float | None = None
    p1: Vec3 | None = None
    p2: Vec3 | None = None
    corner_min: Vec3 | None = None
    corner_max: Vec3 | None = None

    def check(self, err):
        if self.type not in SHAPE_KEYS:
            err("type", f"unknown shape type {self.type!r} (expected one of: {', '.join(SHAPE_KEYS)})")
        wanted = SHAPE_KEYS[self.type]
        for k in ("center", "radius", "p1", "p2", "corner_min", "corner_max"):
            given = getattr(self, k) is not None
            if k in wanted and not given:
                err(k, f"missing required key for a {self.type}")
            if k not in wanted and given:
                err(k, f"not a key of a {self.type} (expected: {', '.join(wanted)})")
        if self.radius is not None and self.radius <= 0:
            err("radius", f"must be > 0, got {self.radius}")
        if self.type == "box" and any(a >= b for a, b in zip(self.corner_min, self.corner_max)):
            err("corner_max", "must exceed corner_min on every axis")


@dataclass(frozen=True)
class BodyConfig:
    """Rigid body: mass [kg], principal inertia about the CoM in body axes [kg m^2],
    Coulomb friction coefficient against the ground, collision shapes."""

    name: str
    mass: float
    principal_inertia: Vec3
    friction: float
    shapes: tuple[ShapeConfig, ...] = ()

    def check(self, err):
        if self.mass <= 0:
            err("mass", f"must be > 0, got {self.mass}")
        if any(i <= 0 for i in self.principal_inertia):
            err("principal_inertia", f"must be > 0, got {list(self.principal_inertia)}")
        a, b, c = self.principal_inertia
        if a + b < c or b + c < a or a + c < b:
            err("principal_inertia", "violates the triangle inequality of a rigid body")
        if self.friction < 0:
            err("friction", f"must be >= 0, got {self.friction}")


@dataclass(frozen=True)
class JointConfig:
    """Joint between parent and child: anchor in each body's frame [m], axes, limits [rad],
    torque limit [N m] per DOF."""

    name: str
    type: str
    parent: str
    child: str
    pos_in_parent: Vec3
    pos_in_child: Vec3
    limits: tuple[float, ...]
    torque_limit: float
    swing_axis: Vec3 | None = None
    twist_axis: Vec3 | None = None
    axis: Vec3 | None = None
    axis_parent: Vec3 | None = None
    axis_child: Vec3 | None = None

    def check(self, err):
        if self.type not in JOINT_KEYS:
            err("type", f"unknown joint type {self.type!r} (expected one of: {', '.join(JOINT_KEYS)})")
        wanted = JOINT_KEYS[self.type]
        for k in ("swing_axis", "twist_axis", "axis", "axis_parent", "axis_child"):
            v = getattr(self, k)
            if k in wanted and v is None:
                err(k, f"missing required key for a {self.type} joint")
            if k not in wanted and v is not None:
                err(k, f"not a key of a {self.type} joint (expected: {', '.join(wanted)})")
            if v is not None and not _unit(v):
                err(k, f"must be a unit vector, got {list(v)}")
        if self.type == "ball" and abs(sum(a * b for a, b in zip(self.swing_axis, self.twist_axis))) > 1e-9:
            err("twist_axis", "must be orthogonal to swing_axis")
        n = JOINT_LIMIT_COUNT[self.type]
        if len(self.limits) != n:
            err("limits", f"a {self.type} joint needs {n} values (min, max per axis), got {len(self.limits)}")
        if any(lo > hi for lo, hi in zip(self.limits[::2], self.limits[1::2])):
            err("limits", "each min must be <= its max")
        if self.torque_limit <= 0:
            err("torque_limit", f"must be > 0, got {self.torque_limit}")


@dataclass(frozen=True)
class ContactConfig:
    """Ground contact: penalty normal spring-damper and anchored tangential spring-damper
    (Coulomb cone), per contact point."""

    normal_stiffness: float  # N/m
    normal_damping: float  # N s/m
    tangential_stiffness: float  # N/m
    tangential_damping: float  # N s/m
    box_edge_spacing: float  # m: box edges get contact points no farther apart
    slide_load: float  # N: a sliding point counts fully in the slide measure from this normal force

    def check(self, err):
        for k in ("normal_stiffness", "tangential_stiffness", "box_edge_spacing", "slide_load"):
            if getattr(self, k) <= 0:
                err(k, f"must be > 0, got {getattr(self, k)}")
        for k in ("normal_damping", "tangential_damping"):
            if getattr(self, k) < 0:
                err(k, f"must be >= 0, got {getattr(self, k)}")


@dataclass(frozen=True)
class LimitConfig:
    """Soft joint limits: one-sided spring-damper beyond each limit."""

    stiffness: float  # N m/rad
    damping: float  # N m s/rad

    def check(self, err):
        if self.stiffness < 0 or self.damping < 0:
            err("stiffness", "stiffness and damping must be >= 0")


@dataclass(frozen=True)
class LiquidModelConfig:
    """Resolution of the liquid model (SPEC section 5); defaults chosen by the convergence test."""

    element_size: float  # m: edges of the drag's surface elements at most (a sphere and a capsule's cylinder: rings instead)
    capsule_slices: int  # slabs along a capsule's cylinder (each hemisphere: half as many) for buoyancy
    voxel_size: float  # m: box voxels for buoyancy have edges no longer than this

    def check(self, err):
        if self.element_size <= 0:
            err("element_size", f"must be > 0, got {self.element_size}")
        if self.capsule_slices < 1:
            err("capsule_slices", f"must be >= 1, got {self.capsule_slices}")
        if self.voxel_size <= 0:
            err("voxel_size", f"must be > 0, got {self.voxel_size}")


@dataclass(frozen=True)
class CharacterConfig:
    """A whole character: bodies, joints (a tree rooted at ``root``), contact and limit models."""

    name: str
    gravity: Vec3  # m/s^2, world frame
    timestep: float  # s
    root: str
    root_position: Vec3  # m, root CoM at the rest pose
    contact: ContactConfig
    joint_limits: LimitConfig
    liquid: LiquidModelConfig
    body: tuple[BodyConfig, ...]
    joint: tuple[JointConfig, ...] = ()

    def check(self, err):
        if self.timestep <= 0:
            err("timestep", f"must be > 0, got {self.timestep}")
        names = [b.name for b in self.body]
        for i, n in enumerate(names):
            if names.index(n) != i:
                err(f"body[{i}].name", f"duplicate body name {n!r}")
        if self.root not in names:
            err("root", f"no body named {self.root!r}")
        children = set()
        for i, j in enumerate(self.joint):
            for k in ("parent", "child"):
                if getattr(j, k) not in names:
                    err(f"joint[{i}].{k}", f"no body named {getattr(j, k)!r}")
            if j.child in children:
                err(f"joint[{i}].child", f"body {j.child!r} has two parent joints")
            if j.child == self.root:
                err(f"joint[{i}].child", "the root cannot be a joint's child")
            children.add(j.child)
        orphans = [n for n in names if n != self.root and n not in children]
        if orphans:
            err("joint", f"bodies not attached to the tree: {', '.join(orphans)}")
        # reject cycles: every body must reach the root through its parents
        parent = {j.child: j.parent for j in self.joint}
        for n in names:
            seen, b = set(), n
            while b != self.root:
                if b in seen:
                    err("joint", f"cycle through body {n!r}")
                seen.add(b)
                b = parent[b]


DEFAULT_CHARACTER = "bip"


def default_character_path() -> Path:
    """Path of the embedded default character (configs/character/bip.toml)."""
    return Path(str(resources.files("warpwalk.configs") / "character" / f"{DEFAULT_CHARACTER}.toml"))


def load_character_config(path: str | Path | None = None) -> CharacterConfig:
    """Load and validate a character TOML (default: the embedded Bip)."""
    return tomlconfig.load(CharacterConfig, path or default_character_path())
