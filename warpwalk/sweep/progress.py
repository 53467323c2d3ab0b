"""The progress bar of a sweep: run-generations done / planned, the best fitness and the rate, on stderr."""

from __future__ import annotations

import sys

from tqdm import tqdm

from .persistence import SweepState
from .schema import SweepConfig


def progress_bar(cfg: SweepConfig, sweep: SweepState, enabled: bool) -> tqdm:
    """Run-generations done / planned, on stderr, only when enabled and stderr is a terminal."""
    done = sum(int(r.es.countiter) for r in sweep.runs)
    return tqdm(total=len(sweep.runs) * cfg.cma.max_generations, initial=done, desc=cfg.name, unit="run-gen",
                file=sys.stderr, disable=not (enabled and sys.stderr.isatty()), dynamic_ncols=True)  # fmt: skip


def show_progress(bar: tqdm, sweep: SweepState, cfg: SweepConfig, rate: float) -> None:
    """Update ``bar`` after a generation: its total (a stopped run counts its generations) and the rate [eval/s]."""
    active = sum(not r.done for r in sweep.runs)
    bests = [r.best["fitness"] for r in sweep.runs if r.best]
    best = f"{min(bests):.4g}" if bests else "-"
    bar.total = sum(int(r.es.countiter) if r.done else cfg.cma.max_generations for r in sweep.runs)
    bar.n = sum(int(r.es.countiter) for r in sweep.runs)
    bar.set_postfix_str(f"gen {sweep.generation} runs {active}/{len(sweep.runs)} best {best} {rate:.1f} eval/s")
