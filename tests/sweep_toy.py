"""Toy objective for the sweep tests: cheap, deterministic, no warpwalk import (no Warp start-up).

A weighted ellipsoid whose centre depends on the cell's level and speed; NaN
where x0 > problem["nan_above"] (a failed "simulation"). The environment
variable SWEEP_TOY_SLEEP [s per call] slows a sweep down enough to kill it
mid-way without changing its config.
"""

import os
import time

import numpy as np


def space(problem, cell):
    """Parameters x0..x{dims-1} in [-1, 2], starting at 0.5."""
    n = problem["dims"]
    return {"names": [f"x{i}" for i in range(n)], "x0": np.full(n, 0.5),
            "lower": np.full(n, -1.0), "upper": np.full(n, 2.0), "sigma0": None}  # fmt: skip


def evaluate(problem, cells, X):
    """Per row: weighted ellipsoid about (level + speed * i / dims)_i; metrics: distance, first coordinate."""
    time.sleep(float(os.environ.get("SWEEP_TOY_SLEEP", "0")))
    out = []
    for cell, x in zip(cells, X):
        centre = cell["level"] + cell["speed"] * np.arange(len(x)) / len(x)
        z = x - centre
        alpha, beta, gamma = cell["weights"]
        f = float(np.sum((alpha + beta * np.arange(len(x)) ** 2 + gamma) * z**2))
        out.append({"fitness": np.nan if x[0] > problem["nan_above"] else f,
                    "distance": float(np.linalg.norm(z)), "first": float(x[0])})  # fmt: skip
    return out


def whoami(problem, cells, X):
    """Per row: its first coordinate as fitness, the evaluating process id and its WARPWALK_THREADS.
    With ``problem["meet"] = [directory, n]`` a call first waits (at most 60 s) until n different
    processes have called, so that n slices cannot all be served by the first worker to start."""
    if "meet" in problem:
        where, n = problem["meet"]
        open(os.path.join(where, str(os.getpid())), "w").close()
        deadline = time.monotonic() + 60
        while len(os.listdir(where)) < n and time.monotonic() < deadline:
            time.sleep(0.01)
    threads = float(os.environ.get("WARPWALK_THREADS", "-1"))
    return [{"fitness": float(x[0]), "pid": float(os.getpid()), "threads": threads} for x in X]


def die_once(problem, cells, X):
    """whoami, except that the first call (across processes) kills its own process: a lost worker."""
    try:
        os.close(os.open(problem["marker"], os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        return whoami(problem, cells, X)
    os._exit(1)
