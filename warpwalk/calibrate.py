"""``warpwalk calibrate``: the objective's normalization constants by the seed's procedure (SPEC 7),
instead of the cheap default ``warpwalk.objective.NORMS``.

The sweep's grid is run again with each study's weights replaced by the single criteria (1,0,0),
(0,1,0) and (0,0,1) (at level 0, where the drag is 0, only the first two): ``DIR/calibration.toml``,
run into DIR by the sweep engine (resumable with ``resume``). Each constant is then the mean, over
the runs that optimize its term alone, of that term's raw value per second of the evaluation window
at the run's best candidate (the objective's ``<metric>_per_s`` metrics). ``DIR/norms.toml`` holds
the constants, to be pasted into a sweep's ``[problem]`` table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import tomli_w

from .errors import InputError, UserError
from .files import LOCK_FILE, atomic_write_text, dir_lock
from .objective import NORMED
from .replay import read_sweep_dir
from .sweep import HISTORY, parse_sweep, run_sweep
from .tomlconfig import read_toml

UNIT_WEIGHTS = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])  # (alpha, beta, gamma): one term each
CALIBRATION, NORMS_FILE = "calibration.toml", "norms.toml"
UNITS = {"energy": "N m", "accel": "rad/s^2", "drag": "N m"}  # of each term per second


def calibration_sweep(sweep, generations: int | None, where: str) -> str:
    """Text of the single-criterion sweep derived from the sweep file ``sweep`` (checked, errors
    naming ``where``): name + "-calibration", unit weights, ``generations`` if given. Without liquid
    (level 0) the drag is 0 whatever the controller, so a study's dry levels get a study of their
    own, ``<name>-dry``, without the drag-only runs."""
    raw = read_toml(sweep)
    parse_sweep(raw, str(sweep))
    raw["name"] = f"{raw['name']}-calibration"
    studies = []
    for study in raw["study"]:
        wet = [h for h in study["levels"] if h > 0]
        dry = [h for h in study["levels"] if h <= 0]
        if wet:
            studies.append({**study, "levels": wet, "weights": [list(w) for w in UNIT_WEIGHTS]})
        if dry:
            studies.append({**study, "name": f"{study['name']}-dry", "levels": dry,
                            "weights": [list(w) for w in UNIT_WEIGHTS[:2]]})  # fmt: skip
    raw["study"] = studies
    if generations is not None:
        raw["cma"]["max_generations"] = generations
    parse_sweep(raw, where)
    return (f"# Single-criterion runs of {sweep} for warpwalk calibrate: each study's weights replaced by "
            "(1,0,0), (0,1,0), (0,0,1); no (0,0,1) runs at level 0, where the drag is 0.\n" + tomli_w.dumps(raw))  # fmt: skip


def calibration_norms(out) -> dict:
    """Norms from the finished calibration in ``out``: "norms" {norm_energy, norm_accel, norm_drag}
    (no norm_drag for a grid without liquid), "runs" {norm: runs averaged}, "penalized" (runs whose
    best walk missed the speed or balance test)."""
    runs, best = read_sweep_dir(out)
    norms, counts = {}, {}
    for (norm, metric, _), unit in zip(NORMED, UNIT_WEIGHTS):
        planned = [r for r in runs if r["weights"] == unit]
        if not planned:  # a grid without liquid has no drag-only runs (see calibration_sweep)
            continue
        files = [best[r["name"]] for r in planned if r["name"] in best]
        if not files:
            raise UserError(f"{out}: no run optimizing {metric} alone has a best candidate yet")
        values = [f.metrics.get(f"{metric}_per_s") for f in files]
        for f, v in zip(files, values):
            if v is None:
                raise UserError(f"{f.path}: no metric {metric}_per_s (the objective must record it)")
        norms[norm], counts[norm] = float(np.mean(values)), len(values)
        if norms[norm] <= 0:
            raise UserError(f"{out}: {metric} is 0 in every run optimizing it alone; cannot normalize")
    penalized = sorted(f.run for f in best.values() if f.metrics.get("f_speed") or f.metrics.get("f_balance"))
    return {"norms": norms, "runs": counts, "penalized": penalized}


def calibrate(sweep, out, *, generations=None, resume=False, workers=None, scheduler=None, progress=True,
              scheduler_options=None) -> dict:  # fmt: skip
    """Run the calibration of the sweep file ``sweep`` into ``out`` and write ``out/norms.toml``; returns
    ``calibration_norms`` plus the paths ("calibration", "norms_file") and the norms file's "text"."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a directory")
    config = out / CALIBRATION
    text = calibration_sweep(sweep, generations, str(config))
    if (out / HISTORY).exists():
        if not resume:
            raise InputError("{path}: already holds a calibration; pass {resume} to continue it or choose another {out}",
                             path=out)  # fmt: skip
        # the first line names the sweep as it was given; the runs below it must be the same
        if not config.is_file() or config.read_text().split("\n", 1)[-1] != text.split("\n", 1)[-1]:
            raise InputError("{path}: holds another calibration (other {sweep} or {generations}); resume with the "
                             "original ones or choose another {out}", path=out)  # fmt: skip
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    with dir_lock(out):  # a second calibration into the same DIR stops here (run_sweep holds it too)
        fresh = not (out / HISTORY).exists()
        if fresh:
            atomic_write_text(config, text)
        try:
            run_sweep(config, out, resume=resume, workers=workers, scheduler=scheduler, progress=progress,
                      scheduler_options=scheduler_options)  # fmt: skip
        except BaseException:
            if fresh and not (out / HISTORY).exists():  # refused before it started: leave nothing behind
                config.unlink(missing_ok=True)
                if created and {p.name for p in out.iterdir()} == {LOCK_FILE}:
                    (out / LOCK_FILE).unlink()
                    out.rmdir()
            raise
        result = calibration_norms(out)
        lines = [f"# Normalization constants of the objective (SPEC 7), per second of the evaluation window, by warpwalk "
                 f"calibrate: the mean over the single-criterion runs of {config} of each term at the runs' best "
                 f"candidates ({', '.join(f'{m}: {UNITS[m]}' for _, m, _ in NORMED)}).",
                 f"# {len(result['penalized'])} of {sum(result['runs'].values())} runs' best walks missed the speed or "
                 "balance test (more generations give better constants).",
                 *[f"# {n}: none (no liquid in the grid; the objective keeps its default)" for n, _, _ in NORMED
                   if n not in result["norms"]],
                 "# Paste into a sweep's [problem] table."]  # fmt: skip
        norms_text = "\n".join(lines) + "\n" + tomli_w.dumps(result["norms"])
        atomic_write_text(out / NORMS_FILE, norms_text)
    return {**result, "calibration": str(config), "norms_file": str(out / NORMS_FILE), "text": norms_text}
