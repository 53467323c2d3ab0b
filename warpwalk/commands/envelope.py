"""``warpwalk envelope``: a controller's walks over speeds x levels x liquids, as a table, JSON and heat maps."""

from __future__ import annotations

import argparse
import math
import time

from .. import __version__, limits, ranges
from ..envelope import (DEFAULT_DURATION, DEFAULT_WINDOW, OUT_OF_REACH, START_LIQUID, SWITCH_RAMP, Cell, beyond_gait,
                       count_outcomes, matrices, out_of_reach, placement_spent, run_envelope, target_json)  # fmt: skip
from ..errors import UserError
from ..liquid import LiquidPreset, load_liquid
from ..model import load_character
from ..plots import check_png_path
from ..replay import load_params, sim_progress, walk_controller
from ..walk import load_walk_kernels, require_window

# options without a default in argparse (None: unset): the grid spans the envelope target's ranges in the
# seed's drag model, water, sea water (1025:1.08), brine (1200:1.9) and viscosity ratio 4 included: speeds
# [m/s], levels [m], liquids (RHO [kg/m^3]:MU pairs; presets by name walk with the Reynolds model)
ENVELOPE_DEFAULTS = {"speeds": "0.3,0.5,0.7,1.0", "levels": "0,0.25,0.5,0.75,1.0",
                     "liquids": "1000:1,1025:1.08,1200:1.9,920:3,1100:4,1300:2.5", "duration": DEFAULT_DURATION,
                     "window": DEFAULT_WINDOW}  # fmt: skip


def _items(text: str, option: str) -> list[str]:
    """The comma-separated items of ``text``, distinct and not empty; UserError naming ``option``."""
    items = [x.strip() for x in text.split(",")]
    if not text.strip() or "" in items:
        raise UserError(f"{option}: expected a comma-separated list, got {text!r}")
    if len(set(items)) < len(items):
        raise UserError(f"{option}: the list repeats an item: {text!r}")
    return items


def _number(text: str, option: str, positive: bool) -> float:
    """``text`` as a finite number, > 0 if ``positive``, else >= 0; UserError naming ``option``."""
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"{option}: expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise UserError(f"{option}: must be a finite number {'> 0' if positive else '>= 0'}, got {text!r}")
    return v


def parse_numbers(text: str, option: str, positive: bool) -> list[float]:
    """A comma list of distinct finite numbers, each > 0 if ``positive``, else >= 0."""
    values = [_number(x, option, positive) for x in _items(text, option)]
    if len(set(values)) < len(values):
        raise UserError(f"{option}: the list repeats a value: {text!r}")
    return values


def parse_liquids(text: str) -> list[LiquidPreset]:
    """A comma list of liquids: preset names (or TOML files) and RHO:MU pairs (density [kg/m^3],
    viscosity ratio to water's), each >= 0."""
    liquids = []
    for item in _items(text, "--liquids"):
        if ":" in item:
            parts = item.split(":")
            if len(parts) != 2:
                raise UserError(f"--liquids: expected a preset name or RHO:MU, got {item!r}")
            rho, mu = (_number(x, "--liquids", positive=False) for x in parts)
            liquids.append(LiquidPreset(name=f"{rho:g}:{mu:g}", density=rho, viscosity=mu))
        else:
            try:
                liquids.append(load_liquid(item))
            except UserError as e:
                raise UserError(f"--liquids: {e}") from None
    names = [liq.name for liq in liquids]
    if len(set(names)) < len(names):
        raise UserError(f"--liquids: two liquids share a name: {', '.join(names)}")
    return liquids


