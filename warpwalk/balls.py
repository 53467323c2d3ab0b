"""Thrown balls (``warpwalk walk --balls N``): when and how balls fly at the character.

Ball k is launched at ``first + k * interval`` seconds, alternately from the
character's left side and from the front, ``distance`` metres from the torso,
aimed ballistically to hit the torso centre (0.45 m above the pelvis) after a
flight at ``speed`` m/s, leading the target by the commanded walking speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from .errors import InputError
from .kernels.types import BallArrays
from .runtime import DEVICE, make_struct
from .schedule import distinct

TORSO_ABOVE_PELVIS = 0.45  # m
G = 9.81


@dataclass(frozen=True)
class BallThrows:
    """A series of thrown balls: count, mass [kg], speed [m/s], radius [m], timing [s], distance [m]."""

    count: int = 0
    mass: float = 5.0
    speed: float = 5.0
    radius: float = 0.12  # a 5 kg medicine ball
    first: float = 4.0
    interval: float = 3.0
    distance: float = 1.5
    friction: float = 0.5
    # contact of a sand-filled medicine ball with the torso (or the ground): a soft spring,
    # contact time pi sqrt(m / k) = 70 ms at 5 kg, damping ratio 0.3 (restitution ~0.37)
    stiffness: float = 1.0e4  # N/m
    damping: float = 134.0  # N s/m

    def __post_init__(self):
        if self.count < 0:
            raise InputError("{count}: must be >= 0, got {value}", value=self.count)
        for name in ("mass", "speed", "radius", "interval", "distance", "stiffness"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"{{{name}}}: must be > 0, got {{value}}", value=v)

    def thrown_within(self, duration: float) -> int:
        """How many balls a walk of ``duration`` [s] launches (ball k at first + k * interval)."""
        return 0 if duration < self.first else int((duration - self.first) // self.interval) + 1

    def launches(self, walk_speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times (n,), offsets from the pelvis (n, 3), velocities (n, 3)), character frame."""
        n = max(self.count, 1)
        times = self.first + self.interval * np.arange(n)
        if self.count == 0:
            times[:] = np.inf  # a parked ball that never launches
        flight = self.distance / self.speed
        off, vel = np.zeros((n, 3)), np.zeros((n, 3))
        lead = walk_speed * flight  # the torso moves forward during the flight
        for k in range(n):
            side = k % 2 == 0
            start = np.array([self.distance, 0.0, lead]) if side else np.array([0.0, 0.0, self.distance + lead])
            target = np.array([0.0, TORSO_ABOVE_PELVIS, lead])
            off[k] = start + [0.0, TORSO_ABOVE_PELVIS, 0.0]
            vel[k] = (target - off[k]) / flight + [0.0, 0.5 * G * flight, 0.0]
        return times, off, vel


def ball_arrays(throws: list[BallThrows], walk_speeds: list[float]) -> BallArrays:
    """Kernel arrays: one row per candidate (throws and walk speeds repeat to the longer list)."""
    n = max(len(throws), len(walk_speeds))
    unique, index = distinct([(throws[i % len(throws)], walk_speeds[i % len(walk_speeds)]) for i in range(n)])
    rows = [t.launches(v) for t, v in unique]
    k = max(len(r[0]) for r in rows)

    def pad(x, fill):
        return np.concatenate([x, np.full((k - len(x), *x.shape[1:]), fill)]) if len(x) < k else x

    def per_row(column, fill, dtype):
        return wp.array(np.stack([pad(r[column], fill) for r in rows])[index], dtype=dtype, device=DEVICE)

    def per_throw(key):
        return wp.array(np.array([getattr(t, key) for t, _ in unique])[index], dtype=wp.float64, device=DEVICE)

    return make_struct(
        BallArrays,
        ball_launch_time=per_row(0, np.inf, wp.float64),
        ball_launch_offset=per_row(1, 0.0, wp.vec3d),
        ball_launch_velocity=per_row(2, 0.0, wp.vec3d),
        **{f"ball_{key}": per_throw(key) for key in ("radius", "mass", "friction", "stiffness", "damping")},
    )


NO_BALLS = BallThrows()
