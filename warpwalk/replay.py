"""A sweep's best walks: parameter files (``best/<run>.json``), sweep directories, and replays of the
walks exactly as the objective walked them (``warpwalk walk --params``, ``export``, ``plot``).

A best file holds ``names`` and ``values`` (the parameter vector), the run's ``cell`` (name, speed
[m/s], level [m], weights, ...), ``replay`` (the objective's walk settings besides the cell, see
``warpwalk.objective.replay_settings``), ``fitness``, ``metrics`` and ``generation``. A hand-written
parameter file needs only ``names`` and ``values``.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import ranges
from .controller_arrays import Controller, load_controller
from .errors import UserError
from .model import Model
from .objective import cell_walks
from .sweep.persistence import BEST_DIR
from .walk import WalkResult, require_window, run_walks

# replay settings of a best file without them (walk defaults: default controller, its warm-up and swing mode)
DEFAULT_REPLAY = {"controller": None, "duration": 20.0, "warmup": None, "manual_swing": None, "density": 1000.0,
                  "viscosity": 1.0}  # fmt: skip
PROGRESS_MIN_DURATION = 5.0  # s: shorter walks show no progress bar


def _is_number(v, low: float = -math.inf) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= low


def _within(v, limits: tuple) -> bool:
    return _is_number(v) and limits[0] <= v <= limits[1]


def _is_cell(cell) -> bool:
    """A sweep run's cell has a speed [m/s] and a level [m] within their physical ranges."""
    return isinstance(cell, dict) and _within(cell.get("speed"), ranges.SPEED) and \
        _within(cell.get("level"), ranges.LEVEL)  # fmt: skip


def _is_run(cell) -> bool:
    """A run of a sweep's config.json: a cell with a name and three weights."""
    w = cell.get("weights") if isinstance(cell, dict) else None
    return _is_cell(cell) and isinstance(cell.get("name"), str) and isinstance(w, list) and len(w) == 3 and \
        all(_is_number(x) for x in w)  # fmt: skip


# replay key -> (check, what it must be)
_REPLAY_CHECKS = {
    "controller": (lambda v: v is None or isinstance(v, str), "a file name or null"),
    "duration": (lambda v: _is_number(v) and v > 0, "a positive number [s]"),
    "warmup": (lambda v: v is None or _is_number(v, 0.0), "a number >= 0 [s] or null"),
    "manual_swing": (lambda v: v is None or isinstance(v, bool), "true, false or null"),
    "density": (lambda v: _within(v, ranges.DENSITY), f"a number from 0 to {ranges.DENSITY[1]:g} [kg/m^3]"),
    "viscosity": (lambda v: _within(v, ranges.VISCOSITY), f"a number from 0 to {ranges.VISCOSITY[1]:g}"),
}


@dataclass(frozen=True)
class ParamsFile:
    """A parameter file: a sweep's best/<run>.json, or a hand-written one (names and values only)."""

    path: Path
    names: list[str]
    values: np.ndarray  # (P,)
    cell: dict  # the sweep run ({} if none): "name", "speed" [m/s], "level" [m], "weights", ...
    replay: dict  # the objective's walk settings besides the cell ({} if none)
    fitness: float | None = None
    metrics: dict | None = None  # the objective's metrics of this candidate

    @property
    def run(self) -> str:
        """The sweep run's name (the file's stem for a file without a cell)."""
        return str(self.cell.get("name", self.path.stem))


def _unique_keys(pairs: list) -> dict:
    """json object_pairs_hook: an object with a key twice is an error (json would keep the last)."""
    d = dict(pairs)
    if len(d) != len(pairs):
        seen = set()
        raise ValueError(f"duplicate key {next(k for k, _ in pairs if k in seen or seen.add(k))!r}")
    return d


