"""A candidate default controller against the targets a change must keep (issue 14's "keep what
holds today" and what sweeps need), in four batches:

- ball hits: three 5 kg balls at 5 m/s, 8 launch times 4.0-4.49 s, on land and in 0.5 m of water,
  30 s walks at 0.5 m/s (tests/test_walking.py): falls, largest stance slip, speed error over 20-30 s;
- walking presets: 30 s at 0.5 m/s in 0.5 m of each preset (tests/test_reynolds_liquid.py): speed error
  over 2-30 s (test bound 2 %);
- water grid: 60 s at 0.3, 0.5, 0.7 m/s x 0-1 m: falls, largest speed error over the last 20 s, slip;
- sweep robustness: the sweeps' objective walks (manual swing, 10 s, 2 s warm-up) of the controller's
  own knots at 0.3 and 0.7 m/s x 0, 0.5, 1 m, and 32 random perturbations of its knots with
  quick.toml's step (0.05 per knot) on land and in 0.5 m at 0.7 m/s (6 s): falls.

    python benchmarks/kept_targets.py [configs/controller/walk.toml] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from ball_slip import FIRSTS, LEVELS, SPEED

from warpwalk import objective
from warpwalk.balls import BallThrows
from warpwalk.combine import GRID_LEVELS, GRID_SPEEDS
from warpwalk.controller import default_controller_path
from warpwalk.controller_arrays import load_controller
from warpwalk.liquid import LiquidSchedule, liquid_presets_dir, load_liquid
from warpwalk.model import load_character
from warpwalk.walk import CommandSchedule, run_walks

PRESETS = tuple(sorted(f.stem for f in liquid_presets_dir().glob("*.toml")))  # every shipped preset
PERTURBATIONS = 32
STEP = 0.05  # quick.toml's sigma0 [rad or m per knot]


def _fell(m) -> np.ndarray:
    return np.asarray(m["fell"], bool) | np.asarray(m["failed"], bool)


def _falls_slip_speed(m) -> dict:
    """Falls, largest stance slip [mm] and largest speed error of the walks that stayed up."""
    up = ~_fell(m)
    return {"falls": int((~up).sum()), "of": len(up), "max_slip_mm": 1000 * float(m["max_stance_slip"].max()),
            "max_speed_error": float(m["speed_error"][up].max()) if up.any() else None}  # fmt: skip


def ball_hits(model, ctrl) -> dict:
    """benchmarks/ball_slip.py's cases (tests/test_walking.py's), 30 s walks, speed over the last 10 s."""
    cases = [(f, h) for h in LEVELS for f in FIRSTS]
    m = run_walks(model, ctrl, duration=30.0, window=10.0, commands=CommandSchedule.make(speed=SPEED),
                  liquid=[LiquidSchedule.make(level=h) for _, h in cases],
                  balls=[BallThrows(count=3, first=f) for f, _ in cases]).metrics  # fmt: skip
    return _falls_slip_speed(m)


def presets(model, ctrl) -> dict:
    liquids = [LiquidSchedule.make(p.drag_model, level=0.5, density=p.density, viscosity=p.viscosity)
               for p in map(load_liquid, PRESETS)]  # fmt: skip
    m = run_walks(model, ctrl, duration=30.0, commands=[CommandSchedule.make(speed=0.5)] * len(PRESETS),
                  liquid=liquids).metrics  # fmt: skip
    return {name: (None if _fell(m)[i] else float(m["speed_error"][i])) for i, name in enumerate(PRESETS)}


def water_grid(model, ctrl) -> dict:
    cells = [(v, h) for v in GRID_SPEEDS for h in GRID_LEVELS]
    m = run_walks(model, ctrl, duration=60.0, window=20.0, commands=[CommandSchedule.make(speed=v) for v, _ in cells],
                  liquid=[LiquidSchedule.make(level=h) for _, h in cells]).metrics  # fmt: skip
    return _falls_slip_speed(m)


def sweep_robustness(path: str) -> dict:
    problem = {"controller": path, "duration": 10.0, "warmup": 2.0}
    space = objective.space(problem, {})
    own = [{"speed": v, "level": h, "weights": [3.0, 6.0, 1.0]} for v in (0.3, 0.7) for h in (0.0, 0.5, 1.0)]
    rows = objective.evaluate(problem, own, np.repeat(space["x0"][None], len(own), 0))
    rng = np.random.default_rng(0)
    x = np.clip(space["x0"] + STEP * rng.standard_normal((PERTURBATIONS, len(space["x0"]))), space["lower"], space["upper"])
    short = dict(problem, duration=6.0)
    perturbed = {}
    for h in (0.0, 0.5):
        res = objective.evaluate(short, [{"speed": 0.7, "level": h, "weights": [3.0, 6.0, 1.0]}] * PERTURBATIONS, x)
        perturbed[f"{h:g} m"] = int(sum(r["fell"] > 0 or r["failed"] > 0 for r in res))
    return {"manual_swing_falls": {f"{c['speed']:g} m/s {c['level']:g} m": bool(r["fell"] or r["failed"]) for c, r in zip(own, rows)},
            "perturbation_falls": perturbed, "perturbations": PERTURBATIONS}  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("controller", nargs="?", default=str(default_controller_path()), help="controller TOML")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    a = p.parse_args()
    model = load_character()
    ctrl = load_controller(model, a.controller)
    out = {"controller": a.controller, "ball_hits": ball_hits(model, ctrl), "presets": presets(model, ctrl),
           "water_grid": water_grid(model, ctrl), "sweeps": sweep_robustness(a.controller)}  # fmt: skip
    if a.json:
        print(json.dumps(out, indent=1))
        return
    b, g, s = out["ball_hits"], out["water_grid"], out["sweeps"]
    pct = lambda e: "fell" if e is None else f"{100 * e:.2f} %"  # noqa: E731
    print(f"{a.controller}")
    print(f"ball hits: {b['falls']} of {b['of']} fall, slip up to {b['max_slip_mm']:.1f} mm, speed error up to {pct(b['max_speed_error'])}")
    print("presets at 0.5 m, 0.5 m/s, 2-30 s: " + ", ".join(f"{k} {pct(v)}" for k, v in out["presets"].items()))
    print(f"water grid 60 s: {g['falls']} of {g['of']} fall, speed error up to {pct(g['max_speed_error'])}, slip up to {g['max_slip_mm']:.1f} mm")
    print(f"manual swing (sweeps' mode), own knots: {sum(s['manual_swing_falls'].values())} of 6 fall; "
          f"{s['perturbations']} knot perturbations of {STEP}: " + ", ".join(f"{v} fall at {k}" for k, v in s["perturbation_falls"].items()))  # fmt: skip


if __name__ == "__main__":
    main()
