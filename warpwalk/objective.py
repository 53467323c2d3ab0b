"""The seed paper's objective (SPEC section 7) as a sweep plug-in: ``space`` and ``evaluate``.

Parameters (SPEC 7): every knot of the swing-foot trajectory (height, manual
sagittal and coronal offsets) and of the coronal-axis (x: pitch) trajectories of
the pelvis (``root.x``), back (``pelvis_torso.x``), stance ankle, swing ankle and
stance knee; not arms, neck or gains. They are named ``<curve>[<knot>]``, e.g.
``STANCE_Knee.x[2]``, and decode straight into the controller's knot arrays
(``Controller.decode``), so a sweep's best file replays with ``warpwalk walk --params``.
The manual swing-foot trajectory is switched on for optimized walks (its knots are
what the optimizer shapes). ``space`` also returns these walk settings besides the cell
(``replay_settings``), which the sweep stores in each best file, so that ``warpwalk walk
--params``, ``warpwalk export`` and ``warpwalk plot`` replay a best walk exactly.

Objective, per candidate (eq. 3 of the seed with its typo fixed: gamma weighs f_drag):

    f = (alpha E / E_n + beta A / A_n + gamma D / D_n) (1 + 0.1 |Delta| / 0.09) + f_speed + f_balance

E, A, D: integrals after the warm-up of sum_joints |actuator torque| (energy; the joint
limits' passive torques excluded), 0.25 sum |theta_d''| + 0.75 sum |theta''|
(accelerations) and sum_joints |drag torque about the joint| (drag), accumulated in the
kernels; Delta: mean |IPM offset| over the window (the seed takes Delta at equilibrium, which
hardly changes the rankings: ``benchmarks/delta_penalty.py``, README); f_speed = 1e10 if the mean speed over
the window is off by more than 1 % of V_d; f_balance = 1e15 if any
step was unstable or the character fell. E_n, A_n, D_n: normalization constants from
the sweep's [problem] table (``norm_energy``, ``norm_accel``, ``norm_drag``), by default
NORMS below: the terms of the default controller, per second, averaged over the
paper's levels 0-1 m at 0.7 m/s (``warpwalk calibrate`` runs the seed's procedure
instead: the mean over single-criterion optimizations).
"""

from __future__ import annotations

import math

import numpy as np

from . import limits, ranges
from .controller_arrays import load_controller
from .errors import UserError
from .liquid import LiquidSchedule
from .model import load_character
from .walk import CommandSchedule, require_window, run_walks

OPTIMIZED_CURVES = ("swing.height", "swing.sagittal", "swing.coronal", "root.x", "pelvis_torso.x",
                    "STANCE_Ankle.x", "SWING_Ankle.x", "STANCE_Knee.x")  # fmt: skip
# knot bounds per curve (rad or m)
BOUNDS = {
    "swing.height": (0.055, 0.5),
    "swing.sagittal": (-0.4, 0.6),
    "swing.coronal": (-0.1, 0.3),
    "root.x": (-0.3, 0.4),
    "pelvis_torso.x": (-0.3, 0.6),
    "STANCE_Ankle.x": (-0.8, 0.8),
    "SWING_Ankle.x": (-1.2, 1.6),
    "STANCE_Knee.x": (-0.05, 0.8),
}
# default normalization constants per simulated second (see module docstring): the default
# controller's terms in 10 s walks (2 s warm-up) at 0.7 m/s, mean over levels 0, 0.25, ..., 1 m
NORMS = {"norm_energy": 264.0, "norm_accel": 276.0, "norm_drag": 31.0}
# (normalization constant, walk metric, objective term) in the order of the weights (alpha, beta, gamma)
NORMED = (("norm_energy", "energy", "f_energ"), ("norm_accel", "accel", "f_acc"), ("norm_drag", "drag", "f_drag"))
SPEED_PENALTY = 1e10
SPEED_TOLERANCE = 0.01  # relative mean-speed error beyond which SPEED_PENALTY applies
BALANCE_PENALTY = 1e15
DELTA_FACTOR_WEIGHT = 0.1  # the Delta factor 1 + 0.1 |Delta| / SEED_DELTA_MAX of seed eq. 3
SEED_DELTA_MAX = 0.09  # m: the seed's |Delta| bound, the scale of its Delta factor (|Delta| counted up to it)
# history metrics -> (what, unit) for the sweep plot's axes, in panel order
METRIC_AXES = {
    "f_weighted": ("fitness without penalties", "normalized"),
    "mean_speed": ("mean speed over the window", "m/s"),
    "energy_per_s": ("energy: sum |torque| per second", "N m"),
    "accel_per_s": ("accelerations (0.25 target + 0.75 actual) per second", "rad/s^2"),
    "drag_per_s": ("drag: sum |drag torque at the joints| per second", "N m"),
    "delta_factor": ("IPM offset factor 1 + 0.1 |Delta| / 0.09", "-"),
    "max_slip_m": ("largest stance-foot slide in a step", "m"),
}
PENALTY_METRICS = ("f_speed", "f_balance")
# metrics the sweep plot shows in its first two panels (fitness, outcomes) or that repeat others: the
# normalized terms are the *_per_s metrics over their constants; unstable steps and falls bring the
# balance penalty
PLOT_HIDDEN = ("f_weighted", *(term for _, _, term in NORMED), *PENALTY_METRICS, "unstable_steps", "fell", "failed")
# outcome of a candidate from its fitness: the penalties it carries (failed: non-finite, no fitness)
OUTCOMES = ("no penalty", "speed penalty", "balance penalty", "failed")

