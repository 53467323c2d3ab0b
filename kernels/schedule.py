"""Piecewise-linear schedules of four values over time (liquid parameters, user commands)."""

import warp as wp

from .spatial import ONE, f64

wp.set_module_options({"enable_backward": False})


@wp.func
def schedule_at(t: f64, knot_time: wp.array2d(dtype=f64), knot_value: wp.array2d(dtype=wp.vec4d), row: int) -> wp.vec4d:
    """Values at time t [s]: linear between the knots of ``row``, constant before the first and after the last."""
    n = knot_time.shape[1]
    if t <= knot_time[row, 0]:
        return knot_value[row, 0]
    for k in range(n - 1):
        t1 = knot_time[row, k + 1]
        if t < t1:
            t0 = knot_time[row, k]
            s = (t - t0) / (t1 - t0)
            return knot_value[row, k] * (ONE - s) + knot_value[row, k + 1] * s
    return knot_value[row, n - 1]
