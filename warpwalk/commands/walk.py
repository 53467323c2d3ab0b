"""``warpwalk walk``: one walk from command-line options, its metrics, USD and plot."""

from __future__ import annotations

import argparse
import math
import time

from .. import limits, ranges
from ..balls import BallThrows
from ..errors import UserError
from ..files import output_group
from ..liquid import SEED_LIQUID, LiquidSchedule, check_drag_model, load_liquid, viscosity_in
from ..model import load_character
from ..plots import check_png_path, plot_walk
from ..replay import ParamsFile, load_params, sim_progress, walk_controller
from ..schedule import parse_schedule
from ..summary import CONVERGED_WINDOW, usd_metadata, walk_summary
from ..usd_export import check_usd_path, export_usd
from ..walk import CommandSchedule, load_walk_kernels, require_frame_rate, require_window, run_walks
from .options import options_named

# options without a default in argparse (None: unset), filled in by with_defaults: [m/s], [m], [s]
# (no --liquid: the seed's water, SEED_LIQUID)
WALK_DEFAULTS = {"speed": "0.7", "level": "0", "duration": "20"}
BALL_OPTIONS = {"count": "--balls", "mass": "--ball-mass", "speed": "--ball-speed"}  # of BallThrows' fields


def _number(text: str, name: str, positive: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"--{name}: expected a number, got {text!r}") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise UserError(f"--{name}: must be a {'positive ' if positive else ''}finite number, got {text!r}")
    return v


def walk_inputs(args):
    """Commands, liquid and balls of a walk from its options (UserError on bad input, or on values
    outside their physical ranges, ``warpwalk.ranges``)."""
    commands = CommandSchedule.make(
        speed=parse_schedule(args.speed, "--speed", signed=True),
        coronal_speed=parse_schedule(args.coronal_speed, "--coronal-speed", signed=True),
        step_width=parse_schedule(args.step_width, "--step-width"),
        heading=parse_schedule(args.heading, "--heading", signed=True),
    )
    ranges.check_speed_schedule("--speed", commands.speed)
    ranges.check_knots("--coronal-speed", commands.coronal_speed, ranges.CORONAL_SPEED)
    ranges.check_knots("--step-width", commands.step_width, ranges.STEP_WIDTH)
    preset = load_liquid(args.liquid) if args.liquid else SEED_LIQUID
    drag_model = check_drag_model(args.drag_model, "--drag-model") if args.drag_model else preset.drag_model
    liquid = LiquidSchedule.make(
        drag_model,
        level=parse_schedule(args.level, "--level"),
        density=parse_schedule(args.density, "--density") if args.density else preset.density,
        viscosity=parse_schedule(args.viscosity, "--viscosity") if args.viscosity else preset.viscosity_in(drag_model),
        drag_coefficient=preset.drag_coefficient,
    )
    ranges.check_knots("--level", liquid.level, ranges.LEVEL)
    ranges.check_knots("--density", liquid.density, ranges.DENSITY)
    ranges.check_knots("--viscosity", [(t, viscosity_in(v, drag_model, "seed")) for t, v in liquid.viscosity],
                       ranges.VISCOSITY)  # its range is a ratio to water's  # fmt: skip
    with options_named(BALL_OPTIONS):
        balls = BallThrows(
            count=args.balls,
            mass=ranges.check("--ball-mass", _number(args.ball_mass, "ball-mass", positive=True), ranges.BALL_MASS),
            speed=ranges.check("--ball-speed", _number(args.ball_speed, "ball-speed", positive=True),
                               ranges.BALL_SPEED),  # fmt: skip
        )
    return commands, liquid, balls


def with_defaults(args, params: ParamsFile | None) -> argparse.Namespace:
    """``args`` with the options left unset (None) filled in: from the parameter file's cell (speed,
    level) and replay settings (duration; density and viscosity unless --liquid is given), if it has
    them, else from WALK_DEFAULTS."""
    cell, replay = (params.cell, params.replay) if params else ({}, {})
    liquid = {} if args.liquid is not None else {k: replay.get(k) for k in ("density", "viscosity")}
    given = {"speed": cell.get("speed"), "level": cell.get("level"), "duration": replay.get("duration"), **liquid}
    filled = {k: repr(float(v)) for k, v in given.items() if v is not None and getattr(args, k) is None}
    defaults = {k: v for k, v in WALK_DEFAULTS.items() if getattr(args, k) is None}
    return argparse.Namespace(**{**vars(args), **defaults, **filled})


