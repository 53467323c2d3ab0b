"""One thread's CPU time per candidate-step of a scenario, best of K runs: the figure to compare two commits.

Wall-clock throughput on a shared machine moves by tens of per cent between runs; one launching thread's
CPU time (``time.thread_time``) moves far less. To compare two commits, run this in a checkout of each,
alternating, a few rounds, and compare the best figures (docs/performance.md):

    python benchmarks/step_cost.py walk       # 128 walks at 0.7 m/s in 0.5 m of water, 2000 steps
    python benchmarks/step_cost.py liquid     # the Bip released standing in 0.5 m of water (it falls and lies there)
    python benchmarks/step_cost.py passive    # the same on land
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import warpwalk as ww
from warpwalk.liquid import LiquidSchedule
from warpwalk.poses import standing_pose
from warpwalk.walk import CommandSchedule, run_walks

SCENARIOS = ("walk", "liquid", "passive")


def best_cpu_us(run, candidates: int, steps: int, repeat: int, warmup: int = 100) -> float:
    """Best-of-``repeat`` CPU time of this thread [us] per candidate-step of ``run(steps)``, which advances
    ``candidates`` candidates; ``run(warmup)`` first, to compile or load the kernels."""
    run(warmup)
    best = np.inf
    for _ in range(repeat):
        t = time.thread_time()
        run(steps)
        best = min(best, time.thread_time() - t)
    return best / (candidates * steps) * 1e6


def step_cost_us(scenario: str, candidates: int = 128, steps: int = 2000, repeat: int = 4) -> float:
    """Best-of-``repeat`` CPU time [us] per candidate-step of ``scenario`` (one of SCENARIOS), one thread."""
    model = ww.load_character()
    ctrl = ww.load_controller(model)
    liquid = LiquidSchedule.make(level=0.0 if scenario == "passive" else 0.5)
    q0 = np.tile(standing_pose(model), (candidates, 1))

    def run(n: int) -> None:
        if scenario == "walk":
            run_walks(model, ctrl, duration=n * model.config.timestep, commands=[CommandSchedule.make(speed=0.7)] * candidates,
                      liquid=liquid, threads=1)  # fmt: skip
        else:
            ww.simulate(model, q0, steps=n, liquid=liquid, threads=1)

    return best_cpu_us(run, candidates, steps, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", choices=SCENARIOS)
    ap.add_argument("--candidates", type=int, default=128)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=4)
    args = ap.parse_args()
    cost = step_cost_us(args.scenario, args.candidates, args.steps, args.repeat)
    print(f"{args.scenario}: {cost:.3f} us of CPU time per candidate-step (one thread, best of {args.repeat})")


if __name__ == "__main__":
    main()
