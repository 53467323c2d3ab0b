"""The CMA-ES engine of a sweep: one pycma optimizer per run, asked and told a generation at a time.

x0 and bounds come from the objective's ``space``; the initial step is ``sigma0`` times each
parameter's range (upper - lower), with sigma0 from ``[cma]``, else from ``space``, else
DEFAULT_SIGMA0. Failed candidates (non-finite fitness) are told ``FAILED_FITNESS`` (finite fitness
must stay below it). Each run draws its samples from its own PCG64 stream seeded by
SeedSequence([sweep seed, run index]), pickled with its optimizer, so results are bitwise identical
whatever the number of workers or the backend, and after a resume. Every generation, the populations
of all unfinished runs are evaluated together in ONE batch by a backend (``warpwalk.workers``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle

import cma
import numpy as np

from .. import limits, registry
from ..errors import UserError
from ..workers import resolve_function
from .schema import CMAConfig, SweepConfig

FAILED_FITNESS = 1e30  # fitness told to CMA-ES for failed (NaN/inf) candidates
DEFAULT_SIGMA0 = 0.2  # initial step, fraction of each parameter's range


def penalize(fitness: np.ndarray) -> np.ndarray:
    """Fitness told to CMA-ES: non-finite (failed) entries replaced by FAILED_FITNESS."""
    fitness = np.asarray(fitness, dtype=np.float64)
    return np.where(np.isfinite(fitness), fitness, FAILED_FITNESS)


def _finite(v: float) -> float | None:
    """A float for JSON: non-finite values become null."""
    return float(v) if math.isfinite(v) else None


class NormalSampler:
    """Picklable ``randn(*shape)`` for pycma over a private PCG64 stream (pickled with its optimizer)."""

    def __init__(self, seed: np.random.SeedSequence):
        self.rng = np.random.Generator(np.random.PCG64(seed))

    def __call__(self, *shape):
        return self.rng.standard_normal(shape)


def _check_space(space, dotted: str) -> dict:
    """Validate what ``space(problem, cell)`` returned; arrays as float64."""
    try:
        names = [str(n) for n in space["names"]]
        arrays = {k: np.asarray(space[k], dtype=np.float64) for k in ("x0", "lower", "upper")}
        sigma0 = space.get("sigma0")
        candidate_bytes = float(space.get("candidate_bytes", 0.0))
        replay = space.get("replay") or {}
        json.dumps(replay, allow_nan=False)
    except (TypeError, KeyError, ValueError) as e:
        raise UserError(f"{dotted}: must return names, x0, lower, upper, sigma0 and an optional JSON-ready replay: "
                        f"{e}") from None  # fmt: skip
    if len(set(names)) != len(names) or any(a.shape != (len(names),) for a in arrays.values()):
        raise UserError(f"{dotted}: names must be unique and x0, lower, upper of shape ({len(names)},)")
    x0, lo, hi = arrays["x0"], arrays["lower"], arrays["upper"]
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo < hi).all() and ((lo <= x0) & (x0 <= hi)).all()):
        raise UserError(f"{dotted}: bounds must be finite with lower < upper and lower <= x0 <= upper")
    if sigma0 is not None and not 0 < sigma0 <= 1:
        raise UserError(f"{dotted}: sigma0 must be None or in (0, 1], got {sigma0!r}")
    if not isinstance(replay, dict):
        raise UserError(f"{dotted}: replay must be a dict, got {replay!r}")
    return {"names": names, **arrays, "sigma0": sigma0, "replay": replay, "candidate_bytes": candidate_bytes}


def cma_options(cfg: CMAConfig, lower: np.ndarray, upper: np.ndarray, seed: np.random.SeedSequence) -> dict:
    """pycma options of one run: popsize, generations, bounds, per-parameter scale = range, own RNG, silent."""
    return {
        "popsize": cfg.popsize,
        "maxiter": cfg.max_generations,
        "bounds": [lower.tolist(), upper.tolist()],
        "CMA_stds": (upper - lower).tolist(),
        "randn": NormalSampler(seed),
        "seed": float("nan"),  # pycma must not reseed numpy's global RNG: samples come from randn
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
    }


@dataclasses.dataclass
class Run:
    """One CMA-ES run: its cell, parameter names, optimizer, best finite candidate so far and the
    objective's replay settings."""

    cell: dict
    names: list[str]
    es: cma.CMAEvolutionStrategy
    best: dict | None = None  # {"values", "fitness", "metrics", "generation"}
    evaluations: int = 0
    failed: int = 0
    replay: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def start(cls, cfg: SweepConfig, cell: dict, seed: int, runs: int = 1) -> Run:
        """The run of ``cell``; UserError before pycma allocates anything if ``runs`` such runs would not
        fit in memory (``warpwalk.limits.require_population``)."""
        dotted = registry.resolve("space", cfg.problem["space"])
        space = _check_space(resolve_function(dotted)(cfg.problem, cell), dotted)
        limits.require_population(cfg.cma.popsize, len(space["names"]), runs, space["candidate_bytes"])
        sigma0 = next(s for s in (cfg.cma.sigma0, space["sigma0"], DEFAULT_SIGMA0) if s is not None)
        opts = cma_options(cfg.cma, space["lower"], space["upper"], np.random.SeedSequence([seed, cell["run"]]))
        es = cma.CMAEvolutionStrategy(space["x0"].tolist(), sigma0, opts)
        return cls(cell, space["names"], es, replay=space["replay"])

    @property
    def done(self) -> bool:
        return bool(self.es.stop())

    def tell(self, asked: list, results: list[dict]) -> dict:
        """Tell the optimizer one generation's results; returns its history line."""
        raw = np.array([r["fitness"] for r in results])
        told = penalize(raw)
        self.es.tell(asked, told.tolist())
        generation = int(self.es.countiter)
        k = int(np.argmin(told))
        metrics = {m: _finite(v) for m, v in results[k].items() if m != "fitness"}
        finite = bool(np.isfinite(raw[k]))
        if finite and (self.best is None or raw[k] < self.best["fitness"]):
            values = np.asarray(asked[k], dtype=np.float64).tolist()
            self.best = {"values": values, "fitness": float(raw[k]), "metrics": metrics, "generation": generation}
        n_failed = int(np.count_nonzero(~np.isfinite(raw)))
        self.evaluations += len(raw)
        self.failed += n_failed
        return {
            "run": self.cell["run"], "name": self.cell["name"], "generation": generation,
            "evaluations": self.evaluations, "fitness": [_finite(f) for f in raw], "failed": n_failed,
            "generation_best": float(raw[k]) if finite else None,
            "best": self.best and self.best["fitness"], "sigma": float(self.es.sigma),
            "metrics": metrics if finite else {},
        }  # fmt: skip

    def best_record(self) -> dict:
        """Contents of ``best/<run-name>.json``."""
        return {"names": self.names, "cell": self.cell, "replay": self.replay, **self.best}

    def to_state(self) -> dict:
        return {**dataclasses.asdict(dataclasses.replace(self, es=None)), "es": self.es.pickle_dumps()}

    @classmethod
    def from_state(cls, state: dict) -> Run:
        return cls(**{**state, "es": pickle.loads(state["es"])})


def run_generation(runs: list[Run], cfg: SweepConfig, backend) -> list[tuple[Run, dict]]:
    """Ask every unfinished run, evaluate all candidates in one batch, tell; (run, history line) pairs."""
    active = [r for r in runs if not r.done]
    asked = [r.es.ask() for r in active]
    X = np.vstack([np.asarray(a, dtype=np.float64) for a in asked])
    cells = [r.cell for r, a in zip(active, asked) for _ in a]
    results = backend.evaluate(registry.resolve("evaluate", cfg.problem["evaluate"]), cfg.problem, cells, X)
    starts = np.cumsum([0] + [len(a) for a in asked])
    return [(r, r.tell(a, results[i:j])) for r, a, i, j in zip(active, asked, starts[:-1], starts[1:])]
