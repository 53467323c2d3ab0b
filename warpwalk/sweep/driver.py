"""The sweep driver: ``run_sweep`` checks a sweep, starts or restores it, runs its generations with
checkpoints, and writes its best files and summary (``summary.json``: runs, best fitness per run,
evaluations and failed ones, wall time [s], candidate evaluations per second, and where they were
measured: warpwalk and warp-lang versions, CPU model and count, ``warpwalk.provenance``).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from .. import jsonout, registry
from ..errors import InputError, UserError
from ..files import atomic_write_text, dir_lock, remove_temporaries
from ..provenance import measured_on
from ..workers import open_backend, resolve_function
from .engine import Run, run_generation
from .persistence import (BEST_DIR, CHECKPOINT, HISTORY, SUMMARY, SweepState, append_history, check_out_dir,
                          create_out_dir, fingerprint, restore, write_best, write_checkpoint)  # fmt: skip
from .progress import progress_bar, show_progress
from .schema import SweepConfig, expand_grid, load_sweep, resolved_config


def _summary(cfg: SweepConfig, sweep: SweepState, seed: int) -> dict:
    evaluations = sum(r.evaluations for r in sweep.runs)
    runs = [{
        "name": r.cell["name"], "cell": r.cell, "generations": int(r.es.countiter), "evaluations": r.evaluations,
        "failed": r.failed, "best_fitness": r.best and r.best["fitness"],
        "best_file": f"{BEST_DIR}/{r.cell['name']}.json" if r.best else None, "stop": sorted(r.es.stop()),
    } for r in sweep.runs]  # fmt: skip
    return {
        "name": cfg.name, "fingerprint": sweep.fingerprint, "seed": seed, "generations": sweep.generation,
        "runs": runs, "evaluations": evaluations, "failed_evaluations": sum(r.failed for r in sweep.runs),
        "wall_seconds": sweep.wall_seconds,
        "evaluations_per_second": evaluations / sweep.wall_seconds if sweep.wall_seconds > 0 else None,
        **measured_on(),
    }  # fmt: skip


def _check_objective(problem: dict, where: str) -> None:
    """Import the objective's two functions here first, so a wrong name fails before anything is written."""
    for key in ("evaluate", "space"):
        try:
            resolve_function(registry.resolve(key, problem[key]))
        except UserError as e:
            raise UserError(f"{where}: problem.{key}: {e}") from None


def run_sweep(config_path, out_dir, *, resume=False, workers=None, scheduler=None, seed=None, progress=True,
              scheduler_options=None) -> dict:  # fmt: skip
    """Run (or with ``resume`` continue) the sweep ``config_path`` into ``out_dir``; returns the summary.

    ``workers``: local worker processes (default os.cpu_count(); 1 = in-process); ``scheduler``: a Dask
    address ("tcp://host:port", "tls://host:port") or ``distributed.Client`` instead, connected with
    ``scheduler_options`` (``warpwalk.workers.DaskOptions``); ``seed``: sweep seed (default: the
    file's ``seed``). The out dir is locked (``warpwalk.files.dir_lock``) while the sweep writes
    there. With ``resume`` and nothing to resume (no checkpoint, no history) it starts afresh and
    says so on stderr. Writes nothing to stdout; the progress bar goes to stderr.
    """
    config_path, out = Path(config_path), Path(out_dir)
    cfg = load_sweep(config_path)
    seed = cfg.seed if seed is None else seed
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("{seed} must be an integer >= 0, got {value!r}", value=seed)
    resolved = resolved_config(cfg, seed)
    fp = fingerprint(resolved)
    cells = expand_grid(cfg)
    _check_objective(cfg.problem, str(config_path))
    restoring = check_out_dir(out, resume)  # checked again under the lock; nothing is written before
    if resume and not restoring:
        print(f"warpwalk: {out}: nothing to resume (no {CHECKPOINT}, no history); starting the sweep afresh",
              file=sys.stderr)  # fmt: skip
    fresh = None if restoring else SweepState(fp, _start_runs(cfg, cells, seed, str(config_path)))
    backend = open_backend(workers, scheduler, scheduler_options)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with dir_lock(out):
            if check_out_dir(out, resume) != restoring:
                raise InputError("{out}: changed by another process while this sweep started; choose another {out_dir}",
                                 out=out)  # fmt: skip
            if restoring:
                for d in (out, out / BEST_DIR):
                    remove_temporaries(d)  # of a write interrupted by a crash or kill -9
                sweep = restore(out, fp)
                os.truncate(out / HISTORY, sweep.history_bytes)
            else:
                sweep = fresh
                create_out_dir(out, config_path, resolved, fp, cells)
            _optimize(out, cfg, sweep, backend, progress)
            for run in sweep.runs:
                write_best(out, run)
            summary = _summary(cfg, sweep, seed)
            atomic_write_text(out / SUMMARY, jsonout.dumps(summary, indent=1))
    finally:
        backend.close()
    return summary


def _start_runs(cfg: SweepConfig, cells: list[dict], seed: int, where: str) -> list[Run]:
    """A new optimizer per cell, after checking that the batch fits in memory; space errors name ``where``."""
    try:
        return [Run.start(cfg, c, seed, len(cells)) for c in cells]
    except UserError as e:
        raise UserError(f"{where}: {e}") from None


def _optimize(out: Path, cfg: SweepConfig, sweep: SweepState, backend, progress: bool) -> None:
    """Generations until every run has stopped; history, checkpoint and improved bests after each."""
    t_session, evals_session = time.perf_counter(), 0
    with progress_bar(cfg, sweep, progress) as bar:
        while any(not r.done for r in sweep.runs):
            t0 = time.perf_counter()
            told = run_generation(sweep.runs, cfg, backend)
            sweep.generation += 1
            sweep.wall_seconds += time.perf_counter() - t0
            append_history(out, sweep, [line for _, line in told])
            write_checkpoint(out, sweep)
            for run, line in told:
                if run.best is not None and run.best["generation"] == line["generation"]:
                    write_best(out, run)
            evals_session += sum(len(line["fitness"]) for _, line in told)
            show_progress(bar, sweep, cfg, evals_session / (time.perf_counter() - t_session))
