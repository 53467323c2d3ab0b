"""Robustness tuning of the default controller: a sweep objective (configs/sweeps/tune_default.toml).

This is how the constants of configs/controller/walk.toml were chosen: CMA-ES
over a subset of the controller's scalars and trajectory knots, each
candidate walking the scenarios of ``problem["scenarios"]`` ([speed m/s,
level m] in water, or [speed m/s, level m, density kg/m^3, viscosity ratio],
from a standing start). Minimized, summed over scenarios:

    100 * fell * (1 + time left / duration)      # falling, and falling early (a failed, non-finite walk: 200)
    + min(speed error / 1 %, cap)                # mean speed over the last ``window`` s (cap: the
                                                 # problem's ``speed_error_cap``, default 20)
    + min(max(0, slip - 3 mm) / 1 mm, 20)        # largest stance-foot slide in a step
    + min(unstable steps, 20)
    + 2 |Delta| / 0.09                           # prefer an unsaturated IPM offset

Run with ``warpwalk optimize --sweep configs/sweeps/tune_default.toml --out DIR``;
copy the best values into the controller file.

``problem["manual_swing_scenarios"]`` (optional, the same form): walks in the sweeps' swing mode
(``manual_swing``, 10 s from a 2 s warm-up, as objective.py walks them), which add only the fall
term: a default that sweeps start from must not fall in their mode.

``problem["value_set"] = "deep_liquid"`` tunes the deep-liquid set instead of the base values:
the vector is the set's values (the base's where the set is silent, plus the arms' curves it
drives), walked with the set's weight at 1 (every scenario at or above its full-weight level);
copy the values that differ from the base into ``[deep_liquid]``. ``"deep_heavy_liquid"`` tunes the
deep-heavy set the same way: the heavy and deep-heavy sets folded (the deep set's offsets still act), every
scenario at or above the deep-heavy set's full-weight level, at most its full-weight speed, in a liquid at
the heavy set's full weight (its drag factor at least the set's upper bound); the vector is then the
``[deep_heavy_liquid]`` table's values (``set_values``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import warp as wp

from . import ranges
from .controller import PARAM_NAMES
from .errors import UserError
from .liquid import LiquidSchedule, seed_drag_factor
from .objective import check_problem_keys, problem_controller
from .walk import CommandSchedule, run_walks

# the [problem] keys read here
PROBLEM_KEYS = ("controller", "duration", "window", "scenarios", "speed_error_cap", "manual_swing_scenarios", "value_set")
# (parameter, lower, upper)
TUNED_PARAMS = (
    ("step_time", 0.45, 0.75),
    ("ipm.sagittal_factor", 0.8, 1.6),
    ("ipm.coronal_factor", 0.7, 1.8),
    ("ipm.speed_shortening", 10.0, 80.0),
    ("virtual_force.sagittal_gain", 5.0, 60.0),
    ("virtual_force.coronal_position_gain", 5.0, 40.0),
    ("virtual_force.coronal_velocity_gain", 2.0, 20.0),
    ("virtual_force.max_sagittal", 30.0, 200.0),
    ("virtual_force.max_coronal", 30.0, 200.0),
    ("virtual_force.max_ankle_torque", 5.0, 60.0),
    ("stance_hip.max_twist", 10.0, 80.0),
    ("stance_hip.damping", 0.0, 60.0),
    ("learning.delta_kp", 0.0, 0.2),
    ("learning.delta_kd", 0.0, 0.1),
    ("liquid.drag_compensation", 0.0, 1.5),
    ("liquid.drag_feedforward", 0.0, 1.0),
    ("liquid.narrowing_drag", 0.0, 0.3),
    ("liquid.pelvis_drag_pitch", -1.0, 2.0),  # negative: the pelvis pitched forward by the drag (the deep-heavy set)
)
# (curve, lower, upper) for every knot value of the curve
TUNED_CURVES = (
    ("root.x", -0.2, 0.3),
    ("pelvis_torso.x", -0.2, 0.4),
    ("STANCE_Knee.x", -0.05, 0.7),
    ("SWING_Ankle.x", -1.0, 1.6),
    ("STANCE_Ankle.x", -0.5, 0.5),
    ("swing.height", 0.055, 0.3),
)
DEEP_CURVES = (("STANCE_Elbow.y", -0.5, 2.6), ("SWING_Elbow.y", -2.6, 0.5))  # the deep set's arms, besides TUNED_CURVES
MANUAL_SWING_WALK = (10.0, 2.0)  # duration, warm-up [s] of the manual-swing scenarios (objective.py's walks)


def _layout(ctrl, curves=TUNED_CURVES):
    """Names, defaults and bounds of the tuned vector."""
    names, x0, lo, hi = [], [], [], []
    for name, a, b in TUNED_PARAMS:
        names.append(name), x0.append(ctrl.params[PARAM_NAMES.index(name)]), lo.append(a), hi.append(b)
    for curve, a, b in curves:
        c = ctrl.curve_names.index(curve)
        for j in range(ctrl.knot_count[c]):
            names.append(f"{curve}[{j}]"), x0.append(ctrl.knot_value[c, j]), lo.append(a), hi.append(b)
    return names, np.clip(np.array(x0), lo, hi), np.array(lo), np.array(hi)


VALUE_SETS = ("deep_liquid", "deep_heavy_liquid")  # the sets problem["value_set"] may tune


def fold_value_sets(ctrl, value_set: str = "deep_liquid"):
    """``ctrl`` with the sets that act at ``value_set``'s full weight folded into the base values, their offsets
    zeroed: "deep_liquid" folds the deep-liquid set; "deep_heavy_liquid" the heavy- and deep-heavy-liquid sets.
    Walks where those sets' weights are 1 are the same (to rounding) and per-candidate values are the sets'
    values; a set not folded acts as before, by its weight (the deep-heavy set under "deep_liquid", the deep
    set under "deep_heavy_liquid")."""
    a = ctrl.arrays
    keys = ("deep",) if value_set == "deep_liquid" else ("heavy", "deep_heavy")
    knots = ctrl.knot_value + sum(getattr(a, f"{k}_knot_value").numpy()[0] for k in keys)
    params = ctrl.params + sum(getattr(a, f"{k}_params").numpy() for k in keys)
    arrays = ctrl.candidates()
    for k in keys:  # offsets zeroed, weights kept for the sets left on
        setattr(arrays, f"{k}_params", wp.zeros_like(getattr(a, f"{k}_params")))
        setattr(arrays, f"{k}_knot_value", wp.zeros_like(getattr(a, f"{k}_knot_value")))
    return dataclasses.replace(ctrl, arrays=arrays, knot_value=knots, params=params)


def tuned_controller(problem: dict):
    """(model, controller, curves) that ``problem`` tunes: the file's controller, or (``value_set``) its sets
    folded (fold_value_sets)."""
    check_problem_keys(problem, PROBLEM_KEYS)
    speed_error_cap(problem)
    if not _scenarios(problem):
        raise UserError("problem.scenarios: needs at least one [speed, level] row")
    _scenarios(problem, "manual_swing_scenarios")
    for key in ("duration", "window"):
        v = problem.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < float("inf"):
            raise UserError(f"problem.{key}: must be a positive number of seconds, got {v!r}")
    if problem["window"] > problem["duration"]:
        raise UserError(f"problem.window: must be at most problem.duration ({problem['duration']:g} s), got {problem['window']:g}")
    model, ctrl = problem_controller(problem)
    value_set = problem.get("value_set")
    if value_set is None:
        return model, ctrl, TUNED_CURVES
    if value_set not in VALUE_SETS:
        raise UserError(f"problem.value_set: must be one of {', '.join(map(repr, VALUE_SETS))}, got {value_set!r}")
    a = ctrl.arrays
    deep_heavy = value_set == "deep_heavy_liquid"
    low, full = (a.deep_heavy_level_low, a.deep_heavy_level_high) if deep_heavy else (a.deep_level_low, a.deep_level_high)
    if full <= low:
        raise UserError(f"problem.value_set: the controller has no [{value_set}] set")
    for key in ("scenarios", "manual_swing_scenarios"):
        rows = _scenarios(problem, key)
        shallow = [s for s in rows if s[1] < full]
        if shallow:
            raise UserError(f"problem.{key}: with value_set, every level must be at least {full:g} m "
                            f"(the folded sets' full weight), got {shallow[0][1]:g}")  # fmt: skip
        if not deep_heavy:
            continue
        fast = [s for s in rows if s[0] > a.deep_heavy_speed_low]
        if fast:
            raise UserError(f"problem.{key}: with value_set {value_set!r}, every speed must be at most "
                            f"{a.deep_heavy_speed_low:g} m/s (the set's full weight), got {fast[0][0]:g}")  # fmt: skip
        light = [s for s in rows if seed_drag_factor(s[2], s[3]) < a.heavy_factor_high]
        if light:
            raise UserError(f"problem.{key}: with value_set {value_set!r}, every liquid's drag factor (density x "
                            f"viscosity ratio / 1000) must be at least {a.heavy_factor_high:g} (the heavy set's full "
                            f"weight), got {light[0][2]:g}:{light[0][3]:g}")  # fmt: skip
    return model, fold_value_sets(ctrl, value_set), TUNED_CURVES + DEEP_CURVES


def set_values(problem: dict, values) -> tuple[dict[str, float], dict[str, tuple[float, ...]]]:
    """The params and knots of a tuned vector ``values`` of ``problem`` (with value_set: the set's table), every
    tuned scalar and curve."""
    _, ctrl, curves = tuned_controller(problem)
    knots, params = ctrl.decode(_layout(ctrl, curves)[0], np.asarray(values, float)[None])
    out_params = {n: float(params[0, PARAM_NAMES.index(n)]) for n, _, _ in TUNED_PARAMS}
    out_knots = {}
    for curve, _, _ in curves:
        c = ctrl.curve_names.index(curve)
        out_knots[curve] = tuple(float(v) for v in knots[0, c, : ctrl.knot_count[c]])
    return out_params, out_knots


SCENARIO_RANGES = (ranges.SPEED, ranges.LEVEL, ranges.DENSITY, ranges.VISCOSITY)


def _scenarios(problem: dict, key: str = "scenarios") -> list[tuple[float, float, float, float]]:
    """problem[key] as (speed, level, density, viscosity ratio) rows (water where density and viscosity are
    left out); a row of another length, or a value that is not a number in its range, is a UserError."""
    rows = problem.get(key, [])
    if not isinstance(rows, list):
        raise UserError(f"problem.{key}: must be a list of [speed, level] or [speed, level, density, viscosity] rows")
    out = []
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) not in (2, 4) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in row):
            raise UserError(f"problem.{key}[{i}]: must be [speed, level] or [speed, level, density, viscosity] numbers, got {row!r}")
        out.append(tuple(ranges.check(f"problem.{key}[{i}]", float(v), r) for v, r in zip((*row, 1000.0, 1.0)[:4], SCENARIO_RANGES)))
    return out


def space(problem: dict, cell: dict) -> dict:
    """The tuned vector: controller scalars and trajectory knots, from the controller file's values."""
    _, ctrl, curves = tuned_controller(problem)
    names, x0, lo, hi = _layout(ctrl, curves)
    return {"names": names, "x0": x0, "lower": lo, "upper": hi, "sigma0": 0.1}


SPEED_ERROR_CAP = 20.0  # default of problem["speed_error_cap"]: the speed term's largest value per scenario


def fall_term(m: dict, duration: float) -> np.ndarray:
    """100 fell (1 + time left / duration) per walk of metrics ``m`` (a failed, non-finite walk: 200)."""
    failed = np.asarray(m["failed"], bool)
    left = np.where(failed, duration, np.where(m["fell"], duration - m["fall_time"], 0.0)) / duration
    return 100.0 * (np.asarray(m["fell"], bool) | failed) * (1.0 + left)


def robustness_fitness(m: dict, duration: float, speed_cap: float = SPEED_ERROR_CAP) -> np.ndarray:
    """The module docstring's fitness per row of walk metrics ``m`` (arrays (candidates, scenarios)); the
    speed term of a walk that falls is ``speed_cap``."""
    failed = np.asarray(m["failed"], bool)
    down = np.asarray(m["fell"], bool) | failed
    speed = np.where(down, speed_cap, np.minimum(m["speed_error"] / 0.01, speed_cap))
    slip = np.where(failed, 20.0, np.minimum(np.maximum(0.0, m["max_stance_slip"] - 0.003) / 0.001, 20.0))
    delta = np.where(failed, 2.0, 2.0 * np.abs(m["delta"]) / 0.09)
    return (fall_term(m, duration) + speed + slip + np.minimum(m["unstable_steps"], 20) + delta).sum(1)


def speed_error_cap(problem: dict) -> float:
    """problem["speed_error_cap"] (default SPEED_ERROR_CAP), a positive number."""
    cap = problem.get("speed_error_cap", SPEED_ERROR_CAP)
    if isinstance(cap, bool) or not isinstance(cap, (int, float)) or not np.isfinite(cap) or cap <= 0:
        raise UserError(f"problem.speed_error_cap: must be a positive number, got {cap!r}")
    return float(cap)


def _walk_scenarios(model, ctrl, scenarios, knots, params, duration: float, **options) -> dict:
    """Metrics (candidates, scenarios) of every candidate row of ``knots``, ``params`` walking every scenario."""
    s, n = len(scenarios), len(knots)
    res = run_walks(
        model, ctrl, duration=duration, commands=[CommandSchedule.make(speed=v) for v, *_ in scenarios] * n,
        liquid=[LiquidSchedule.make(level=h, density=rho, viscosity=mu) for _, h, rho, mu in scenarios] * n,
        knot_values=np.repeat(knots, s, 0), params=np.repeat(params, s, 0), **options,
    )  # fmt: skip
    return {k: v.reshape(n, s) for k, v in res.metrics.items() if np.ndim(v) == 1}


def evaluate(problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
    """Robustness fitness (module docstring) of each row over problem["scenarios"] (and the manual-swing ones)."""
    model, ctrl, curves = tuned_controller(problem)
    knots, params = ctrl.decode(_layout(ctrl, curves)[0], X)
    duration = float(problem["duration"])
    m = _walk_scenarios(model, ctrl, _scenarios(problem), knots, params, duration, window=float(problem["window"]))
    fitness = robustness_fitness(m, duration, speed_error_cap(problem))
    falls = m["fell"].sum(1)
    manual = _scenarios(problem, "manual_swing_scenarios")
    if manual:
        length, warmup = MANUAL_SWING_WALK
        ms = _walk_scenarios(model, ctrl, manual, knots, params, length, warmup=warmup, manual_swing=True)
        fitness, falls = fitness + fall_term(ms, length).sum(1), falls + ms["fell"].sum(1)
    return [
        {"fitness": float(f), "falls": float(falls[i]), "max_slip_mm": float(1000 * m["max_stance_slip"][i].max()),
         "max_speed_error": float(m["speed_error"][i].max())}  # fmt: skip
        for i, f in enumerate(fitness)
    ]
