"""Shared fixtures (helpers: the ``support`` package). Warp caches compiled kernels on disk, so each
kernel module compiles once per machine; the model is built once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

import warpwalk as ww
from support.sweeps import tiny_sweep_toml, write
from warpwalk.sweep import run_sweep


@pytest.fixture(scope="session")
def model():
    return ww.load_character()


@pytest.fixture(scope="session")
def tiny_sweep(tmp_path_factory):
    """Output directory of ``tiny_sweep_toml()``, run once per session in-process; tests must not write into it."""
    d = tmp_path_factory.mktemp("tiny_sweep")
    (d / "tiny.toml").write_text(tiny_sweep_toml())
    run_sweep(d / "tiny.toml", d / "out", workers=1, progress=False)
    return d / "out"


@pytest.fixture(scope="module")
def toy_config(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("cfg"))


@pytest.fixture(scope="module")
def reference(toy_config, tmp_path_factory) -> Path:
    """The toy sweep run uninterrupted, in-process."""
    out = tmp_path_factory.mktemp("ref") / "out"
    run_sweep(toy_config, out, workers=1, progress=False)
    return out


class WalkStepper:
    """One candidate of the walking kernel advanced one control step per ``step()``, the warm-up
    off, with its arrays (state, data, cs, cd, metrics) readable in between."""

    def __init__(self, model, ctrl, cmds, liquid, q0=None, qd0=None):
        from warpwalk import walk as W
        from warpwalk.balls import NO_BALLS, ball_arrays
        from warpwalk.kernels.walk_types import CommandArrays
        from warpwalk.liquid import liquid_arrays
        from warpwalk.schedule import schedule_arrays
        from warpwalk.state import State, make_data

        if q0 is None:
            q0, qd0 = W.initial_state(model, ctrl, cmds, 1)
        self.state, self.data = State(model, q0, qd0), make_data(model, 1)
        arrays = ctrl.candidates()
        arrays.warmup = 0.0
        self.cs, self.cd = W._controller_state(model, ctrl, self.state, cmds), W._controller_data(model, 1)
        self.metrics = W._metrics(1)
        self.args = [model.arrays, liquid_arrays([liquid]), ball_arrays([NO_BALLS], [0.7]), arrays,
                     schedule_arrays(cmds, CommandArrays), self.cs, self.cd, self.state.arrays, self.data,
                     self.metrics, 1]  # fmt: skip

    def step(self):
        from warpwalk.kernels import walk as K
        from warpwalk.launch import launch

        launch(K.simulate_walk, 1, self.args)
