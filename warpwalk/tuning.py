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
"""

from __future__ import annotations

import numpy as np

from .controller import PARAM_NAMES
from .errors import UserError
from .liquid import LiquidSchedule
from .objective import check_problem_keys, problem_controller
from .walk import CommandSchedule, run_walks

PROBLEM_KEYS = ("controller", "duration", "window", "scenarios", "speed_error_cap")  # the [problem] keys read here
# (parameter, lower, upper)
TUNED_PARAMS = (
    ("step_time", 0.45, 0.75),
    ("ipm.sagittal_factor", 0.8, 1.6),
    ("ipm.coronal_factor", 0.9, 1.8),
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
    ("liquid.pelvis_drag_pitch", 0.0, 2.0),
)
# (curve, lower, upper) for every knot value of the curve
TUNED_CURVES = (
    ("root.x", -0.2, 0.3),
    ("pelvis_torso.x", -0.2, 0.4),
    ("STANCE_Knee.x", -0.05, 0.5),
    ("SWING_Ankle.x", -1.0, 1.6),
    ("STANCE_Ankle.x", -0.5, 0.5),
    ("swing.height", 0.055, 0.3),
)


def _layout(ctrl):
    """Names, defaults and bounds of the tuned vector."""
    names, x0, lo, hi = [], [], [], []
    for name, a, b in TUNED_PARAMS:
        names.append(name), x0.append(ctrl.params[PARAM_NAMES.index(name)]), lo.append(a), hi.append(b)
    for curve, a, b in TUNED_CURVES:
        c = ctrl.curve_names.index(curve)
        for j in range(ctrl.knot_count[c]):
            names.append(f"{curve}[{j}]"), x0.append(ctrl.knot_value[c, j]), lo.append(a), hi.append(b)
    return names, np.clip(np.array(x0), lo, hi), np.array(lo), np.array(hi)


def space(problem: dict, cell: dict) -> dict:
    """The tuned vector: controller scalars and trajectory knots, from the controller file's values."""
    check_problem_keys(problem, PROBLEM_KEYS)
    speed_error_cap(problem)
    _, ctrl = problem_controller(problem)
    names, x0, lo, hi = _layout(ctrl)
    return {"names": names, "x0": x0, "lower": lo, "upper": hi, "sigma0": 0.1}


SPEED_ERROR_CAP = 20.0  # default of problem["speed_error_cap"]: the speed term's largest value per scenario


def robustness_fitness(m: dict, duration: float, speed_cap: float = SPEED_ERROR_CAP) -> np.ndarray:
    """The module docstring's fitness per row of walk metrics ``m`` (arrays (candidates, scenarios)); the
    speed term of a walk that falls is ``speed_cap``."""
    failed = np.asarray(m["failed"], bool)
    down = np.asarray(m["fell"], bool) | failed
    left = np.where(failed, duration, np.where(m["fell"], duration - m["fall_time"], 0.0)) / duration
    fell = 100.0 * down * (1.0 + left)
    speed = np.where(down, speed_cap, np.minimum(m["speed_error"] / 0.01, speed_cap))
    slip = np.where(failed, 20.0, np.minimum(np.maximum(0.0, m["max_stance_slip"] - 0.003) / 0.001, 20.0))
    delta = np.where(failed, 2.0, 2.0 * np.abs(m["delta"]) / 0.09)
    return (fell + speed + slip + np.minimum(m["unstable_steps"], 20) + delta).sum(1)


def speed_error_cap(problem: dict) -> float:
    """problem["speed_error_cap"] (default SPEED_ERROR_CAP), a positive number."""
    cap = problem.get("speed_error_cap", SPEED_ERROR_CAP)
    if isinstance(cap, bool) or not isinstance(cap, (int, float)) or not np.isfinite(cap) or cap <= 0:
        raise UserError(f"problem.speed_error_cap: must be a positive number, got {cap!r}")
    return float(cap)


def evaluate(problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
    """Robustness fitness (module docstring) of each row over problem["scenarios"]."""
    model, ctrl = problem_controller(problem)
    scenarios = [(*map(float, s), 1000.0, 1.0)[:4] for s in problem["scenarios"]]
    s = len(scenarios)
    knots, params = ctrl.decode(_layout(ctrl)[0], X)
    duration = float(problem["duration"])
    res = run_walks(
        model, ctrl, duration=duration, window=float(problem["window"]),
        commands=[CommandSchedule.make(speed=v) for v, *_ in scenarios] * len(X),
        liquid=[LiquidSchedule.make(level=h, density=rho, viscosity=mu) for _, h, rho, mu in scenarios] * len(X),
        knot_values=np.repeat(knots, s, 0), params=np.repeat(params, s, 0),
    )  # fmt: skip
    m = {k: v.reshape(len(X), s) for k, v in res.metrics.items() if np.ndim(v) == 1}
    fitness = robustness_fitness(m, duration, speed_error_cap(problem))
    return [
        {"fitness": float(f), "falls": float(m["fell"][i].sum()), "max_slip_mm": float(1000 * m["max_stance_slip"][i].max()),
         "max_speed_error": float(m["speed_error"][i].max())}  # fmt: skip
        for i, f in enumerate(fitness)
    ]
