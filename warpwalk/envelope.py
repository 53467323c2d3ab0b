"""Where a controller walks: one batch over desired speeds x levels x liquids, one record per cell.

Every cell walks ``duration`` seconds from standing at its desired sagittal speed [m/s] in its
liquid (level [m], density [kg/m^3], viscosity, with the liquid's drag model: the presets' Reynolds
model, the seed's for RHO:MU pairs), or, with ``switch_at``, starts in the seed's water at its
level and changes to its liquid over SWITCH_RAMP seconds from ``switch_at``.
Its speed is measured over the walk's last ``window`` seconds, and ``meets_target`` tells
whether it reaches the envelope target (the TARGET_* constants below).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .controller_arrays import Controller
from .dynamics import liquid_forces_about_com
from .liquid import SEED_LIQUID, LiquidPreset, LiquidSchedule, liquid_arrays
from .model import Model
from .poses import standing_pose
from .walk import CommandSchedule, run_walks

DEFAULT_DURATION = 60.0  # s per walk
DEFAULT_WINDOW = 20.0  # s: the mean speed is measured over the walk's last WINDOW seconds
SWITCH_RAMP = 1.0  # s: in ``switch_at`` mode, water turns into the cell's liquid linearly over this time
START_LIQUID = SEED_LIQUID  # every cell starts in it in ``switch_at`` mode (its viscosity in the cell's model's unit)

# The envelope target, per cell: no fall (and a finite state), the mean speed over the window within
# TARGET_SPEED_ERROR of desired (relative; TARGET_SPEED_ERROR_WATERLIKE where the viscosity ratio is at
# most WATERLIKE_VISCOSITY, and on land, where no liquid drags), the largest stance-foot slide in a step
# below TARGET_SLIP_LIQUID [m] in liquid and TARGET_SLIP_LAND [m] on land (level 0 or density 0).
TARGET_SPEED_ERROR = 0.02
TARGET_SPEED_ERROR_WATERLIKE = 0.01
WATERLIKE_VISCOSITY = 1.1
TARGET_SLIP_LIQUID = 0.01  # m
TARGET_SLIP_LAND = 0.005  # m


@dataclass(frozen=True)
class Cell:
    """One walk of the envelope: its grid point, liquid and measured outcome."""

    speed: float  # desired sagittal speed [m/s]
    level: float  # liquid level above the ground [m]
    liquid: str  # preset name, or "RHO:MU"
    density: float  # [kg/m^3]
    viscosity: float  # ratio to water's (a Reynolds liquid's eta / 1.0e-3 Pa s)
    switch_at: float | None  # time [s] the walk starts to change from water to the liquid; None: from standing in it
    fell: bool
    fall_time: float | None  # [s]; None unless it fell
    failed: bool  # the state went non-finite
    mean_speed: float  # mean sagittal COM speed over the window [m/s]; NaN when nothing was measured
    speed_error: float  # |mean_speed - speed| / speed; NaN when nothing was measured
    max_stance_slip_m: float  # largest slide of a stance foot during one step [m]
    steps: int
    unstable_steps: int  # steps whose velocity-curve variation reached the instability threshold
    torque_demand: float  # mean over the walk after the warm-up of the largest actuator torque asked for / its limit
    friction_demand: float  # friction_demand(): >= 1 is out of reach, the feet cannot carry the drag
    saturated_fraction: float  # fraction of that time some actuator torque asked for exceeds its limit
    friction_use: float  # over the window: the drag against the motion / (mu x the ground's normal force), means
    gait_friction_demand: float  # gait_friction_demand(): >= 1 is beyond the walk's gait at the desired speed
    ipm_offset: float  # the IPM offset Delta at the walk's end [m] (SPEC 6.10: negative steps shorter to speed up)
    ipm_offset_at_bound: bool  # |ipm_offset| within IPM_BOUND_TOLERANCE of the controller's learning.delta_max
    meets_target: bool
    drag_model: str = "seed"  # the liquid's (kernels/liquid.py)

    def to_json(self) -> dict:
        """The cell as a strict-JSON-ready dict: non-finite numbers become None."""
        return {k: None if isinstance(v, float) and not math.isfinite(v) else v
                for k, v in dataclasses.asdict(self).items()}  # fmt: skip


def on_land(level: float, density: float) -> bool:
    """No liquid acts: level 0 [m] or density 0 [kg/m^3]."""
    return level <= 0.0 or density <= 0.0


def meets_target(*, speed_error: float, max_stance_slip_m: float, fell: bool, failed: bool, level: float,
                 density: float, viscosity: float, **_) -> bool:  # fmt: skip
    """Whether one walk reaches the envelope target (module docstring); other keywords of a Cell are ignored."""
    land = on_land(level, density)
    tolerance = TARGET_SPEED_ERROR_WATERLIKE if land or viscosity <= WATERLIKE_VISCOSITY else TARGET_SPEED_ERROR
    slip = TARGET_SLIP_LAND if land else TARGET_SLIP_LIQUID
    return bool(not fell and not failed and speed_error <= tolerance and max_stance_slip_m < slip)


def envelope_grid(speeds, levels, liquids: list[LiquidPreset]) -> list[tuple[float, float, LiquidPreset]]:
    """The cells (speed [m/s], level [m], liquid) in envelope order: by liquid, then speed, then level."""
    return [(float(v), float(h), liq) for liq in liquids for v in speeds for h in levels]


def friction_demand(model: Model, grid) -> np.ndarray:
    """Per cell of ``grid`` (``envelope_grid``): the sagittal drag on the standing pose carried rigidly at the
    cell's speed in its liquid, over the most friction the feet can give, mu (m g - buoyancy) (mu: the
    lowest of the contact points'). An estimate of the mean drag a steady walk must push against (every
    point of a walker advances at the walk's mean speed; swinging adds to the drag, which grows as the
    speed squared): from 1 up, no steady walk at that speed exists whatever the controller, since the
    only horizontal force that can balance the drag is the ground's friction. Infinite where the liquid
    carries the whole weight and there is drag."""
    n = len(grid)
    q = np.tile(standing_pose(model), (n, 1))
    qd = np.zeros((n, model.nv))
    qd[:, 2] = [v for v, _, _ in grid]  # the root's world velocity: forward (+z) at the desired speed
    drag, _, buoyancy, _ = liquid_forces_about_com(model, q, qd, liquid_arrays(envelope_walks(grid)[1]))
    mu = float(model.contact_mu.numpy().min())
    weight = model.total_mass * float(np.linalg.norm(model.config.gravity))
    resist, budget = -drag[..., 2].sum(1), mu * np.maximum(weight - buoyancy[..., 1].sum(1), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(budget > 0, resist / budget, np.where(resist > 0, np.inf, 0.0))


OUT_OF_REACH = 1.0  # friction_demand from which a cell cannot be walked at steady state
IPM_BOUND_TOLERANCE = 1e-3  # m: an IPM offset this close to its bound is at it (its foot-placement lever spent)


def friction_use(mean_drag_force: float, mean_ground_force: float, mu: float) -> float:
    """The share of the feet's friction a walk spends on the liquid: its mean drag against the motion
    (minus the forward component [N]) over mu times its mean ground normal force [N]. In a steady
    walk the ground's mean horizontal force balances the mean drag, and it can be at most mu times
    the mean normal force, so a walk needs less than 1. 0 without drag, infinite with drag and no ground,
    NaN where nothing was measured."""
    if math.isnan(mean_drag_force) or math.isnan(mean_ground_force):
        return math.nan
    resist = max(-mean_drag_force, 0.0)
    if mean_ground_force > 0:
        return resist / (mu * mean_ground_force)
    return math.inf if resist > 0 else 0.0


def gait_friction_demand(use: float, speed: float, mean_speed: float) -> float:
    """``friction_use`` of a walk's gait run at the desired ``speed`` instead of its ``mean_speed`` [m/s]:
    the same motion time-scaled by speed / mean_speed, whose drag (seed's model, proportional to the
    squared speed of every element) grows by that ratio squared while its normal force stays (with
    Reynolds drag C_d(Re) falls as the speed grows, so there it is an upper estimate). From 1 up, no
    walk with that gait reaches the speed; a gait with less drag might (friction_demand is the bound
    for any gait). NaN where nothing was measured; the use itself where the walk is at speed or faster."""
    if not math.isfinite(use) or not math.isfinite(mean_speed):
        return math.nan
    if use == 0.0:
        return 0.0
    if mean_speed <= 0.0:
        return math.inf
    return use * max(speed / mean_speed, 1.0) ** 2


def envelope_walks(grid, switch_at: float | None = None) -> tuple[list[CommandSchedule], list[LiquidSchedule]]:
    """The commands and liquid schedules of the cells of ``grid`` (``envelope_grid``), one each."""
    start = START_LIQUID

    def over_time(first: float, then: float):
        return then if switch_at is None else ((switch_at, first), (switch_at + SWITCH_RAMP, then))

    commands = [CommandSchedule.make(speed=v) for v, _, _ in grid]
    liquids = [LiquidSchedule.make(liq.drag_model, level=h, density=over_time(start.density, liq.density),
                                   viscosity=over_time(start.viscosity_in(liq.drag_model), liq.viscosity),
                                   drag_coefficient=over_time(start.drag_coefficient, liq.drag_coefficient))
               for _, h, liq in grid]  # fmt: skip
    return commands, liquids


def run_envelope(model: Model, controller: Controller, *, speeds, levels, liquids: list[LiquidPreset],
                 duration: float = DEFAULT_DURATION, window: float = DEFAULT_WINDOW, switch_at: float | None = None,
                 **walk_options) -> list[Cell]:  # fmt: skip
    """Walk every cell of speeds x levels x liquids in one ``run_walks`` batch; one Cell per walk, in
    ``envelope_grid`` order. ``walk_options``: further ``run_walks`` keywords (knot_values and params,
    one row for every cell or one per cell; warmup, manual_swing, threads, on_chunk)."""
    grid = envelope_grid(speeds, levels, liquids)
    commands, schedules = envelope_walks(grid, switch_at)
    res = run_walks(model, controller, duration=duration, window=window, commands=commands, liquid=schedules,
                    **walk_options)  # fmt: skip
    m = res.metrics
    friction = friction_demand(model, grid)
    mu = float(model.contact_mu.numpy().min())
    bound = controller.config.learning.delta_max
    cells = []
    for i, (v, h, liq) in enumerate(grid):
        use = friction_use(float(m["mean_drag_force"][i]), float(m["mean_ground_force"][i]), mu)
        measured = dict(
            speed=v, level=h, liquid=liq.name, density=float(liq.density), viscosity=float(liq.viscosity_in("seed")),
            switch_at=switch_at, fell=bool(m["fell"][i]), fall_time=float(m["fall_time"][i]) if m["fell"][i] else None,
            failed=bool(m["failed"][i]), mean_speed=float(m["mean_speed"][i]), speed_error=float(m["speed_error"][i]),
            max_stance_slip_m=float(m["max_stance_slip"][i]), steps=int(m["steps"][i]),
            unstable_steps=int(m["unstable_steps"][i]), torque_demand=float(m["mean_torque_demand"][i]),
            saturated_fraction=float(m["saturated_fraction"][i]), friction_demand=float(friction[i]),
            friction_use=use, gait_friction_demand=gait_friction_demand(use, v, float(m["mean_speed"][i])),
            ipm_offset=float(m["delta"][i]), ipm_offset_at_bound=bool(abs(m["delta"][i]) >= bound - IPM_BOUND_TOLERANCE),
            drag_model=liq.drag_model,
        )  # fmt: skip
        cells.append(Cell(**measured, meets_target=meets_target(**measured)))
    return cells


def count_outcomes(cells: list[Cell]) -> tuple[int, int]:
    """(cells meeting the target, cells that fell)."""
    return sum(c.meets_target for c in cells), sum(c.fell for c in cells)


def out_of_reach(cells: list[Cell]) -> list[Cell]:
    """The cells whose friction demand says no controller can walk them (``friction_demand``)."""
    return [c for c in cells if c.friction_demand >= OUT_OF_REACH]


def placement_spent(cells: list[Cell]) -> list[Cell]:
    """The cells of ``cells`` that miss the target without falling, are neither out of reach nor beyond the gait,
    and end with the IPM offset at its bound: the foot placement's speed lever is spent there."""
    return [c for c in cells if not (c.meets_target or c.fell or c.failed) and c.friction_demand < OUT_OF_REACH
            and not is_beyond_gait(c) and c.ipm_offset_at_bound]  # fmt: skip