def run_envelope_command(args) -> tuple[dict, list[Cell]]:
    """Check the options, walk the envelope, write the plot; return the JSON-ready report and the cells."""
    unset = {k: v for k, v in ENVELOPE_DEFAULTS.items() if getattr(args, k) is None}
    args = argparse.Namespace(**{**vars(args), **unset})
    speeds = [ranges.check("--speeds", v, ranges.SPEED) for v in parse_numbers(args.speeds, "--speeds", positive=True)]
    levels = [ranges.check("--levels", h, ranges.LEVEL) for h in parse_numbers(args.levels, "--levels", positive=False)]
    liquids = parse_liquids(args.liquids)
    for liq in liquids:
        ranges.check("--liquids", liq.density, ranges.DENSITY)
        ranges.check("--liquids", liq.viscosity, ranges.VISCOSITY)
    duration = args.duration
    if not (math.isfinite(duration) and duration > 0):
        raise UserError(f"--duration: must be a positive finite number, got {duration:g}")
    if not 0 < args.window <= duration:
        raise UserError(f"--window: must be > 0 and at most --duration ({duration:g} s), got {args.window:g}")
    if args.switch_at is not None and not 0 <= args.switch_at < duration:
        raise UserError(f"--switch-at: must be >= 0 and before the end of the walk ({duration:g} s), "
                        f"got {args.switch_at:g}")  # fmt: skip
    if args.plot:
        check_png_path(args.plot)
    params = load_params(args.params) if args.params else None
    model = load_character()
    walker = walk_controller(model, args.config, params)
    require_window(duration, walker.warmup, "--duration")
    limits.require_walk(len(speeds) * len(levels) * len(liquids), duration, what="the grid")
    load_walk_kernels()  # wall_seconds excludes a first run's compile
    t0 = time.perf_counter()
    with sim_progress(duration, True) as tick:
        cells = run_envelope(model, walker.controller, speeds=speeds, levels=levels, liquids=liquids,
                             duration=duration, window=args.window, switch_at=args.switch_at, on_chunk=tick,
                             **walker.options)  # fmt: skip
    wall = time.perf_counter() - t0
    met, falls = count_outcomes(cells)
    report = {
        "controller": str(walker.source or "default"),
        "params": str(args.params) if args.params else None,
        "duration": duration,
        "window": args.window,
        "switch_at": args.switch_at,
        "switch_ramp_s": SWITCH_RAMP if args.switch_at is not None else None,
        "target": target_json(),
        "cells_meeting_target": met,
        "falls": falls,
        "cells_out_of_reach": len(out_of_reach(cells)),
        "out_of_reach_friction_demand": OUT_OF_REACH,
        "cells_beyond_gait": len(beyond_gait(cells)),
        "cells_placement_spent": len(placement_spent(cells)),
        "cell_count": len(cells),
        "wall_seconds": wall,
        "warpwalk_version": __version__,
        "cells": [c.to_json() for c in cells],
    }
    if args.plot:
        from ..envelope_plot import plot_envelope

        plot_envelope(cells, args.plot, title=_start_text(duration, args.switch_at), window=args.window)
        report["plot"] = str(args.plot)
    return report, cells


def _start_text(duration: float, switch_at: float | None) -> str:
    how = "from standing" if switch_at is None else f"reached from {START_LIQUID.name} by a switch at {switch_at:g} s"
    return f"{duration:g} s walks {how}"


def _entry(c: Cell) -> str:
    """A cell of the table: speed error [%] (slip [mm]), '*' if it misses the target; a fall's time."""
    if c.fell:
        return f"FELL {c.fall_time:.1f} s  "
    if c.failed:
        return "FAILED  "
    return f"{100 * c.speed_error:.2f} ({1000 * c.max_stance_slip_m:.1f}){'  ' if c.meets_target else ' *'}"


def format_envelope(report: dict, cells: list[Cell]) -> str:
    """One matrix per liquid (speeds down, levels across) and the summary line."""
    m = matrices(cells)
    head = (f"{_start_text(report['duration'], report['switch_at'])}, controller {report['controller']}: "
            f"speed error over the last {report['window']:g} s [%] (max stance slip [mm]); "
            "* misses the target; FELL t: fell at t s")  # fmt: skip
    lines = [head]
    width = 15
    for liq in m["liquids"]:
        grid = m["cells"][liq.liquid]
        lines += ["", f"{liq.liquid}: density {liq.density:g} kg/m^3, viscosity ratio {liq.viscosity:g}",
                  "speed \\ level".ljust(12) + "".join(f"{h:g} m  ".rjust(width) for h in m["levels"]).rstrip()]  # fmt: skip
        for i, v in enumerate(m["speeds"]):
            lines.append((f"{v:g} m/s".ljust(12) + "".join(_entry(c).rjust(width) for c in grid[i])).rstrip())
        far = [f"{c.speed:g} m/s at {c.level:g} m ({c.friction_demand:.2f})" for c in out_of_reach(grid.ravel())]
        if far:
            lines.append(f"out of reach (the drag needs more friction than the feet have, demand >= 1): {', '.join(far)}")
        gait = [f"{c.speed:g} m/s at {c.level:g} m ({c.gait_friction_demand:.2f})" for c in beyond_gait(grid.ravel())]
        if gait:
            lines.append("beyond the gait (its drag at the desired speed needs more friction than the feet have, "
                         f"demand >= 1): {', '.join(gait)}")  # fmt: skip
        spent = [f"{c.speed:g} m/s at {c.level:g} m ({c.ipm_offset:+.3f} m)" for c in placement_spent(grid.ravel())]
        if spent:
            lines.append(f"foot placement spent (slow with the IPM offset at its bound): {', '.join(spent)}")
    lines += ["", f"{report['cells_meeting_target']}/{report['cell_count']} cells meet the target, "
              f"{report['falls']} falls, {report['cells_out_of_reach']} out of reach, "
              f"{report['cells_beyond_gait']} more beyond the gait, {report['cells_placement_spent']} more with the "
              "foot placement spent"]  # fmt: skip
    if "plot" in report:
        lines.append(f"wrote {report['plot']}")
    return "\n".join(lines)