def read_json(p: Path, what: str):
    """The JSON file ``p`` (a ``what``); UserError if it is missing, malformed, has duplicate keys or
    is nested too deeply."""
    try:
        return json.loads(p.read_text(), object_pairs_hook=_unique_keys)
    except FileNotFoundError:
        raise UserError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise UserError(f"{p}: is a directory, expected a {what}") from None
    except RecursionError:
        raise UserError(f"{p}: not a {what}: arrays or objects nested too deeply") from None
    except (json.JSONDecodeError, UnicodeDecodeError, ValueError) as e:
        raise UserError(f"{p}: not a {what}: {e}") from None


def load_params(path: str | Path) -> ParamsFile:
    """Read and check a parameter file (UserError naming the file and what is wrong)."""
    p = Path(path)
    d = read_json(p, "parameter file")
    try:
        names, raw = d["names"], d["values"]
    except (KeyError, TypeError) as e:
        raise UserError(f"{p}: not a parameter file (needs 'names' and 'values'): {e}") from None
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise UserError(f"{p}: 'names' must be a list of parameter names")
    if len(set(names)) != len(names):
        seen = set()
        repeated = next(n for n in names if n in seen or seen.add(n))
        raise UserError(f"{p}: names: parameter {repeated!r} is given more than once")
    if not (isinstance(raw, list) and len(raw) == len(names) and all(_is_number(v) for v in raw)):
        raise UserError(f"{p}: 'values' must be {len(names)} finite numbers (not true/false), one per name")
    values = np.asarray(raw, dtype=np.float64)
    cell, replay = d.get("cell", {}), d.get("replay", {})
    if not isinstance(cell, dict) or (cell and not _is_cell(cell)):
        raise UserError(f"{p}: 'cell' must be a table with a 'speed' within +-{ranges.SPEED[1]:g} m/s and a 'level' "
                        f"from 0 to {ranges.LEVEL[1]:g} m")  # fmt: skip
    if not isinstance(replay, dict):
        raise UserError(f"{p}: 'replay' must be a table, got {replay!r}")
    for key, v in replay.items():
        if key not in _REPLAY_CHECKS:
            raise UserError(f"{p}: replay.{key}: unknown key (expected one of: {', '.join(_REPLAY_CHECKS)})")
        check, what = _REPLAY_CHECKS[key]
        if not check(v):
            raise UserError(f"{p}: replay.{key}: must be {what}, got {v!r}")
    fitness, metrics = d.get("fitness"), d.get("metrics", {})
    if not (fitness is None or _is_number(fitness)) or not isinstance(metrics, dict):
        raise UserError(f"{p}: 'fitness' must be a number and 'metrics' a table")
    return ParamsFile(p, names, values, cell, replay, fitness, metrics)


def existing_source(path: str | Path) -> Path:
    """``path`` (a sweep directory or a parameter file) if it exists, else UserError."""
    p = Path(path)
    if not p.exists():
        raise UserError(f"{p}: no such file or directory")
    return p


def read_sweep_dir(path: str | Path) -> tuple[list[dict], dict[str, ParamsFile]]:
    """A sweep output directory's runs (cells, in run order) and the best files there are, by run name."""
    d = Path(path)
    if not d.exists():
        raise UserError(f"{d}: no such directory")
    config = d / "config.json"
    if not (d.is_dir() and config.is_file() and (d / BEST_DIR).is_dir()):
        raise UserError(f"{d}: not a sweep directory (needs config.json and {BEST_DIR}/ as warpwalk optimize writes)")
    try:
        runs = read_json(config, "sweep's config.json")["runs"]
    except (KeyError, TypeError) as e:
        raise UserError(f"{config}: not a sweep's config.json (needs 'runs'): {e}") from None
    if not isinstance(runs, list) or not all(_is_run(r) for r in runs):
        raise UserError(f"{config}: 'runs' must be cells with name, speed, level and three weights")
    best = {r["name"]: load_params(p) for r in runs if (p := d / BEST_DIR / f"{r['name']}.json").is_file()}
    return runs, best


