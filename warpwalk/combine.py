"""``warpwalk combine``: the combined controller of the state combiner (SPEC 6.11).

From the best files of sweep runs with the chosen weights (default f(3,6,1), the seed's), one
``[[variant]]`` table per (desired speed, liquid level) holds the decoded knots of the curves the
objective optimizes (``warpwalk.objective.OPTIMIZED_CURVES``), at the base controller's knot
phases. The variants must form a full grid speeds x levels; a cell run in several sweeps takes the run
whose best walk passed the speed and balance tests (e.g. a supplementary sweep with longer walks where
the first one's runs could not pass).

By default every set is its run's own (``[combiner] back_level_rule = false`` is written). With
``seed_rules`` the seed's two rules replace parts of the sets (SPEC 6.11); on this project's study they
break sets that walk on their own (docs/paper_study.md):

- the swing ankle (``SWING_Ankle.x``) of every level >= SWING_ANKLE_LEVEL is the mean of its knots
  over those levels (per speed), applied here; the levels below keep their own;
- the last key of the pelvis-torso trajectory follows theta_d = 0.4623 h - 0.0156 [rad]: applied
  by the kernels from the base's ``[combiner]`` table whenever variants exist, so not written here.

The output is the base controller file's text followed by the variant tables, with the swing mode
(``[swing] manual``) the runs were optimized in, written atomically after it has been loaded back as
a controller. The runs must share their controller (the base) and swing mode.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import tomli_w

from .controller import default_controller_path, load_controller_config
from .controller_arrays import Controller, build_controller, load_controller
from .errors import InputError, UserError
from .files import atomic_path
from .liquid import LiquidSchedule
from .model import load_character
from .objective import OPTIMIZED_CURVES, outcome
from .replay import read_sweep_dir, shared_replay
from .walk import CommandSchedule, run_walks

DEFAULT_WEIGHTS = (3.0, 6.0, 1.0)
SWING_ANKLE_LEVEL = 0.25  # m: the swing ankle of the levels at or above this is their mean
SWING_ANKLE = "SWING_Ankle.x"


def _best_by_cell(dirs, weights) -> tuple[dict, set]:
    """Best files of the runs with ``weights`` by (speed, level), and every (speed, level) of those runs.
    A cell run in several directories takes the one run whose best walk passed the speed and balance
    tests (a supplementary sweep's run replaces a penalized one); UserError if that is not exactly one."""
    runs_of, planned = {}, set()
    for d in dirs:
        runs, best = read_sweep_dir(d)
        for cell in runs:
            if [float(w) for w in cell["weights"]] != list(weights):
                continue
            key = (float(cell["speed"]), float(cell["level"]))
            planned.add(key)
            if cell["name"] in best:
                runs_of.setdefault(key, []).append(best[cell["name"]])
    found = {}
    for key, files in runs_of.items():
        passing = [f for f in files if outcome(f.fitness) == "no penalty"]
        if len(files) > 1 and len(passing) != 1:
            raise UserError(f"({key[0]:g} m/s, {key[1]:g} m) twice: {files[0].path} and {files[1].path}; combine one "
                            "run per speed and level, or one whose best walk passed the speed and balance tests")  # fmt: skip
        found[key] = passing[0] if len(files) > 1 else files[0]
    return found, planned


def combined_variants(dirs, ctrl: Controller, weights=DEFAULT_WEIGHTS, ankle_mean: bool = False) -> tuple[list[dict], dict]:
    """The [[variant]] tables (speed [m/s], level [m], knots {curve: values}) of the runs with
    ``weights`` in the sweep dirs, decoded with the base controller ``ctrl`` (with ``ankle_mean`` the
    seed's swing-ankle mean over the levels >= SWING_ANKLE_LEVEL); and the controller and swing mode
    those runs share (their walks' duration, warm-up and liquid may differ)."""
    found, planned = _best_by_cell(dirs, tuple(float(w) for w in weights))
    if not planned:
        raise UserError(f"no run with weights {_weights(weights)} in {', '.join(map(str, dirs))}")
    speeds, levels = sorted({s for s, _ in planned}), sorted({h for _, h in planned})
    missing = [(s, h) for s in speeds for h in levels if (s, h) not in found]
    if missing:
        raise UserError(f"the combined controller needs every speed x level of {speeds} m/s x {levels} m; no best "
                        "file for " + ", ".join(f"({s:g} m/s, {h:g} m)" for s, h in missing))  # fmt: skip
    knots = {key: ctrl.decode(f.names, f.values)[0][0] for key, f in found.items()}
    ankle = ctrl.curve_names.index(SWING_ANKLE)
    curves = [(c, ctrl.curve_names.index(c)) for c in OPTIMIZED_CURVES]
    variants = []
    for s in speeds:
        if ankle_mean:
            deep = np.mean([knots[s, h][ankle] for h in levels if h >= SWING_ANKLE_LEVEL], axis=0)
        for h in levels:
            k = knots[s, h].copy()
            if ankle_mean and h >= SWING_ANKLE_LEVEL:
                k[ankle] = deep
            values = {c: k[i, : ctrl.knot_count[i]].tolist() for c, i in curves}
            variants.append({"speed": s, "level": h, "knots": values})
    return variants, shared_replay(list(found.values()), "combine the runs of one controller and swing mode",
                                   keys=("controller", "manual_swing"))


def _same_file(a, b) -> bool:
    return Path(a).resolve() == Path(b).resolve()


def _with_swing_mode(base: Path, manual: bool) -> str:
    """The text of controller file ``base`` with its ``[swing]`` table's ``manual`` set to ``manual``."""
    lines = base.read_text().split("\n")
    table = None
    for i, line in enumerate(lines):
        header = re.match(r"\[\[?\s*([\w.]+)\s*\]\]?\s*(#.*)?$", line)
        if header:
            table = header.group(1)
        elif table == "swing" and re.match(r"manual\s*=", line):
            lines[i] = re.sub(r"=\s*(true|false)", f"= {str(manual).lower()}", line, count=1)
            return "\n".join(lines)
    raise UserError(f"{base}: no manual key in its [swing] table")


def _weights(weights) -> str:
    return ",".join(f"{w:g}" for w in weights)


def combine(dirs, out, weights=DEFAULT_WEIGHTS, base=None, seed_rules: bool = False) -> dict:
    """Write the combined controller ``out`` (.toml) from the sweep dirs, each set its run's own or, with
    ``seed_rules``, with the seed's swing-ankle mean and level rule; returns a summary (out, base,
    weights, speeds [m/s], levels [m], variants)."""
    out = Path(out)
    if out.suffix != ".toml":
        raise UserError(f"{out}: a controller file's name must end in .toml")
    base = Path(base) if base else default_controller_path()
    cfg = load_controller_config(base)
    if cfg.variant:
        raise UserError(f"{base}: already has [[variant]] tables; give a base controller without them")
    if not seed_rules and re.search(r"^\[\s*combiner\s*\]", base.read_text(), re.M):
        raise UserError(f"{base}: has a [combiner] table (the seed's level rule); combine it with --seed-rules, "
                        "or give a base controller without one")  # fmt: skip
    model = load_character()
    variants, replay = combined_variants(dirs, build_controller(model, cfg), weights, ankle_mean=seed_rules)
    if not _same_file(replay["controller"] or default_controller_path(), base):
        raise InputError("the runs were optimized on the controller {used}; give it as {base} (not {given})",
                         used=replay["controller"] or default_controller_path(), given=base)  # fmt: skip
    manual = cfg.swing.manual if replay["manual_swing"] is None else replay["manual_swing"]
    rules = (f"# {SWING_ANKLE} at the levels >= {SWING_ANKLE_LEVEL} m = its mean over them at each speed (the levels "
             "below keep their own), the last pelvis-torso key by the [combiner] level rule (the seed's rules);\n"
             if seed_rules else "# every set its run's own (the seed's rules not applied: [combiner] below);\n")  # fmt: skip
    header = (f"\n# Combined controller (SPEC 6.11), written by warpwalk combine from {', '.join(map(str, dirs))}: "
              f"runs f({_weights(weights)}), the optimized curves' knots per (speed, level);\n{rules}"
              f"# [swing] manual = {str(manual).lower()}, the swing mode the runs were optimized in.\n")  # fmt: skip
    own = "" if seed_rules else "\n[combiner]\nback_level_rule = false  # each set keeps its own last pelvis-torso key\n\n"
    text = _with_swing_mode(base, manual).rstrip("\n") + "\n" + header + own + tomli_w.dumps({"variant": variants})
    with atomic_path(out) as tmp:
        tmp.write_text(text)
        load_controller(model, tmp)  # the file must load as a controller
    speeds, levels = sorted({v["speed"] for v in variants}), sorted({v["level"] for v in variants})
    return {"out": str(out), "base": str(base), "weights": list(weights), "variants": len(variants), "speeds": speeds,
            "levels": levels}  # fmt: skip


# The combined controller's check (seed 7.4): its grid of (speed [m/s], level [m]) and cells between its keys
GRID_SPEEDS = (0.3, 0.5, 0.7)
GRID_LEVELS = (0.0, 0.25, 0.5, 0.75, 1.0)
BETWEEN = ((0.4, 0.6), (0.6, 0.35), (0.5, 0.1), (0.35, 0.9))
CHECK_CELLS = tuple((v, h) for v in GRID_SPEEDS for h in GRID_LEVELS) + BETWEEN


def walk_cells(model, controller: Controller, cells=CHECK_CELLS, duration: float = 60.0, window: float = 20.0) -> list[dict]:
    """Each (speed [m/s], level [m]) cell walked ``duration`` seconds from standing in the seed's water, one
    batch: ``fell``, ``speed_error`` (relative, over the last ``window`` seconds), ``energy_per_s`` and
    ``drag_per_s`` [N m] (the objective's metrics per second after the warm-up), ``max_slip_m``."""
    res = run_walks(model, controller, duration=duration, window=window,
                    commands=[CommandSchedule.make(speed=v) for v, _ in cells],
                    liquid=[LiquidSchedule.make(level=h) for _, h in cells])  # fmt: skip
    m = res.metrics
    after = np.maximum(m["sim_seconds"] - controller.config.warmup, 1e-12)  # s of metrics
    return [{"speed": v, "level": h, "fell": bool(m["fell"][i] or m["failed"][i]), "speed_error": float(m["speed_error"][i]),
             "energy_per_s": float(m["energy"][i] / after[i]), "drag_per_s": float(m["drag"][i] / after[i]),
             "max_slip_m": float(m["max_stance_slip"][i])} for i, (v, h) in enumerate(cells)]  # fmt: skip