def run_walk_command(args) -> dict:
    """Run the walk described by ``args``; write the USD / plot; return the JSON-ready summary.

    With ``--params``, the file's replay settings (controller unless --config, warm-up, manual swing)
    apply, and its cell and liquid unless given (``with_defaults``): a best file walks as in the sweep."""
    params = load_params(args.params) if args.params else None
    args = with_defaults(args, params)
    duration = _number(args.duration, "duration", positive=True)
    if args.window is not None and not 0 < args.window <= duration:
        raise UserError(f"--window: must be > 0 and at most --duration ({duration:g} s), got {args.window:g}")
    if args.usd:
        check_usd_path(args.usd, args.usd_shapes)
    if args.plot:
        check_png_path(args.plot)
    model = load_character(args.character)
    require_frame_rate(args.fps, model.timestep, "--fps")
    limits.require_walk(1, duration, args.fps if (args.usd or args.plot) else None, max(args.balls, 0), "--duration")
    walker = walk_controller(model, args.config, params)
    controller = walker.controller
    commands, liquid, balls = walk_inputs(args)
    if balls.count > balls.thrown_within(duration):  # the others would only cost time, never fly
        raise UserError(f"--balls: a walk of {duration:g} s throws at most {balls.thrown_within(duration)} (the first at "
                        f"{balls.first:g} s, then one every {balls.interval:g} s), got {balls.count}")  # fmt: skip
    require_window(duration, walker.warmup, "--duration")
    fps = args.fps if (args.usd or args.plot) else None
    load_walk_kernels()  # wall_seconds and the real-time factor exclude a first run's compile
    t0 = time.perf_counter()
    with sim_progress(duration, True) as tick:
        res = run_walks(
            model, controller, duration=duration, commands=commands, liquid=liquid, balls=balls, fps=fps,
            window=args.window, on_chunk=tick, **walker.options,
        )  # fmt: skip
    wall = time.perf_counter() - t0
    summary = walk_summary(res, liquid, balls, duration, wall)
    with output_group():  # the USD and the plot appear together, or neither
        if args.usd:
            rec = res.recordings[0]
            rec.metadata = usd_metadata(summary, walker.source, params)
            export_usd(model, rec, args.usd, shapes=args.usd_shapes)
            summary["usd"] = str(args.usd)
        if args.plot:
            plot_walk(model, res, args.plot, delta_max=controller.config.learning.delta_max)
            summary["plot"] = str(args.plot)
    return summary


def _finite(value) -> bool:
    """A measured number: not None (strict JSON's null) and finite."""
    return value is not None and math.isfinite(value)


def _measured(value, fmt: str) -> str:
    """``value`` formatted, or "not measured" (a walk that ended within its warm-up)."""
    return f"{value:{fmt}}" if _finite(value) else "not measured"


def format_summary(s: dict) -> str:
    """Human-readable lines of a walk summary."""
    state = f"FELL at {s['fall_time']:.2f} s" if s["fell"] else ("FAILED (non-finite)" if s["failed"] else "walked")
    end = (f"{100 * s['end_speed_error']:.2f} % over the last {s['end_window_s']:.1f} s" if s["end_window_s"] else
           f"nothing measured in the last {CONVERGED_WINDOW:g} s (the walk had stopped)")  # fmt: skip
    return "\n".join([
        f"{state}: {s['sim_seconds']:.1f} s simulated in {s['wall_seconds']:.2f} s ({s['realtime_factor']:.0f}x real time, "
        f"warp-lang {s['warp_version']})",
        (f"speed {s['mean_speed']:.3f} m/s (desired {s['desired_speed']:.3f}): error {100 * s['speed_error']:.2f} % "
         f"over the last {s['speed_window_s']:.1f} s, {end}" if _finite(s["mean_speed"]) else
         "speed: nothing measured (the walk ended within the controller's warm-up)")
        + f" ({'converged' if s['converged'] else 'not converged'}); {s['steps']} steps, {s['unstable_steps']} unstable",
        f"largest stance-foot slide in a step: {1000 * s['max_stance_slip_m']:.1f} mm; IPM offset {s['delta']:+.3f} m",
        f"energy {_measured(s['energy'], '.0f')} N m s, drag torques {_measured(s['drag'], '.1f')} N m s; "
        f"liquid level {s['level']:.2f} m",
    ] + ([f"wrote {s['usd']}"] if "usd" in s else []) + ([f"wrote {s['plot']}"] if "plot" in s else []))  # fmt: skip
