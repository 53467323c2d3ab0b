"""``warpwalk walk``: one walk from command-line options, its metrics, USD and plot."""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .balls import BallThrows
from .controller import load_controller
from .errors import UserError
from .liquid import LiquidSchedule, load_liquid
from .model import load_character
from .schedule import parse_schedule
from .walk import CommandSchedule, run_walks

CONVERGED = 0.01  # relative speed error over the last seconds for "converged"
CONVERGED_WINDOW = 5.0  # s


def load_params(path: str | Path) -> tuple[list[str], np.ndarray, dict]:
    """Names, values and the rest of a parameter file (a sweep's best/<run>.json)."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
        names, values = list(d["names"]), np.asarray(d["values"], dtype=np.float64)
    except FileNotFoundError:
        raise UserError(f"{p}: no such file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise UserError(f"{p}: not a parameter file (needs 'names' and 'values'): {e}") from None
    if values.shape != (len(names),) or not np.isfinite(values).all():
        raise UserError(f"{p}: 'values' must be {len(names)} finite numbers")
    return names, values, d


def _number(text: str, name: str, positive: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"--{name}: expected a number, got {text!r}") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise UserError(f"--{name}: must be a {'positive ' if positive else ''}finite number, got {text!r}")
    return v


def walk_inputs(args):
    """Commands, liquid and balls of a walk from its options (UserError on bad input)."""
    commands = CommandSchedule.make(
        speed=parse_schedule(args.speed, "speed", signed=True),
        coronal_speed=parse_schedule(args.coronal_speed, "coronal-speed", signed=True),
        step_width=parse_schedule(args.step_width, "step-width"),
        heading=parse_schedule(args.heading, "heading", signed=True),
    )
    preset = load_liquid(args.liquid)
    liquid = LiquidSchedule.make(
        level=parse_schedule(args.level, "level"),
        density=parse_schedule(args.density, "density") if args.density else preset.density,
        viscosity=parse_schedule(args.viscosity, "viscosity") if args.viscosity else preset.viscosity,
        drag_coefficient=preset.drag_coefficient,
    )
    balls = BallThrows(
        count=args.balls,
        mass=_number(args.ball_mass, "ball-mass", positive=True),
        speed=_number(args.ball_speed, "ball-speed", positive=True),
    )
    return commands, liquid, balls


@contextlib.contextmanager
def _progress(duration: float, enabled: bool):
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=round(duration, 2), unit="sim s", file=sys.stderr, leave=False, dynamic_ncols=True) as bar:

        def update(t):
            bar.update(round(t, 2) - bar.n)

        yield update


def run_walk_command(args) -> dict:
    """Run the walk described by ``args``; write the USD / plot; return the JSON-ready summary."""
    duration = _number(args.duration, "duration", positive=True)
    if args.fps <= 0:
        raise UserError(f"--fps: must be > 0, got {args.fps}")
    model = load_character(args.character)
    controller = load_controller(model, args.config)
    commands, liquid, balls = walk_inputs(args)
    knots = params = None
    if args.params:
        names, values, _ = load_params(args.params)
        knots, params = controller.decode(names, values)
    if args.usd:
        from .usd_export import check_usd_path

        check_usd_path(args.usd)
    fps = args.fps if (args.usd or args.plot) else None
    t0 = time.perf_counter()
    with _progress(duration, sys.stderr.isatty() and duration >= 5.0) as tick:
        res = run_walks(
            model, controller, duration=duration, commands=commands, liquid=liquid, balls=balls,
            knot_values=knots, params=params, fps=fps, window=args.window, on_chunk=tick,
        )  # fmt: skip
    wall = time.perf_counter() - t0
    summary = walk_summary(res, commands, liquid, balls, duration, wall)
    if args.usd:
        from .usd_export import export_usd

        rec = res.recordings[0]
        meta = {**summary, "controller": str(args.config or "default"), "params_file": str(args.params or "")}
        rec.metadata = {k: v for k, v in meta.items() if v is not None}
        if args.params:
            rec.metadata["parameter_names"], rec.metadata["parameter_values"] = names, [float(v) for v in values]
        export_usd(model, rec, args.usd, shapes=args.usd_shapes)
        summary["usd"] = str(args.usd)
    if args.plot:
        from .plots import plot_walk

        plot_walk(model, res, args.plot)
        summary["plot"] = str(args.plot)
    return summary


def walk_summary(res, commands, liquid, balls, duration: float, wall: float) -> dict:
    """The documented JSON object of one walk (candidate 0)."""
    m = {k: v[0] for k, v in res.metrics.items() if np.ndim(v) == 1}
    s = res.series
    t = s["time"]
    k0 = int(np.searchsorted(t, t[-1] - CONVERGED_WINDOW - 1e-9))
    span = max(s["window_time"][-1, 0] - s["window_time"][k0, 0], 1e-12)
    end_speed = (s["distance"][-1, 0] - s["distance"][k0, 0]) / span
    end_desired = (s["desired_distance"][-1, 0] - s["desired_distance"][k0, 0]) / span
    end_error = abs(end_speed - end_desired) / max(abs(end_desired), 1e-9)
    sim = float(m["sim_seconds"])
    return {
        "fell": bool(m["fell"]),
        "failed": bool(m["failed"]),
        "fall_time": float(m["fall_time"]) if m["fell"] else None,
        "mean_speed": float(m["mean_speed"]),
        "desired_speed": float(m["desired_speed"]),
        "speed_error": float(m["speed_error"]),
        "mean_coronal_speed": float(m["mean_coronal_speed"]),
        "converged": bool(end_error <= CONVERGED and not m["fell"] and span > 0.5 * CONVERGED_WINDOW),
        "steps": int(m["steps"]),
        "unstable_steps": int(m["unstable_steps"]),
        "max_stance_slip_m": float(m["max_stance_slip"]),
        "delta": float(m["delta"]),
        "energy": float(m["energy"]),
        "drag": float(m["drag"]),
        "accel": float(m["accel"]),
        "level": float(liquid.at(0.0)[0]),
        "density": float(liquid.at(0.0)[1]),
        "viscosity": float(liquid.at(0.0)[2]),
        "liquid_changes": liquid.changes(),
        "balls": balls.count,
        "duration": duration,
        "sim_seconds": sim,
        "wall_seconds": wall,
        "realtime_factor": sim / wall if wall > 0 else math.inf,
        "warpwalk_version": __version__,
    }


def format_summary(s: dict) -> str:
    """Human-readable lines of a walk summary."""
    state = f"FELL at {s['fall_time']:.2f} s" if s["fell"] else ("FAILED (non-finite)" if s["failed"] else "walked")
    return "\n".join([
        f"{state}: {s['sim_seconds']:.1f} s simulated in {s['wall_seconds']:.2f} s ({s['realtime_factor']:.0f}x real time)",
        f"speed {s['mean_speed']:.3f} m/s (desired {s['desired_speed']:.3f}, error {100 * s['speed_error']:.2f} %, "
        f"converged: {'yes' if s['converged'] else 'no'}); {s['steps']} steps, {s['unstable_steps']} unstable",
        f"largest stance-foot slide in a step: {1000 * s['max_stance_slip_m']:.1f} mm; IPM offset {s['delta']:+.3f} m",
        f"energy {s['energy']:.0f} N m s, drag torques {s['drag']:.1f} N m s; liquid level {s['level']:.2f} m",
    ] + ([f"wrote {s['usd']}"] if "usd" in s else []) + ([f"wrote {s['plot']}"] if "plot" in s else []))  # fmt: skip
