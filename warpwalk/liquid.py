"""Liquids: presets (configs/liquids/*.toml), schedules over time, and the liquid_wrench API.

A liquid is (level h [m], density rho [kg/m^3], viscosity ratio mu = viscosity /
water's, drag coefficient C_d). Each may change during a walk (a Schedule).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from . import tomlconfig
from .errors import UserError
from .kernels.types import LiquidArrays
from .schedule import Knots, Schedule, schedule_arrays

DEFAULT_DRAG_COEFFICIENT = 1.0  # cylinder in cross-flow at the Reynolds numbers of walking limbs (~1e4-1e5)


@dataclass(frozen=True)
class LiquidPreset:
    """A named liquid: density [kg/m^3], viscosity ratio to water, drag coefficient."""

    name: str
    density: float
    viscosity: float
    drag_coefficient: float = DEFAULT_DRAG_COEFFICIENT

    def check(self, err):
        for k in ("density", "viscosity", "drag_coefficient"):
            if getattr(self, k) < 0:
                err(k, f"must be >= 0, got {getattr(self, k)}")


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
    """Liquid over time: level [m], density [kg/m^3], viscosity ratio, drag coefficient."""

    level: Knots = ((0.0, 0.0),)
    density: Knots = ((0.0, 1000.0),)
    viscosity: Knots = ((0.0, 1.0),)
    drag_coefficient: Knots = ((0.0, DEFAULT_DRAG_COEFFICIENT),)


def liquid_arrays(schedules: list[LiquidSchedule]) -> LiquidArrays:
    """Kernel arrays for one liquid schedule per candidate (or one shared)."""
    return schedule_arrays(schedules, LiquidArrays)


NO_LIQUID = LiquidSchedule()


def liquid_wrench(model, q, qd, level, density, viscosity, drag_coefficient=DEFAULT_DRAG_COEFFICIENT):
    """Liquid forces on every body (SPEC section 9), batched.

    q (N, nq), qd (N, nv); level [m], density [kg/m^3], viscosity ratio and C_d
    are scalars or (N,) arrays. Returns (drag_force, drag_torque,
    buoyancy_force, buoyancy_torque), each (N, nb, 3), world frame, forces [N],
    torques [N m] about each body's centre of mass.
    """
    from .dynamics import liquid_forces_about_com

    q = np.atleast_2d(np.asarray(q, float))
    n = q.shape[0]
    cols = [np.broadcast_to(np.asarray(x, float), (n,)) for x in (level, density, viscosity, drag_coefficient)]
    names = ("level", "density", "viscosity", "drag_coefficient")
    scheds = [LiquidSchedule.make(**{k: float(c[i]) for k, c in zip(names, cols)}) for i in range(n)]
    return liquid_forces_about_com(model, q, qd, liquid_arrays(scheds))
