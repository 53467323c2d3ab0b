"""Liquids: presets (configs/liquids/*.toml), schedules over time, and the liquid_wrench API.

A liquid is (level h [m], density rho [kg/m^3], viscosity, drag coefficient C_d)
and a drag model (kernels/liquid.py): ``"seed"``, the seed's C_d mu with the
viscosity as the ratio mu to water's, or ``"reynolds"``, C_d(Re) with the
dynamic viscosity eta [Pa s] (and C_d a factor on the correlation, 1 as
published), which also gives immersed bodies and balls their added mass unless
told otherwise. The four numbers may change during a walk (a Schedule); the
model is fixed per schedule.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import warp as wp

from . import tomlconfig
from .errors import UserError
from .kernels.codes import DragModel, by_name
from .kernels.drag import SEED_WATER_DENSITY
from .kernels.types import LiquidArrays
from .runtime import DEVICE
from .schedule import Knots, Schedule, distinct, schedule_arrays

DEFAULT_DRAG_COEFFICIENT = 1.0  # cylinder in cross-flow at the Reynolds numbers of walking limbs (~1e4-1e5)
DRAG_MODELS = by_name(DragModel)  # kernel codes (kernels/codes.py)
WATER_VISCOSITY = 1.0e-3  # Pa s: the seed's reference, viscosity ratio 1


def check_drag_model(name: str, where: str = "drag_model") -> str:
    if name not in DRAG_MODELS:
        raise UserError(f"{where}: unknown drag model {name!r} (choose from {', '.join(DRAG_MODELS)})")
    return name


def viscosity_in(value: float, source: str, target: str) -> float:
    """A viscosity given for drag model ``source`` in ``target``'s unit (ratio to water's or Pa s)."""
    if source == target:
        return value
    return value * WATER_VISCOSITY if target == "reynolds" else value / WATER_VISCOSITY


@dataclass(frozen=True)
class LiquidPreset:
    """A named liquid: density [kg/m^3], viscosity (ratio to water's for the seed's drag model, dynamic
    viscosity [Pa s] for ``reynolds``), drag coefficient, drag model."""

    name: str
    density: float
    viscosity: float
    drag_coefficient: float = DEFAULT_DRAG_COEFFICIENT
    drag_model: str = "seed"

    def check(self, err):
        for k in ("density", "viscosity", "drag_coefficient"):
            if getattr(self, k) < 0:
                err(k, f"must be >= 0, got {getattr(self, k)}")
        if self.drag_model not in DRAG_MODELS:
            err("drag_model", f"must be one of {', '.join(DRAG_MODELS)}, got {self.drag_model!r}")

    def viscosity_in(self, drag_model: str) -> float:
        """The viscosity in ``drag_model``'s unit (ratio to water's for the seed's, Pa s for reynolds)."""
        return viscosity_in(self.viscosity, self.drag_model, drag_model)


SEED_LIQUID = LiquidPreset(name="the seed's water", density=1000.0, viscosity=1.0)  # the seed's water, when no preset is named


def liquid_presets_dir() -> Path:
    return Path(str(resources.files("warpwalk.configs") / "liquids"))


def load_liquid(name_or_path: str) -> LiquidPreset:
    """A preset by name (``water``, ``sea_water``, ...) or a TOML file path."""
    p = Path(name_or_path)
    if p.suffix != ".toml":
        p = liquid_presets_dir() / f"{name_or_path}.toml"
        if not p.exists():
            names = sorted(f.stem for f in liquid_presets_dir().glob("*.toml"))
            raise UserError(f"unknown liquid {name_or_path!r} (presets: {', '.join(names)}; or give a .toml file)")
    return tomlconfig.load(LiquidPreset, p)


@dataclass(frozen=True)
class LiquidSchedule(Schedule):
    """Liquid over time: level [m], density [kg/m^3], viscosity (ratio, or [Pa s] with ``reynolds``), drag
    coefficient; and, fixed, the drag model and whether immersed bodies and balls carry added mass."""

    level: Knots = ((0.0, 0.0),)
    density: Knots = ((0.0, 1000.0),)
    viscosity: Knots = ((0.0, 1.0),)
    drag_coefficient: Knots = ((0.0, DEFAULT_DRAG_COEFFICIENT),)
    drag_model: str = "seed"
    added_mass: bool = False

    @classmethod
    def make(cls, drag_model: str = "seed", added_mass: bool | None = None, **values):
        """As Schedule.make; ``added_mass`` defaults to on with the Reynolds model, off with the seed's."""
        s = super().make(**values)
        on = check_drag_model(drag_model) == "reynolds" if added_mass is None else bool(added_mass)
        return dataclasses.replace(s, drag_model=drag_model, added_mass=on)

    def parts(self) -> tuple[Knots, ...]:
        return (self.level, self.density, self.viscosity, self.drag_coefficient)


def liquid_arrays(schedules: list[LiquidSchedule]) -> LiquidArrays:
    """Kernel arrays for one liquid schedule per candidate (or one shared)."""
    unique, index = distinct(schedules)
    per_row = {name: wp.array(np.array([f(s) for s in unique], np.int32)[index], dtype=wp.int32, device=DEVICE)
               for name, f in (("drag_model", lambda s: DRAG_MODELS[s.drag_model]),
                               ("added_mass", lambda s: int(s.added_mass)))}  # fmt: skip
    return schedule_arrays(schedules, LiquidArrays, **per_row)


NO_LIQUID = LiquidSchedule()


def seed_drag_factor(density: float, viscosity: float, drag_coefficient: float = DEFAULT_DRAG_COEFFICIENT) -> float:
    """The seed drag model's drag factor of a liquid relative to the seed's water, rho mu C_d / 1000 kg/m^3 (the
    host side of kernels/drag.py liquid_drag_factor: water 1, brine 2.28)."""
    return density * viscosity * drag_coefficient / float(SEED_WATER_DENSITY)


def liquid_wrench(model, q, qd, level, density, viscosity, drag_coefficient=DEFAULT_DRAG_COEFFICIENT, drag_model="seed"):
    """Liquid forces on every body (SPEC sections 5, 5b and 9), batched.

    q (N, nq), qd (N, nv); level [m], density [kg/m^3], viscosity and C_d are
    scalars or (N,) arrays; with ``drag_model="seed"`` the viscosity is the ratio
    to water's, with ``"reynolds"`` the dynamic viscosity [Pa s]. Returns
    (drag_force, drag_torque, buoyancy_force, buoyancy_torque), each (N, nb, 3),
    world frame, forces [N], torques [N m] about each body's centre of mass.
    """
    from .dynamics import liquid_forces_about_com

    q = np.atleast_2d(np.asarray(q, float))
    n = q.shape[0]
    cols = [np.broadcast_to(np.asarray(x, float), (n,)) for x in (level, density, viscosity, drag_coefficient)]
    names = ("level", "density", "viscosity", "drag_coefficient")
    scheds = [LiquidSchedule.make(drag_model, **{k: float(c[i]) for k, c in zip(names, cols)}) for i in range(n)]
    return liquid_forces_about_com(model, q, qd, liquid_arrays(scheds))