def is_beyond_gait(c: Cell) -> bool:
    """The cell misses the target, is not out of reach, and its walk's gait could not carry its drag at
    the desired speed (``gait_friction_demand`` >= OUT_OF_REACH): a gait with less drag is needed."""
    return not c.meets_target and c.friction_demand < OUT_OF_REACH and c.gait_friction_demand >= OUT_OF_REACH


def beyond_gait(cells: list[Cell]) -> list[Cell]:
    """The cells of ``cells`` that are beyond their walk's gait (``is_beyond_gait``)."""
    return [c for c in cells if is_beyond_gait(c)]


def target_json() -> dict:
    """The target thresholds, for a JSON report."""
    return {"speed_error": TARGET_SPEED_ERROR, "speed_error_waterlike": TARGET_SPEED_ERROR_WATERLIKE,
            "waterlike_viscosity": WATERLIKE_VISCOSITY, "slip_liquid_m": TARGET_SLIP_LIQUID,
            "slip_land_m": TARGET_SLIP_LAND}  # fmt: skip


def matrices(cells: list[Cell]) -> dict:
    """The cells per liquid as (speeds x levels) matrices, for tables and plots: ``liquids`` (one Cell of
    each liquid, in grid order), ``speeds`` [m/s], ``levels`` [m] (grid order) and, per liquid
    name, ``cells``: an object array (S, L) of the Cells."""
    speeds = list(dict.fromkeys(c.speed for c in cells))
    levels = list(dict.fromkeys(c.level for c in cells))
    liquids = list({c.liquid: c for c in cells}.values())  # one cell per liquid, in grid order
    grid = {}
    for c in cells:
        grid.setdefault(c.liquid, np.empty((len(speeds), len(levels)), dtype=object))[
            speeds.index(c.speed), levels.index(c.level)] = c  # fmt: skip
    return {"liquids": liquids, "speeds": np.array(speeds), "levels": np.array(levels), "cells": grid}
