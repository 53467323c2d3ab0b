"""Gait traits of a walk (the seed's study): how high and how straight the swing foot travels, how
the swing tibia and the torso lean, measured per walk over the evaluation window after the warm-up.

Frames (SPEC 2): world y up, ground at y = 0; the walk's *heading* is the unit horizontal direction
of the pelvis's displacement over the window's steps (the direction of motion; +z for a straight
walk at heading 0), the *sagittal plane* the vertical plane along it. A body's pose is its centre of mass and
its orientation (body axes along the world's at rest). Steps come from the controller's stance per
frame (``WalkResult.frames["stance"]``: 0 left stance, the right foot swings; 1 the reverse): a step
runs from the first frame of a stance (lift-off of its swing foot) to the first frame of the next
(touch-down). The window's steps are those that start at or after the warm-up and end within the
recording.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import quat_rotate
from .objective import METRIC_AXES, NORMED
from .recording import Recording
from .walk import WalkResult

FEET = ("lFoot", "rFoot")  # swing foot of stance 1, of stance 0: index 1 - stance
SHANKS = ("lLowerLeg", "rLowerLeg")
TORSO, PELVIS = "torso", "pelvis"
LONG_AXIS = np.array([0.0, 1.0, 0.0])  # body frame: the shank's capsule axis (ankle -> knee), the torso's up
START_SLACK = 1e-9  # s: a step starting this close before the warm-up's end belongs to the window

# gait trait -> (what, unit); NaN for a walk that fell or failed, or that has no step in its window;
# the liquid's two NaN where no step's swing had liquid (level 0)
GAIT = {
    "steps": ("steps in the window", "-"),
    "peak_height": ("swing-foot peak height above the ground (foot COM), mean over steps", "m"),
    "peak_above_surface": ("swing-foot peak height above the liquid surface, mean over steps", "m"),
    "leaves_liquid": ("fraction of steps whose swing-foot peak is above the surface", "-"),
    "tibia_angle": ("swing tibia (ankle -> knee) to the heading at mid-swing, sagittal plane, mean over steps; "
                    "90 = vertical, below 90 = knee ahead of the ankle", "deg"),
    "torso_lean": ("torso pitch from vertical, forward positive, mean over the window", "deg"),
    "lateral_excursion": ("swing foot's max horizontal deviation from its lift-off -> touch-down line, mean over steps",
                          "m"),
}  # fmt: skip
GAIT_TRAITS = tuple(GAIT)
# every trait of a walk, in table order: the gait's, the objective's terms per second of the window, the speed error
TRAITS = {
    **GAIT,
    **{f"{metric}_per_s": METRIC_AXES[f"{metric}_per_s"] for _, metric, _ in NORMED},
    "speed_error": ("relative error of the mean speed over the window", "-"),
}


@dataclass(frozen=True)
class Step:
    """One step of a recording: frames ``start`` (lift-off) to ``end`` (touch-down) inclusive."""

    start: int
    end: int
    swing: int  # the swing leg: 0 left, 1 right


def window_steps(time: np.ndarray, stance: np.ndarray, warmup: float) -> list[Step]:
    """The complete steps starting at or after ``warmup`` [s], from per-frame ``time`` [s] and ``stance`` (F,)."""
    starts = np.flatnonzero(np.diff(stance)) + 1  # first frame of each stance after the first
    return [Step(int(a), int(b), 1 - int(stance[a])) for a, b in zip(starts[:-1], starts[1:])
            if time[a] >= warmup - START_SLACK]  # fmt: skip


def _sagittal(axis: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Components (along the heading, up) of world vectors ``axis`` (..., 3) in the sagittal plane."""
    return axis[..., [0, 2]] @ heading, axis[..., 1]


def _line_deviation(path: np.ndarray) -> float:
    """Largest distance [m] of the points ``path`` (K, 2) from the line through its first and last."""
    chord = path[-1] - path[0]
    u = chord / max(np.linalg.norm(chord), np.finfo(float).tiny)  # zero chord: the distance to the first point
    rel = path - path[0]
    return float(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max())


def gait_traits(rec: Recording, stance: np.ndarray, body_names: list[str], warmup: float,
                fell: bool = False) -> dict[str, float]:  # fmt: skip
    """The gait traits of GAIT_TRAITS (units there) of one walk from its recording, its stance per frame
    (F,) and the model's ``body_names``, over the window from ``warmup`` [s]; NaN for a walk that
    ``fell`` (or failed) and for one without a step in its window (``steps`` 0)."""
    steps = [] if fell else window_steps(rec.time, np.asarray(stance), warmup)
    out = dict.fromkeys(GAIT_TRAITS, np.nan) | {"steps": float(len(steps))}
    if not steps:
        return out
    idx = body_names.index
    pos, quat = rec.body_pos, rec.body_quat
    first, last = pos[[steps[0].start, steps[-1].end], idx(PELVIS)][:, [0, 2]]
    heading = (last - first) / np.linalg.norm(last - first)
    peaks, above, wet, tibia, lateral = [], [], [], [], []
    for s in steps:
        foot = pos[s.start : s.end + 1, idx(FEET[s.swing])]
        level = rec.liquid_level[s.start : s.end + 1]
        peaks.append(foot[:, 1].max())
        above.append((foot[:, 1] - level).max())
        wet.append(level.max() > 0)
        t = rec.time[s.start : s.end + 1]
        mid = s.start + int(np.argmin(np.abs(t - 0.5 * (t[0] + t[-1]))))
        along, up = _sagittal(quat_rotate(quat[mid, idx(SHANKS[s.swing])], LONG_AXIS), heading)
        tibia.append(np.degrees(np.arctan2(up, along)))
        lateral.append(_line_deviation(foot[:, [0, 2]]))
    above = np.array(above)[np.array(wet)]
    window = rec.time >= warmup - START_SLACK
    along, up = _sagittal(quat_rotate(quat[window, idx(TORSO)], LONG_AXIS), heading)
    lean = np.degrees(np.arctan2(along, up))
    out.update(peak_height=float(np.mean(peaks)), tibia_angle=float(np.mean(tibia)), torso_lean=float(np.mean(lean)),
               lateral_excursion=float(np.mean(lateral)))  # fmt: skip
    if above.size:
        out.update(peak_above_surface=float(above.mean()), leaves_liquid=float(np.mean(above > 0)))
    return out


def walk_traits(result: WalkResult, body_names: list[str], warmup: float) -> list[dict[str, float]]:
    """Every trait of TRAITS per candidate of a walk recorded at some fps (``run_walks(..., fps=...)``):
    the gait traits over the window from ``warmup`` [s], the objective's terms per second of the
    window and the speed error from its metrics."""
    m = result.metrics
    window = np.where(m["window_time"] > 0, m["window_time"], np.nan)
    fell = m["fell"] | np.asarray(m["failed"], bool)
    out = []
    for c, rec in enumerate(result.recordings):
        traits = gait_traits(rec, result.frames["stance"][:, c], body_names, warmup, bool(fell[c]))
        traits.update({f"{metric}_per_s": float(m[metric][c] / window[c]) for _, metric, _ in NORMED})
        out.append(traits | {"speed_error": float(m["speed_error"][c])})
    return out
