"""Sweep files and outputs of the tests: the toy objective's sweep (``sweep_toy.py``), the smallest real
sweep, quick.toml, and a sweep's deterministic outputs and their digest."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import tomli_w

from warpwalk.sweep import BEST_DIR, HISTORY

TESTS = Path(__file__).resolve().parents[1]
QUICK = TESTS.parent / "configs" / "sweeps" / "quick.toml"
DATA = TESTS / "data" / "reference_walks.npz"  # bit-for-bit references (test_bit_identical.py)
TOY = """\
name = "toy"
seed = 3

[[study]]
name = "t"
levels = [0.0, 0.5]
speeds = [0.7]
weights = [[3.0, 6.0, 1.0]]
seeds = [1]

[cma]
popsize = 8
max_generations = 10

[problem]
evaluate = "sweep_toy:evaluate"
space = "sweep_toy:space"
dims = 4
nan_above = 1.0
"""


def write(tmp_path: Path, text: str = TOY, name: str = "toy.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def results(out: Path) -> dict[str, bytes]:
    """The deterministic outputs of a sweep: history and best parameters, as bytes."""
    paths = [out / HISTORY, *sorted((out / BEST_DIR).glob("*.json"))]
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in paths}


def snapshot(d: Path) -> dict:
    return {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(d.rglob("*")) if p.is_file()}


def tiny_sweep_toml(levels=(0.0, 0.5), duration: float = 2.0) -> str:
    """The smallest real sweep of the walking objective: one run per level [m] at 0.7 m/s, f(3,6,1), 4
    candidates x 1 generation of ``duration`` s walks with a 1 s warm-up. Its best walks do not meet the
    speed test: that is not what the tests using it check."""
    return tomli_w.dumps({
        "name": "tiny", "seed": 0,
        "study": [{"name": "t", "levels": list(levels), "speeds": [0.7], "weights": [[3.0, 6.0, 1.0]], "seeds": [1]}],
        "cma": {"popsize": 4, "max_generations": 1, "sigma0": 0.1},
        "problem": {"duration": duration, "warmup": 1.0},
    })  # fmt: skip


def sweep_digest(files: dict[str, bytes]) -> np.ndarray:
    """sha256 of a sweep's deterministic outputs (history and best files, in name order)."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name] + b"\0")
    return np.frombuffer(h.digest(), dtype=np.uint8)
