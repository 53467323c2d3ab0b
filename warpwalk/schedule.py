"""Schedules: four quantities that change piecewise linearly over time (liquid, user commands).

Each quantity is given by knots ((t [s], value), ...): linear between them,
constant before the first and after the last. On the command line a value is
a number (``0.5``) or ``t:v`` pairs (``0:0.2,30:0.8``: 0.2 at 0 s to 0.8 at 30 s).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np
import warp as wp

from .errors import UserError
from .runtime import DEVICE, make_struct

Knots = tuple[tuple[float, float], ...]


def parse_schedule(text: str, name: str, signed: bool = False) -> Knots:
    """``"0.5"`` -> constant; ``"0:0.2,30:0.8"`` -> knots. Errors are one-line UserErrors naming ``name``."""
    try:
        if ":" not in text:
            knots = ((0.0, float(text)),)
        else:
            knots = tuple((float(t), float(v)) for t, v in (item.split(":") for item in text.split(",")))
    except ValueError:
        raise UserError(f"{name}: expected a number or t:value pairs like 0:0.2,30:0.8, got {text!r}") from None
    return check_knots(knots, name, signed)


def check_knots(knots, name: str, signed: bool = False) -> Knots:
    """Validate knots: finite, times >= 0 and strictly increasing, values >= 0 unless ``signed``."""
    knots = tuple((float(t), float(v)) for t, v in knots)
    if not knots:
        raise UserError(f"{name}: empty schedule")
    for t, v in knots:
        if not (math.isfinite(t) and math.isfinite(v)):
            raise UserError(f"{name}: schedule values must be finite, got {t}:{v}")
        if t < 0 or (v < 0 and not signed):
            raise UserError(f"{name}: times{'' if signed else ' and values'} must be >= 0, got {t}:{v}")
    times = [t for t, _ in knots]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise UserError(f"{name}: schedule times must increase strictly, got {times}")
    return knots


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Base of four-quantity schedules; subclasses name the fields (each Knots) in kernel order."""

    SIGNED: ClassVar[tuple[str, ...]] = ()  # fields whose values may be negative

    @classmethod
    def make(cls, **values):
        """Each field: a number (constant) or knots ((t, value), ...); missing fields keep their defaults."""
        out = {}
        for f in dataclasses.fields(cls):
            x = values.pop(f.name, None)
            if x is None:
                continue
            out[f.name] = check_knots(((0.0, x),) if np.isscalar(x) else x, f.name, f.name in cls.SIGNED)
        if values:
            raise TypeError(f"{cls.__name__}: unknown fields {sorted(values)}")
        return cls(**out)

    def parts(self) -> tuple[Knots, ...]:
        return tuple(getattr(self, f.name) for f in dataclasses.fields(self))

    def knot_times(self) -> np.ndarray:
        """Union of every quantity's knot times [s]."""
        return np.unique(np.concatenate([[t for t, _ in k] for k in self.parts()]))

    def at(self, t) -> np.ndarray:
        """The four quantities at times t, shape (..., 4)."""
        t = np.asarray(t, float)
        return np.stack([np.interp(t, [a for a, _ in k], [b for _, b in k]) for k in self.parts()], -1)

    def changes(self) -> bool:
        return any(len({v for _, v in k}) > 1 for k in self.parts())


def distinct(items: list) -> tuple[list, np.ndarray]:
    """The distinct ``items`` (hashable; equal ones, by ==, once) in first-seen order, and for each item its
    index among them (len(items),): a batch's per-candidate lists repeat a few values, often one object."""
    first: dict = {}
    by_id: dict[int, int] = {}  # hashes each object once
    index = np.empty(len(items), dtype=np.intp)
    for i, x in enumerate(items):
        k = by_id.get(id(x))
        if k is None:
            k = by_id[id(x)] = first.setdefault(x, len(first))
        index[i] = k
    return list(first), index


def values_at(schedules: list[Schedule], t, n: int) -> np.ndarray:
    """The four quantities of n candidates at times ``t`` [s] (scalar or (n,)), (n, 4); candidate i
    follows schedules[i % len]."""
    unique, index = distinct(schedules)
    rows = index[np.arange(n) % len(schedules)]
    t = np.broadcast_to(np.asarray(t, dtype=np.float64), (n,))
    out = np.empty((n, 4))
    for k, s in enumerate(unique):
        mine = rows == k
        out[mine] = s.at(t[mine])
    return out


def schedule_arrays(schedules: list[Schedule], struct_cls, **fields):
    """Kernel struct (knot_time (R, K), knot_value (R, K) vec4) of one schedule per row, knots padded
    to a common count by repeating the last values past the last knot; ``fields``: the struct's other
    arrays, given by the caller."""
    unique, index = distinct(schedules)
    times = [s.knot_times() for s in unique]
    k = max(len(t) for t in times)
    kt = np.empty((len(unique), k))
    kv = np.empty((len(unique), k, 4))
    for r, (s, t) in enumerate(zip(unique, times)):
        kt[r] = np.r_[t, t[-1] + 1.0 + np.arange(k - len(t))]
        kv[r] = s.at(kt[r])
    return make_struct(struct_cls, knot_time=wp.array(kt[index], dtype=wp.float64, device=DEVICE),
                       knot_value=wp.array(kv[index], dtype=wp.vec4d, device=DEVICE), **fields)  # fmt: skip
