"""Resumable sweeps of CMA-ES runs (SPEC section 7), generic over the objective.

- ``schema``: the sweep file (studies, ``[cma]``, ``[problem]``) and its grid of runs (cells);
- ``engine``: one CMA-ES optimizer per run; every generation, the populations of all unfinished
  runs are evaluated together in ONE batch, sliced across the workers (``warpwalk.workers``);
- ``persistence``: the out dir: signed checkpoint, history, best files;
- ``progress``: the progress bar;
- ``driver``: ``run_sweep``, which ties them together.

Objective plug-in, named in the ``[problem]`` table (passed verbatim, with these two keys filled in
when absent, to both functions) by a name in ``warpwalk.registry`` (warpwalk's own or an installed
package's entry point), or the ``"module:function"`` such a name points to; nothing else is imported:

- ``evaluate`` (default ``warpwalk.objective:evaluate``, registered as "walking"):
  ``evaluate(problem, cells, X (B, P)) -> list[dict]``, one dict per row with ``"fitness"`` (float;
  NaN/inf = failed simulation) and optional float metrics;
- ``space`` (default ``warpwalk.objective:space``, "walking"):
  ``space(problem, cell) -> {"names", "x0", "lower", "upper", "sigma0"}`` and an optional
  ``"replay"``: a JSON-ready dict of the walk settings the objective uses besides the cell, copied
  into the best files (see ``warpwalk.objective``), and an optional ``"candidate_bytes"``: the memory
  one candidate's evaluation needs [bytes] (with the population, checked against the machine's
  before a run starts).
"""

from .driver import run_sweep
from .engine import FAILED_FITNESS, NormalSampler, cma_options, penalize
from .persistence import BEST_DIR, CHECKPOINT, HISTORY, SUMMARY, read_checkpoint
from .schema import CMAConfig, StudyConfig, SweepConfig, expand_grid, load_sweep, parse_sweep

# Checkpoints pickle each run's sampler by the name it had before the sweep became a package; it
# stays that name, so that they resume.
NormalSampler.__module__, NormalSampler.__qualname__ = __name__, "_NormalSampler"
_NormalSampler = NormalSampler

__all__ = [
    "BEST_DIR", "CHECKPOINT", "CMAConfig", "FAILED_FITNESS", "HISTORY", "SUMMARY", "StudyConfig", "SweepConfig",
    "cma_options", "expand_grid", "load_sweep", "parse_sweep", "penalize", "read_checkpoint", "run_sweep",
]  # fmt: skip
