"""Memory-derived limits (warpwalk.limits): the estimates bound what warpwalk allocates, and sizes
that cannot fit are one-line errors before anything is allocated or written."""

from __future__ import annotations

import tracemalloc

import pytest

import warpwalk as ww
from warpwalk import bench, limits
from warpwalk.errors import UserError
from warpwalk.sweep import run_sweep

from support.sweeps import TOY, write


def test_candidate_estimate_bounds_the_measured_arrays(model):
    ctrl = ww.load_controller(model)
    measured = bench.memory_per_candidate(model, ctrl)["walk"]  # bytes of every per-candidate Warp array
    assert measured <= limits.WALK_CANDIDATE_BYTES < 1.5 * measured


@pytest.mark.parametrize("n, duration, fps, balls", [(3, 2.5, 60.0, 1), (1, 20.0, None, 0)])
def test_walk_estimate_bounds_the_measured_host_memory(model, n, duration, fps, balls):
    """tracemalloc sees numpy and Python allocations (the series, frames and recordings that grow
    with duration and fps); the Warp arrays are bounded by the test above."""
    ctrl = ww.load_controller(model)
    ww.run_walks(model, ctrl, duration=0.5, fps=60.0)  # kernels loaded, caches warm
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        ww.run_walks(model, ctrl, duration=duration, fps=fps, balls=ww.BallThrows(count=balls),
                     commands=[ww.CommandSchedule.make(speed=0.5 + 0.1 * i) for i in range(n)])  # fmt: skip
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    warp_arrays = n * (limits.WALK_CANDIDATE_BYTES + balls * limits.BALL_CANDIDATE_BYTES)
    host_estimate = limits.walk_bytes(n, duration, fps, balls) - warp_arrays
    assert peak <= host_estimate < 5 * peak


def test_sizes_beyond_memory_are_refused_with_the_memory_they_need():
    budget = limits.memory_budget()
    with pytest.raises(UserError, match=r"walk: 1 walk\(s\) of 1e\+300 s would need about .* GB of memory"):
        limits.require_walk(1, 1e300, what="walk")
    seconds = 2 * budget / (limits.SERIES_SAMPLE_BYTES / limits.SERIES_INTERVAL)  # twice what the series can hold
    with pytest.raises(UserError, match="GB of memory, more than the"):
        limits.require_walk(1, seconds)
    limits.require_walk(1, seconds / 4)  # half the budget: fine
    with pytest.raises(UserError, match=r"at 60 fps with 1000 balls"):
        limits.require_walk(1, 0.75 * seconds, fps=60.0, balls=1000)
    with pytest.raises(UserError, match=r"cma.popsize: 2 runs x 1e\+11 candidates"):
        limits.require_population(100_000_000_000, 40, 2)


def test_run_walks_refuses_before_allocating(model):
    ctrl = ww.load_controller(model)
    with pytest.raises(UserError, match="would need about"):
        ww.run_walks(model, ctrl, duration=1e7, fps=60.0)  # 1e7 s at 60 fps: 6e8 frames


@pytest.mark.parametrize("old, new, needle", [
    ("popsize = 8", "popsize = 100000000000", "cma.popsize: 2 runs x 1e+11 candidates of 4 parameters"),
])  # fmt: skip
def test_a_population_beyond_memory_fails_before_anything_is_written(tmp_path, old, new, needle):
    config = write(tmp_path, TOY.replace(old, new))
    with pytest.raises(UserError) as e:
        run_sweep(config, tmp_path / "out", workers=1, progress=False)
    assert needle in str(e.value) and "GB of memory" in str(e.value) and str(e.value).startswith(str(config))
    assert not (tmp_path / "out").exists()
