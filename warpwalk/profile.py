"""Per-part cost of one walk step (``warpwalk bench --profile``), on the machine at hand.

N candidates of the default controller walk in a liquid (the bench's 0.5 m of water) for
``walk_seconds`` to reach a representative state; then, on copies of that state, one launch of
kernels/profile.py's ``profile_part`` per part repeats the part ``reps`` times per candidate
(see that module for what each part covers and how repeating it drifts the copy), and one
launch of ``simulate_walk`` runs ``reps`` full steps. Figures are microseconds per
candidate-step, two ways: ``cpu_us``, this process's CPU time (every thread, from
time.process_time) over N * reps, which another job on the cores hardly changes; and
``wall_us``, the launch's wall time times its threads over N * reps, which it does.
"""

from __future__ import annotations

import math
import time

from .balls import NO_BALLS
from .controller_arrays import Controller
from .errors import UserError
from .kernels import profile as P
from .kernels import walk as K
from .kernels.codes import ProfilePart
from .launch import default_threads, launch
from .liquid import LiquidSchedule
from .model import Model
from .runtime import prepare
from .walk import CommandSchedule, start_walks
from .walk_buffers import WalkBuffers

PARTS = {p.name.lower(): p for p in ProfilePart}
WALK_SECONDS = 1.0  # s of walking before the measurement: past the first steps
REPS = 20  # repetitions of each part per candidate


def _cost(buf: WalkBuffers, kernel, extra: list, reps: int, threads: int, repeat: int) -> dict[str, float]:
    """Best of ``repeat`` launches of ``kernel`` on copies of ``buf``: {"cpu_us", "wall_us"} per candidate-step."""
    cpu = wall = math.inf
    for _ in range(repeat):
        b = buf.copy()
        c, w = time.process_time(), time.perf_counter()
        launch(kernel, b.n, [*b.kernel_args(), *extra], threads=threads)
        cpu, wall = min(cpu, time.process_time() - c), min(wall, time.perf_counter() - w)
    steps = buf.n * reps
    return {"cpu_us": 1e6 * cpu / steps, "wall_us": 1e6 * wall * threads / steps}


def run_profile(model: Model, controller: Controller, liquid: LiquidSchedule, candidates: int,
                walk_seconds: float = WALK_SECONDS, reps: int = REPS, threads: int | None = None,
                repeat: int = 1) -> dict:  # fmt: skip
    """Cost of each part of a walk step and of the full step [us per candidate-step] (module docstring)
    for ``candidates`` walks with ``controller``'s defaults in ``liquid``; returns a JSON-ready dict.

    ``threads``: launch threads (default: $WARPWALK_THREADS or the CPU count); ``repeat``: each figure
    is the best of that many launches.
    """
    if candidates < 1 or reps < 1 or repeat < 1 or not 0 <= walk_seconds < math.inf:
        raise UserError(f"profile: candidates, reps and repeat must be >= 1 and the walk >= 0 s, got "
                        f"{candidates}, {reps}, {repeat}, {walk_seconds}")  # fmt: skip
    prepare(P.profile_part)
    buf = start_walks(model, controller, [CommandSchedule()] * candidates, [liquid], [NO_BALLS])
    steps = round(walk_seconds / model.timestep)
    buf.advance(steps, threads=threads)
    t = max(1, min(threads or default_threads(), candidates))
    parts = {name: _cost(buf, P.profile_part, [int(p), reps], reps, t, repeat) for name, p in PARTS.items()}
    total = {k: sum(p[k] for p in parts.values()) for k in ("cpu_us", "wall_us")}
    full = _cost(buf, K.simulate_walk, [reps], reps, t, repeat)
    return {
        "candidates": candidates,
        "walk_s": steps * model.timestep,
        "reps": reps,
        "threads": t,
        "fallen": int(buf.cs.fallen.numpy().sum()),
        "failed": int(buf.state.failed.sum()),
        "units": "us per candidate-step: cpu_us = process CPU time (all threads), wall_us = wall time x threads",
        "parts": parts,
        "sum_of_parts": total,
        "full_step": full,
        "sum_over_full": total["cpu_us"] / full["cpu_us"],
    }