# the [problem] keys this objective reads (besides evaluate and space); any other is a typo
PROBLEM_KEYS = ("controller", "duration", "warmup", "density", "viscosity", *NORMS)

_cache: dict = {}


def check_problem_keys(problem: dict, known) -> None:
    """UserError naming the first [problem] key that is neither evaluate, space nor in ``known``."""
    for key in problem:
        if key not in ("evaluate", "space", *known):
            raise UserError(f"problem.{key}: unknown key for this objective (expected one of: "
                            f"{', '.join(('evaluate', 'space', *known))})")  # fmt: skip


def problem_controller(problem: dict):
    """(Model, Controller) of a sweep problem (its ``controller`` file, else the default), once per process."""
    key = problem.get("controller")
    if key not in _cache:
        model = load_character()
        _cache[key] = (model, load_controller(model, key))
    return _cache[key]


def parameter_names(ctrl) -> list[str]:
    return [f"{c}[{j}]" for c in OPTIMIZED_CURVES for j in range(ctrl.knot_count[ctrl.curve_names.index(c)])]


def space(problem: dict, cell: dict) -> dict:
    """Names, start (the controller's knots), bounds and initial step of the parameter vector."""
    _, ctrl = problem_controller(problem)
    names = parameter_names(ctrl)
    x0, lo, hi = [], [], []
    for c in OPTIMIZED_CURVES:
        i = ctrl.curve_names.index(c)
        for j in range(ctrl.knot_count[i]):
            a, b = BOUNDS[c]
            x0.append(float(np.clip(ctrl.knot_value[i, j], a, b))), lo.append(a), hi.append(b)
    replay = replay_settings(problem)
    return {"names": names, "x0": np.array(x0), "lower": np.array(lo), "upper": np.array(hi), "sigma0": 0.1,
            "replay": replay, "candidate_bytes": limits.walk_bytes(1, replay["duration"])}  # fmt: skip


def replay_settings(problem: dict) -> dict:
    """The walk settings of every evaluation besides the cell (JSON-ready; a best file's "replay"):
    controller file (None: the default), duration and warm-up [s], manual swing on, density [kg/m^3]
    and viscosity ratio of the liquid."""
    def number(key, default=None):
        v = problem.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < math.inf:
            raise UserError(f"problem.{key}: must be a number >= 0, got {v!r}" if v is not None else
                            f"problem.{key}: missing (a number >= 0)")  # fmt: skip
        return float(v)

    check_problem_keys(problem, PROBLEM_KEYS)
    controller = problem.get("controller")
    if controller is not None and not isinstance(controller, str):
        raise UserError(f"problem.controller: must be a file name, got {controller!r}")
    replay = {"controller": controller, "duration": number("duration"), "warmup": number("warmup"),
              "manual_swing": True, "density": ranges.check("problem.density", number("density", 1000.0), ranges.DENSITY),
              "viscosity": ranges.check("problem.viscosity", number("viscosity", 1.0), ranges.VISCOSITY)}  # fmt: skip
    require_window(replay["duration"], replay["warmup"], "problem.duration")
    limits.require_walk(1, replay["duration"], what="problem.duration")
    return replay


def cell_walks(cells: list[dict], replay: dict) -> dict:
    """``run_walks`` keywords that walk each cell (speed [m/s], level [m]) as the evaluations do."""
    return dict(
        duration=replay["duration"], warmup=replay["warmup"], manual_swing=replay["manual_swing"],
        commands=[CommandSchedule.make(speed=c["speed"]) for c in cells],
        liquid=[LiquidSchedule.make(level=c["level"], density=replay["density"], viscosity=replay["viscosity"])
                for c in cells],
    )  # fmt: skip


