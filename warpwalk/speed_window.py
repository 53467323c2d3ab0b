"""Speeds over a window of a walk (SPEC 7, f_speed): the mean and desired sagittal speed and the
relative speed error, from the distances the walk kernel integrates after the warm-up
(MetricArrays.distance, desired_distance, window_time) or their samples in a walk's series."""

from __future__ import annotations

import numpy as np

WINDOW_START_SLACK = 1e-9  # s: a sample this close before the window's start opens the window
SPEED_FLOOR = 1e-9  # m/s: floor of |desired speed| in the relative error


def window_speeds(distance, desired, span) -> dict[str, np.ndarray]:
    """``mean_speed`` and ``desired_speed`` [m/s], ``speed_error`` = |mean - desired| / |desired| and
    ``speed_window`` = span [s], from the distances [m] walked and commanded in ``span`` [s] (arrays or
    scalars; NaN where span is 0)."""
    per = np.where(span > 0, span, np.nan)
    mean, want = distance / per, desired / per
    return {
        "mean_speed": mean,
        "desired_speed": want,
        "speed_error": np.abs(mean - want) / np.maximum(np.abs(want), SPEED_FLOOR),
        "speed_window": np.asarray(span, float).copy(),
    }


def last_window(series: dict[str, np.ndarray], window: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance [m], commanded distance [m], time in the metric window [s]) per candidate over the last
    ``window`` seconds of a walk's series (WalkResult.series)."""
    t = series["time"]
    k0 = int(np.searchsorted(t, t[-1] - window - WINDOW_START_SLACK))
    distance, desired, span = (series[k][-1] - series[k][k0] for k in ("distance", "desired_distance", "window_time"))
    return distance, desired, span
