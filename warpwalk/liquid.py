"""Liquids: presets (configs/liquids/*.toml), schedules over time, and the liquid_wrench API.

A liquid is (level h [m], density rho [kg/m^3], viscosity ratio mu = viscosity /
water's, drag coefficient C_d). Each may change during a walk: a schedule is
piecewise linear in time through knots and constant outside them. On the
command line a value is either a number (``0.5``) or ``t:v`` pairs
(``0:0.2,30:0.8`` = from 0.2 at 0 s to 0.8 at 30 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import warp as wp

from . import tomlconfig
from .errors import UserError
from .kernels.types import LiquidArrays
from .runtime import DEVICE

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


Knots = tuple[tuple[float, float], ...]


def parse_schedule(text: str, name: str) -> Knots:
    """``"0.5"`` -> constant; ``"0:0.2,30:0.8"`` -> knots (t [s], value). Errors are UserErrors."""
    try:
        if ":" not in text:
            knots = ((0.0, float(text)),)
        else:
            knots = tuple((float(t), float(v)) for t, v in (item.split(":") for item in text.split(",")))
    except ValueError:
        raise UserError(f"--{name}: expected a number or t:value pairs like 0:0.2,30:0.8, got {text!r}") from None
    return check_knots(knots, name)


def check_knots(knots, name: str) -> Knots:
    """Validate knots: finite, times strictly increasing and >= 0, values >= 0."""
    knots = tuple((float(t), float(v)) for t, v in knots)
    if not knots:
        raise UserError(f"{name}: empty schedule")
    for t, v in knots:
        if not (math.isfinite(t) and math.isfinite(v)):
            raise UserError(f"{name}: schedule values must be finite, got {t}:{v}")
        if v < 0 or t < 0:
            raise UserError(f"{name}: times and values must be >= 0, got {t}:{v}")
    times = [t for t, _ in knots]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise UserError(f"{name}: schedule times must increase strictly, got {times}")
    return knots


@dataclass(frozen=True)
class LiquidSchedule:
    """Liquid parameters over time: piecewise linear through knots, constant outside."""

    level: Knots = ((0.0, 0.0),)
    density: Knots = ((0.0, 1000.0),)
    viscosity: Knots = ((0.0, 1.0),)
    drag_coefficient: Knots = ((0.0, DEFAULT_DRAG_COEFFICIENT),)

    @classmethod
    def make(cls, level=0.0, density=1000.0, viscosity=1.0, drag_coefficient=DEFAULT_DRAG_COEFFICIENT):
        """Each argument: a number (constant) or knots ((t, value), ...)."""

        def knots(x, name):
            return check_knots(((0.0, x),) if np.isscalar(x) else x, name)

        return cls(
            knots(level, "level"),
            knots(density, "density"),
            knots(viscosity, "viscosity"),
            knots(drag_coefficient, "drag_coefficient"),
        )

    def knot_times(self) -> np.ndarray:
        """Union of every parameter's knot times (s)."""
        return np.unique(np.concatenate([[t for t, _ in k] for k in self._parts()]))

    def _parts(self):
        return (self.level, self.density, self.viscosity, self.drag_coefficient)

    def at(self, t) -> np.ndarray:
        """(level, density, viscosity, C_d) at times t (..., 4)."""
        t = np.asarray(t, float)
        return np.stack([np.interp(t, [a for a, _ in k], [b for _, b in k]) for k in self._parts()], -1)

    def changes(self) -> bool:
        return any(len({v for _, v in k}) > 1 for k in self._parts())


def liquid_arrays(schedules: list[LiquidSchedule]) -> LiquidArrays:
    """Kernel arrays for one schedule per candidate (or a single shared one), knots padded to a common count."""
    times = [s.knot_times() for s in schedules]
    k = max(len(t) for t in times)
    kt = np.empty((len(schedules), k))
    kv = np.empty((len(schedules), k, 4))
    for r, (s, t) in enumerate(zip(schedules, times)):
        # pad by extending the time line past the last knot with the last value
        pad = t[-1] + 1.0 + np.arange(k - len(t))
        kt[r] = np.r_[t, pad]
        kv[r] = s.at(kt[r])
    a = LiquidArrays()
    a.knot_time = wp.array(kt, dtype=wp.float64, device=DEVICE)
    a.knot_value = wp.array(kv, dtype=wp.vec4d, device=DEVICE)
    return a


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
    scheds = [LiquidSchedule.make(*(float(c[i]) for c in cols)) for i in range(n)]
    return liquid_forces_about_com(model, q, qd, liquid_arrays(scheds))