def objective_terms(metrics: dict, weights, norms: dict, window: float) -> dict[str, np.ndarray]:
    """The objective and its parts (arrays of N) from walk metrics; weights = (alpha, beta, gamma);
    ``f_weighted``: the weighted terms times the Delta factor 1 + 0.1 min(|Delta|, 0.09) / 0.09 (seed eq. 3,
    whatever the controller's own bound), the fitness without its penalties.
    Also the raw terms per second of the window, ``<metric>_per_s`` (``warpwalk calibrate`` averages them)."""
    raw = {f"{metric}_per_s": metrics[metric] / window for _, metric, _ in NORMED}
    normed = {term: raw[f"{metric}_per_s"] / norms[norm] for norm, metric, term in NORMED}
    # no window (the walk fell within its warm-up): no Delta measured, factor 1; the fall is f_balance's
    delta = np.nan_to_num(np.abs(metrics["mean_delta"]), nan=0.0)
    penalty = 1.0 + DELTA_FACTOR_WEIGHT * np.minimum(delta, SEED_DELTA_MAX) / SEED_DELTA_MAX
    base = sum(w * normed[term] for w, (_, _, term) in zip(weights, NORMED)) * penalty
    # no measured speed (NaN: the walk failed or ended within its warm-up) misses the speed test
    speed = np.where(~(metrics["speed_error"] <= SPEED_TOLERANCE), SPEED_PENALTY, 0.0)
    balance = np.where((metrics["unstable_steps"] > 0) | metrics["fell"], BALANCE_PENALTY, 0.0)
    # a walk whose state went non-finite is a failed simulation for the sweep (inf), whatever its metrics
    fitness = np.where(np.asarray(metrics.get("failed", False), bool), np.inf, base + speed + balance)
    return {"fitness": fitness, "f_weighted": base, **normed, "delta_factor": penalty, "f_speed": speed,
            "f_balance": balance, **raw}  # fmt: skip


def parameter_unit(name: str) -> str | None:
    """Unit of an optimized parameter ``<curve>[<knot>]``: "m" (swing-foot trajectory), "rad" (joint
    angles), None for a name that is not one of this objective's."""
    curve = name.split("[", 1)[0]
    return None if curve not in BOUNDS else "m" if curve.startswith("swing.") else "rad"


def outcome(fitness) -> str:
    """Which of OUTCOMES a candidate's fitness (None or non-finite: a failed simulation) stands for."""
    if fitness is None or not math.isfinite(fitness):
        return "failed"
    if fitness >= BALANCE_PENALTY:
        return "balance penalty"
    return "speed penalty" if fitness >= SPEED_PENALTY else "no penalty"


def penalty_notes(cell: dict, metrics: dict) -> list[str]:
    """Why a candidate's fitness carries the speed or balance penalty, from its recorded metrics
    (none for another objective's metrics; a mean speed of None or NaN: the walk ended within its
    warm-up, nothing was measured)."""
    notes = []
    if metrics.get("f_speed") and "mean_speed" in metrics:
        speed = metrics["mean_speed"]
        if speed is None or not math.isfinite(speed):
            notes.append("speed penalty: no mean speed (the walk ended within its warm-up)")
        else:
            off = abs(speed - cell["speed"]) / abs(cell["speed"])
            notes.append(f"speed penalty: mean speed {speed:.3f} m/s, {100 * off:.1f} % off (> {100 * SPEED_TOLERANCE:g} %)")
    if metrics.get("f_balance"):
        why = ("failed (non-finite state)" if metrics.get("failed") else "fell" if metrics.get("fell") else
               f"{metrics.get('unstable_steps', 0):.0f} unstable steps")  # fmt: skip
        notes.append(f"balance penalty: {why}")
    return notes


def evaluate(problem: dict, cells: list[dict], X: np.ndarray) -> list[dict]:
    """Walk every row of X in its cell's liquid level at its speed; the objective and its terms."""
    model, ctrl = problem_controller(problem)
    knots, params = ctrl.decode(parameter_names(ctrl), X)
    replay = replay_settings(problem)
    res = run_walks(model, ctrl, knot_values=knots, params=params, **cell_walks(cells, replay))
    norms = {k: float(problem.get(k, v)) for k, v in NORMS.items()}
    out = []
    for i, cell in enumerate(cells):
        m = {k: v[i : i + 1] for k, v in res.metrics.items() if np.ndim(v) == 1}
        terms = objective_terms(m, cell["weights"], norms, replay["duration"] - replay["warmup"])
        row = {k: float(v[0]) for k, v in terms.items()}
        row.update(mean_speed=float(m["mean_speed"][0]), unstable_steps=float(m["unstable_steps"][0]),
                   fell=float(m["fell"][0]), failed=float(m["failed"][0]), max_slip_m=float(m["max_stance_slip"][0]))  # fmt: skip
        out.append(row)
    return out
