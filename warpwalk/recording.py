"""Recording: a simulation sampled at a frame rate, for USD export and plots.

A walk's frame k is the physics step nearest k / fps (``warpwalk.run_walks``; at
most one frame per step); ``simulate`` records every ``record_every`` steps. Body
poses are the world pose of each body frame (origin at the body's centre of mass,
axes aligned with the world at rest).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dynamics import forward_kinematics
from .model import Model
from .state import BALL_PARKED


@dataclass
class Recording:
    """One walk (or any run) of one candidate, sampled at ``fps``."""

    fps: float  # frames per second of the samples
    time: np.ndarray  # sample times [s] (F,), time[k] = time[0] + k / fps within a physics step
    body_pos: np.ndarray  # world CoM position of each body [m] (F, nb, 3)
    body_quat: np.ndarray  # world orientation of each body, (w, x, y, z) (F, nb, 4)
    liquid_level: np.ndarray  # liquid surface height above the ground [m] (F,); 0 = no liquid
    # thrown balls [m] (F, nballs, 3): BALL_PARKED until they are launched
    ball_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    ball_quat: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 4)))  # (w, x, y, z) (F, nballs, 4)
    ball_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))  # [m] (nballs,)
    metadata: dict = field(default_factory=dict)  # walk description for the file (speeds, liquid, fitness, ...)

    @property
    def frames(self) -> int:
        return len(self.time)

    @property
    def ball_in_play(self) -> np.ndarray:
        """(F, nballs): True from each ball's launch on (before, it is parked far away)."""
        return np.abs(self.ball_pos).max(-1, initial=0.0) < 0.5 * BALL_PARKED


def record_frames(model: Model, times: np.ndarray, q: np.ndarray, fps: float, liquid_level=0.0, **extra) -> Recording:
    """Recording of one candidate from sampled generalized coordinates ``q`` (F, nq)."""
    fk = forward_kinematics(model, q)
    level = np.broadcast_to(np.asarray(liquid_level, float), (len(times),)).copy()
    return Recording(fps=fps, time=np.asarray(times, float), body_pos=fk["pos"], body_quat=fk["quat"],
                     liquid_level=level, **extra)  # fmt: skip