@dataclass(frozen=True)
class WalkController:
    """The controller that ``--config`` and ``--params`` give a walk."""

    controller: Controller
    source: str | None  # the controller file (None: the default)
    options: dict  # the run_walks keywords that apply a parameter file: knot_values, params, warmup, manual_swing

    @property
    def warmup(self) -> float:
        """The walks' warm-up [s]: the parameter file's, else the controller's."""
        w = self.options["warmup"]
        return self.controller.config.warmup if w is None else w


def walk_controller(model: Model, config: str | None, params: ParamsFile | None) -> WalkController:
    """The controller file ``config``, else the parameter file's replay controller, else the default;
    with the file's parameters (one row), warm-up and swing mode, if a file is given."""
    replay = {**DEFAULT_REPLAY, **params.replay} if params else DEFAULT_REPLAY
    source = config or replay["controller"]
    ctrl = load_controller(model, source)
    knots, rows = ctrl.decode(params.names, params.values) if params else (None, None)
    return WalkController(ctrl, source, dict(knot_values=knots, params=rows, warmup=replay["warmup"],
                                             manual_swing=replay["manual_swing"]))  # fmt: skip


@contextlib.contextmanager
def sim_progress(duration: float, enabled: bool):
    """A tqdm bar of simulated seconds on stderr, yielding its ``on_chunk(t)`` callback (None when off);
    on only if enabled, stderr is a terminal and the walk lasts PROGRESS_MIN_DURATION or more."""
    if not (enabled and sys.stderr.isatty() and duration >= PROGRESS_MIN_DURATION):
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=round(duration, 2), unit="sim s", file=sys.stderr, leave=False, dynamic_ncols=True) as bar:

        def update(t):
            bar.update(round(t, 2) - bar.n)

        yield update


@dataclass
class Replay:
    """Walks of best files replayed in one batch: candidate i is files[i]."""

    files: list[ParamsFile]
    controller: Controller
    walks: dict  # the run_walks keywords: "commands", "liquid" (one per candidate), "duration", "warmup", ...
    result: WalkResult
    wall_seconds: float


def shared_replay(files: list[ParamsFile], advice: str, keys=None) -> dict:
    """The replay settings (DEFAULT_REPLAY filled in; only ``keys`` if given) all ``files`` share;
    UserError naming the first file that differs, followed by ``advice``."""
    settings = [{k: v for k, v in {**DEFAULT_REPLAY, **f.replay}.items() if keys is None or k in keys} for f in files]
    for f, s in zip(files, settings):
        if s != settings[0]:
            raise UserError(f"{f.path}: replay settings differ from those of {files[0].path}; {advice}")
    return settings[0]


def replay_walks(model: Model, files: list[ParamsFile], fps: float | None = None, progress: bool = False) -> Replay:
    """Walk every file's parameters in its cell with its replay settings, all candidates in one
    ``run_walks`` batch, recorded at ``fps`` if given; the files must share their replay settings."""
    for f in files:
        if not f.cell:
            raise UserError(f"{f.path}: no cell (speed, level): not a sweep's best file")
    settings = shared_replay(files, "replay them separately")
    ctrl = load_controller(model, settings["controller"])
    require_window(settings["duration"], ctrl.config.warmup if settings["warmup"] is None else settings["warmup"],
                   f"{files[0].path}: replay")  # fmt: skip
    decoded = [ctrl.decode(f.names, f.values) for f in files]
    knots, params = (np.concatenate([d[i] for d in decoded]) for i in (0, 1))
    walks = cell_walks([f.cell for f in files], settings)
    t0 = time.perf_counter()
    with sim_progress(walks["duration"], progress) as tick:
        result = run_walks(model, ctrl, knot_values=knots, params=params, fps=fps, on_chunk=tick, **walks)
    return Replay(files, ctrl, walks, result, time.perf_counter() - t0)
