"""Cost of the liquid model: per candidate-step CPU time against the surface-element count and the level.

The passive Bip (standing start, ground contact) in water, one thread, 64 candidates, CPU time
of the launching thread (so other jobs on the machine distort it less than wall time):

    python benchmarks/liquid_cost.py [--steps 400]

Prints two Markdown tables: against element_size at a 0.5 m level (level 0 is the cost without
liquid), and against the level at the default resolution.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
from step_cost import best_cpu_us

from warpwalk.character import load_character_config
from warpwalk.liquid import LiquidSchedule
from warpwalk.model import build_model
from warpwalk.poses import standing_pose
from warpwalk.simulate import simulate

N = 64


def step_cost_us(model, level: float, steps: int, repeats: int = 3) -> float:
    """Best-of-``repeats`` CPU time per candidate-step [us] of the passive Bip at ``level`` [m]."""
    q0 = np.tile(standing_pose(model), (N, 1))
    liquid = LiquidSchedule.make(level=level)
    return best_cpu_us(lambda n: simulate(model, q0, steps=n, liquid=liquid, threads=1), N, steps, repeats, warmup=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400)
    args = ap.parse_args()
    base = load_character_config()
    default = build_model(base)
    dry = step_cost_us(default, 0.0, args.steps)
    print(f"no liquid: {dry:.2f} us per candidate-step\n")
    print("| element_size [m] | elements | us / candidate-step at 0.5 m | liquid part [us] |")
    print("|---|---|---|---|")
    for size in (0.06, 0.03, 0.015):
        lq = dataclasses.replace(base.liquid, element_size=size)
        m = default if size == base.liquid.element_size else build_model(dataclasses.replace(base, liquid=lq))
        c = step_cost_us(m, 0.5, args.steps)
        print(f"| {size} | {m.elements.shape[0]} | {c:.2f} | {c - dry:.2f} |")
    print("\n| level [m] | us / candidate-step | liquid part [us] |")
    print("|---|---|---|")
    for level in (0.02, 0.1, 0.25, 0.5, 1.0):
        c = step_cost_us(default, level, args.steps)
        print(f"| {level} | {c:.2f} | {c - dry:.2f} |")


if __name__ == "__main__":
    main()
