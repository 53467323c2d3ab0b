"""Instability threshold: the seed's fixed 0.4 against warpwalk's threshold, high until the curves converge.

Runs the acceptance walks of tests/test_walking.py (60 s, 3 speeds x 5 water levels, and the
liquid-change walks) with both rules in one batch each, and prints a Markdown table: falls,
unstable steps after the warm-up and the speed error over the last 20 s.

    python benchmarks/threshold.py [--duration 60]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools

import numpy as np

from warpwalk.controller import load_controller_config
from warpwalk.controller_arrays import build_controller
from warpwalk.liquid import LiquidSchedule, load_liquid
from warpwalk.model import load_character
from warpwalk.walk import CommandSchedule, run_walks

GRID = list(itertools.product((0.3, 0.5, 0.7), (0.0, 0.25, 0.5, 0.75, 1.0)))
BRINE = load_liquid("brine")


def scenarios():
    """(name, commands, liquid) of every walk."""
    out = [(f"V {v} h {h}", CommandSchedule.make(speed=v), LiquidSchedule.make(level=h)) for v, h in GRID]
    out.append(("level ramp 0->1 m", CommandSchedule.make(speed=0.5), LiquidSchedule.make(level=((5, 0.0), (35, 1.0)))))
    out.append(("water->brine", CommandSchedule.make(speed=0.5), LiquidSchedule.make(
        level=0.5, density=((15, 1000.0), (16, BRINE.density)), viscosity=((15, 1.0), (16, BRINE.viscosity_in("seed"))))))
    out.append(("speed 0.3->0.7", CommandSchedule.make(speed=((15, 0.3), (16, 0.7))), LiquidSchedule.make(level=0.5)))
    return out  # fmt: skip


def run(rule: str, duration: float) -> dict:
    cfg = load_controller_config()
    if rule == "fixed":
        cfg = dataclasses.replace(cfg, learning=dataclasses.replace(cfg.learning, threshold_start=cfg.learning.threshold))
    model = load_character()
    ctrl = build_controller(model, cfg)
    names, cmds, liq = zip(*scenarios())
    res = run_walks(model, ctrl, duration=duration, commands=list(cmds), liquid=list(liq), window=20.0)
    return {k: v for k, v in res.metrics.items() if np.ndim(v) == 1} | {"names": names}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0)
    a = p.parse_args()
    rules = {"fixed": "seed: fixed 0.4",
             "start_high": "warpwalk: 0.8 until 5 stable steps in a row, then 0.4; back to 0.8 after every unstable step"}
    results = {r: run(r, a.duration) for r in rules}
    print("| walk | " + " | ".join(f"{d}: fell / unstable / speed err %" for d in rules.values()) + " |")
    print("|---|" + "---|" * len(rules))
    names = results["fixed"]["names"]
    for i, n in enumerate(names):
        cells = [f"{'FELL' if m['fell'][i] else 'ok'} / {m['unstable_steps'][i]} / {100 * m['speed_error'][i]:.2f}"
                 for m in results.values()]  # fmt: skip
        print(f"| {n} | " + " | ".join(cells) + " |")
    for r, m in results.items():
        print(f"{rules[r]}: {int(m['fell'].sum())} falls, {int(m['unstable_steps'].sum())} unstable steps, "
              f"{int((m['speed_error'] < 0.01).sum())}/{len(names)} within 1 %")  # fmt: skip


if __name__ == "__main__":
    main()
