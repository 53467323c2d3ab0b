"""The sweep file (``configs/sweeps/*.toml``, SPEC section 7): its tables as validated dataclasses and
its grid of runs.

A sweep file holds one or more ``[[study]]`` grids; each grid cell (liquid level x desired speed x
weights x seed) is one independent CMA-ES run. The ``[problem]`` table names the objective (see
``warpwalk.sweep``) and is passed on verbatim. A cell is ``{"run", "name", "study", "level" [m],
"speed" [m/s], "weights" [alpha, beta, gamma], "seed"}``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from pathlib import Path

from .. import ranges, registry
from ..errors import UserError
from ..tomlconfig import build, read_toml

DEFAULT_EVALUATE = "warpwalk.objective:evaluate"
DEFAULT_SPACE = "warpwalk.objective:space"
_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def _check_unique(err, key: str, values) -> None:
    if not values:
        err(key, "must not be empty")
    if len(set(values)) != len(values):
        err(key, f"has duplicate entries: {list(values)}")


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """One cartesian grid of runs: levels x speeds x weights x seeds."""

    name: str
    levels: tuple[float, ...]  # liquid surface levels above ground [m]
    speeds: tuple[float, ...]  # desired walking speeds [m/s]
    weights: tuple[tuple[float, float, float], ...]  # objective weights (alpha, beta, gamma)
    seeds: tuple[int, ...] = (0,)  # objective seeds (e.g. the simulator's RNG stream)

    def check(self, err):
        if not _NAME.fullmatch(self.name):
            err("name", f"must be letters, digits, '_', '.' or '-', got {self.name!r}")
        for key in ("levels", "speeds", "weights", "seeds"):
            _check_unique(err, key, getattr(self, key))
        if min(self.levels) < 0:
            err("levels", f"must be >= 0 m, got {min(self.levels)}")
        if min(self.speeds) <= 0:
            err("speeds", f"must be > 0 m/s, got {min(self.speeds)}")
        for key, limits_ in (("levels", ranges.LEVEL), ("speeds", ranges.SPEED)):
            try:
                for v in getattr(self, key):
                    ranges.check(key, v, limits_)
            except UserError as e:
                err(key, str(e).split(": ", 1)[1])
        if any(min(w) < 0 or sum(w) == 0 for w in self.weights):
            err("weights", "each (alpha, beta, gamma) must be >= 0 and not all zero")
        if min(self.seeds) < 0:
            err("seeds", "must be >= 0")


@dataclasses.dataclass(frozen=True)
class CMAConfig:
    """CMA-ES settings shared by every run of the sweep."""

    popsize: int  # candidates per run and generation
    max_generations: int  # generations per run (pycma ``maxiter``); a run may stop earlier
    sigma0: float | None = None  # initial step as a fraction of each parameter's range (None: from space)

    def check(self, err):
        if self.popsize < 2:
            err("popsize", f"must be >= 2, got {self.popsize}")
        if self.max_generations < 1:
            err("max_generations", f"must be >= 1, got {self.max_generations}")
        if self.sigma0 is not None and not 0 < self.sigma0 <= 1:
            err("sigma0", f"must be in (0, 1] (fraction of the parameter range), got {self.sigma0}")


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """A sweep file: studies (grids of runs), CMA-ES settings, the objective's ``[problem]`` table."""

    name: str
    study: tuple[StudyConfig, ...]
    cma: CMAConfig
    seed: int = 0  # sweep seed: each run's CMA-ES stream derives from it and the run index
    problem: dict = dataclasses.field(default_factory=dict)  # free-form, for evaluate/space

    def check(self, err):
        if not _NAME.fullmatch(self.name):
            err("name", f"must be letters, digits, '_', '.' or '-', got {self.name!r}")
        if self.seed < 0:
            err("seed", f"must be >= 0, got {self.seed}")
        _check_unique(err, "study", [s.name for s in self.study])
        seen = {}
        for cell in expand_grid(self):
            key = (cell["level"], cell["speed"], tuple(cell["weights"]), cell["seed"])
            if key in seen:
                err("study", f"run {cell['name']} repeats run {seen[key]}")
            seen[key] = cell["name"]


def _check_problem(value, where: str, key: str) -> None:
    """A [problem] value must be a JSON-representable TOML value (no dates, no inf/nan)."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_problem(v, where, f"{key}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_problem(v, where, f"{key}[{i}]")
    elif isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"{where}: {key}: must be finite, got {value!r}")
    elif not isinstance(value, (str, int, float, bool)):
        raise UserError(f"{where}: {key}: must be a string, number, boolean, array or table, got {value!r}")


def _resolve_problem(problem, where: str) -> dict:
    if not isinstance(problem, dict):
        raise UserError(f"{where}: problem: must be a table, got {problem!r}")
    _check_problem(problem, where, "problem")
    resolved = {"evaluate": DEFAULT_EVALUATE, "space": DEFAULT_SPACE, **problem}
    for key in ("evaluate", "space"):
        if not isinstance(resolved[key], str):
            raise UserError(f"{where}: problem.{key}: must be a string (a registered name), got {resolved[key]!r}")
        try:
            registry.resolve(key, resolved[key])
        except UserError as e:
            raise UserError(f"{where}: {e}") from None
    return resolved


def load_sweep(path: str | Path) -> SweepConfig:
    """Load and validate a sweep TOML file (UserError naming file and key on any problem)."""
    return parse_sweep(read_toml(path), str(path))


def parse_sweep(raw: dict, where: str) -> SweepConfig:
    """Validate the parsed TOML ``raw`` of a sweep file named ``where`` (in errors)."""
    raw = dict(raw)
    problem = raw.pop("problem", {})
    cfg = build(SweepConfig, raw, where)
    return dataclasses.replace(cfg, problem=_resolve_problem(problem, where))


def expand_grid(cfg: SweepConfig) -> list[dict]:
    """The sweep's runs as cells, in file order (studies, then levels, speeds, weights, seeds)."""
    cells = []
    for study in cfg.study:
        for level, speed, weights, seed in itertools.product(study.levels, study.speeds, study.weights, study.seeds):
            w = "-".join(repr(v) for v in weights)
            name = f"{study.name}_L{level!r}_V{speed!r}_w{w}_s{seed}"
            cells.append(dict(run=len(cells), name=name, study=study.name, level=level, speed=speed,
                              weights=list(weights), seed=seed))  # fmt: skip
    return cells


def resolved_config(cfg: SweepConfig, seed: int) -> dict:
    """The config as plain data, with the effective sweep seed."""
    return {**dataclasses.asdict(cfg), "seed": seed}
