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
