"""Sweep engine (SPEC section 7) on the toy objective of sweep_toy.py: config and grid
validation, CMA-ES progress, failed candidates, bitwise-equal results across backends,
resume after kill -9, interrupted checkpoint writes, refused checkpoints."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sweep_toy
from support.cli import run_main
from support.sweeps import TESTS, TOY, results, snapshot, write
from warpwalk import files
from warpwalk.commands.options import options_named
from warpwalk.provenance import warp_version
from warpwalk.errors import UserError
from warpwalk.sweep import (
    CHECKPOINT,
    FAILED_FITNESS,
    HISTORY,
    expand_grid,
    load_sweep,
    penalize,
    read_checkpoint,
    run_sweep,
)
from warpwalk.workers import DaskBackend, InProcessBackend, ProcessPoolBackend, open_backend, row_slices

SWEEPS = TESTS.parent / "configs" / "sweeps"
PROBLEM = {"dims": 4, "nan_above": 1.0}


def history(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / HISTORY).read_text().splitlines()]


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed", reason="needs the 'dask' extra")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


# --- config and grid ---------------------------------------------------------------------------


def test_grid_expansion_order_names_and_cells(tmp_path):
    two = TOY.replace("seeds = [1]", 'seeds = [1, 2]\n\n[[study]]\nname = "u"\nlevels = [1.0]\n'
                      "speeds = [0.3, 0.7]\nweights = [[2.0, 8.0, 1.0]]")  # fmt: skip
    cells = expand_grid(load_sweep(write(tmp_path, two)))
    assert [(c["study"], c["level"], c["speed"], c["seed"]) for c in cells] == [
        ("t", 0.0, 0.7, 1), ("t", 0.0, 0.7, 2), ("t", 0.5, 0.7, 1), ("t", 0.5, 0.7, 2),
        ("u", 1.0, 0.3, 0), ("u", 1.0, 0.7, 0)]  # fmt: skip
    assert [c["run"] for c in cells] == list(range(6))
    assert len({c["name"] for c in cells}) == 6
    assert cells[4]["weights"] == [2.0, 8.0, 1.0] and cells[4]["name"] == "u_L1.0_V0.3_w2.0-8.0-1.0_s0"


def test_shipped_sweeps_load():
    quick = load_sweep(SWEEPS / "quick.toml")
    assert len(expand_grid(quick)) == 2 and quick.problem["evaluate"] == "warpwalk.objective:evaluate"
    cells = expand_grid(load_sweep(SWEEPS / "paper.toml"))
    at = {(tuple(c["weights"]), c["speed"]) for c in cells}
    assert len(cells) == 20 and at == {((2.0, 8.0, 1.0), 0.7), ((3.0, 6.0, 1.0), 0.7), ((4.0, 5.0, 1.0), 0.7),
                                       ((3.0, 6.0, 1.0), 0.3)}  # fmt: skip
    assert {c["level"] for c in cells} == {0.0, 0.25, 0.5, 0.75, 1.0}
    # the study's supplements: paper.toml's budget and normalization (paper_deep's initial step halved, its
    # header says why); 20 s walks at 0.75 and 1 m
    paper = load_sweep(SWEEPS / "paper.toml")
    norms = {k: v for k, v in paper.problem.items() if k.startswith("norm_")}
    for name, duration, levels in (("paper_deep.toml", 20.0, {0.75, 1.0}), ("paper_criteria.toml", 10.0, {0.25, 0.5}),
                                   ("paper_criteria_deep.toml", 20.0, {0.75}), ("paper_prose_weights.toml", 10.0, {0.25, 0.5}),
                                   ("paper_mid.toml", 20.0, {0.0, 0.25, 0.5, 0.75, 1.0})):
        sweep = load_sweep(SWEEPS / name)
        cma = dataclasses.replace(paper.cma, sigma0=paper.cma.sigma0 / 2) if name == "paper_deep.toml" else paper.cma
        assert sweep.cma == cma and {k: sweep.problem[k] for k in norms} == norms, name
        assert sweep.problem["duration"] == duration and {c["level"] for c in expand_grid(sweep)} == levels, name
    # the 0.5 m/s row of the combined controller: f(3,6,1) only
    assert {(tuple(c["weights"]), c["speed"]) for c in expand_grid(load_sweep(SWEEPS / "paper_mid.toml"))} == {((3.0, 6.0, 1.0), 0.5)}


def test_the_committed_study_ran_the_shipped_sweep_files():
    """Each sweep of the seed's study under docs/paper_study/sweeps ran configs/sweeps/<its name>.toml as
    shipped (grid, budget, walks, normalization), so rerunning that file reproduces it."""
    study = SWEEPS.parents[1] / "docs" / "paper_study" / "sweeps"
    names = sorted(p.name for p in study.iterdir())
    assert names == ["paper", "paper_criteria", "paper_criteria_deep", "paper_deep", "paper_mid", "paper_prose_weights"]
    for name in names:
        assert load_sweep(study / name / "config.toml") == load_sweep(SWEEPS / f"{name}.toml"), name


def test_problem_defaults_to_the_walking_objective(tmp_path):
    text = TOY.replace('evaluate = "sweep_toy:evaluate"\nspace = "sweep_toy:space"\n', "")
    problem = load_sweep(write(tmp_path, text)).problem
    assert problem == {"evaluate": "warpwalk.objective:evaluate", "space": "warpwalk.objective:space",
                       "dims": 4, "nan_above": 1.0}  # fmt: skip


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ("popsize = 8", "popsiz = 8", "cma.popsiz: unknown key"),
        ("popsize = 8", "popsize = 1", "cma.popsize: must be >= 2"),
        ("popsize = 8", "popsize = 8.5", "cma.popsize: must be an integer"),
        ("max_generations = 10", "max_generations = 0", "cma.max_generations"),
        ("max_generations = 10", "max_generations = 10\nsigma0 = 2.0", "cma.sigma0"),
        ("levels = [0.0, 0.5]", "levels = [-0.5]", "study[0].levels: must be >= 0"),
        ("levels = [0.0, 0.5]", "levels = [0.5, 0.5]", "study[0].levels: has duplicate"),
        ("levels = [0.0, 0.5]", "levels = []", "study[0].levels: must not be empty"),
        ("[[3.0, 6.0, 1.0]]", "[[3.0, 6.0]]", "study[0].weights[0]: must have 3 entries"),
        ("[cma]\npopsize = 8\nmax_generations = 10\n", "", "cma: missing required key"),
        ('evaluate = "sweep_toy:evaluate"', "evaluate = 3", "problem.evaluate: must be a string"),
        ('evaluate = "sweep_toy:evaluate"', 'evaluate = "sweep_toy.evaluate"', "problem.evaluate"),
        ("dims = 4", "dims = 4\nwhen = 2024-01-01", "problem.when"),
        ("seeds = [1]", 'seeds = [1]\n[[study]]\nname = "v"\nlevels = [0.5]\nspeeds = [0.7]\n'
         "weights = [[3.0, 6.0, 1.0]]\nseeds = [1]", "study: run v_L0.5_V0.7_w3.0-6.0-1.0_s1 repeats run t_L0.5"),
    ],
)  # fmt: skip
def test_bad_sweep_config_names_file_and_key(tmp_path, old, new, needle):
    assert old in TOY
    bad = write(tmp_path, TOY.replace(old, new), "bad.toml")
    with pytest.raises(UserError) as e:
        load_sweep(bad)
    msg = str(e.value)
    assert msg.startswith(f"{bad}: ") and needle in msg and "\n" not in msg


def test_bad_seed_workers_or_objective_are_user_errors(tmp_path, toy_config):
    with pytest.raises(UserError, match="--seed"), options_named():
        run_sweep(toy_config, tmp_path / "a", seed=-1, progress=False)
    with pytest.raises(UserError, match="--workers"), options_named():
        run_sweep(toy_config, tmp_path / "b", workers=0, progress=False)
    bad = write(tmp_path, TOY.replace('"sweep_toy:evaluate"', '"sweep_toy:evaluat"'), "bad.toml")
    with pytest.raises(UserError, match=r"bad.toml: problem.evaluate: 'sweep_toy:evaluat' is not a registered"):
        run_sweep(bad, tmp_path / "c", workers=1, progress=False)
    assert not any((tmp_path / d).exists() for d in "abc")


# --- optimization --------------------------------------------------------------------------------


def test_penalize_replaces_failed_fitness():
    told = penalize(np.array([1.5, np.nan, np.inf, -np.inf, -2.0]))
    assert told.tolist() == [1.5, FAILED_FITNESS, FAILED_FITNESS, FAILED_FITNESS, -2.0]


def test_toy_sweep_improves_survives_failures_and_writes_outputs(reference, capsys):
    lines = history(reference)
    assert len(lines) == 2 * 10 and [ln["generation"] for ln in lines[:4]] == [1, 1, 2, 2]
    for run in (0, 1):
        best = [ln["best"] for ln in lines if ln["run"] == run]
        assert all(b1 <= b0 for b0, b1 in zip(best, best[1:])) and best[-1] < best[0]
        median = [np.median(penalize(np.array(ln["fitness"], dtype=float))) for ln in lines if ln["run"] == run]
        assert median[-1] < 0.6 * median[0]  # the population moves, not just a lucky sample
    failed = [ln for ln in lines if ln["failed"]]
    assert failed and all(None in ln["fitness"] for ln in failed)  # NaN region hit, CMA-ES went on
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["failed_evaluations"] == sum(ln["failed"] for ln in lines) > 0
    assert summary["evaluations"] == 2 * 10 * 8 and summary["evaluations_per_second"] > 0
    for r in summary["runs"]:
        best = json.loads((reference / r["best_file"]).read_text())
        assert best["names"] == ["x0", "x1", "x2", "x3"] and len(best["values"]) == 4
        last = lines[-2 + r["cell"]["run"]]
        assert best["cell"] == r["cell"] and best["fitness"] == r["best_fitness"] == last["best"]
        [again] = sweep_toy.evaluate(PROBLEM, [best["cell"]], np.array([best["values"]]))
        assert again == {"fitness": best["fitness"], **best["metrics"]}  # the stored values give the stored fitness
        assert r["stop"] == ["maxiter"] and r["generations"] == 10
    assert json.loads((reference / "config.json").read_text())["fingerprint"] == summary["fingerprint"]
    assert (reference / "config.toml").read_text() == TOY
    assert capsys.readouterr().out == ""


def test_console_names_failed_simulations_and_the_warp_version(toy_config, reference, tmp_path, capsys):
    code, out, _ = run_main(capsys, "optimize", "--sweep", toy_config, "--out", tmp_path / "out", "--workers", "1")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert code == 0 and results(tmp_path / "out") == results(reference)
    assert summary["warp_version"] == warp_version() and summary["cpu"] and summary["cpu_count"] >= 1
    head, *runs = out.splitlines()
    assert f"{summary['evaluations']} evaluations, {summary['failed_evaluations']} failed (non-finite state" in head
    assert head.endswith(f"; warp-lang {warp_version()}")
    assert len(runs) == 2 and any(r["failed"] for r in summary["runs"])
    for r, line in zip(summary["runs"], runs):
        assert (f"; {r['failed']} of {r['evaluations']} evaluations failed" in line) == (r["failed"] > 0), line


def test_other_seed_other_result(toy_config, reference, tmp_path):
    run_sweep(toy_config, tmp_path / "out", workers=1, seed=4, progress=False)
    assert results(tmp_path / "out") != results(reference)


# --- backends ------------------------------------------------------------------------------------


def test_row_slices_are_contiguous_and_balanced():
    assert row_slices(7, 3) == [slice(0, 2), slice(2, 5), slice(5, 7)]
    assert row_slices(2, 5) == [slice(0, 1), slice(1, 2)]


def _whoami(backend, n=5, meet=None):
    """Evaluate rows on ``backend`` (then closed): the process ids and WARPWALK_THREADS values seen.
    ``meet`` = [directory, workers]: each slice waits for the others (sweep_toy.whoami)."""
    X = np.arange(n, dtype=np.float64)[:, None] + 0.25
    try:
        rows = backend.evaluate("sweep_toy:whoami", {"meet": meet} if meet else {}, [{}] * n, X)
    finally:
        backend.close()
    assert [r["fitness"] for r in rows] == X[:, 0].tolist()  # reassembled in row order
    return {r["pid"] for r in rows}, {r["threads"] for r in rows}


def test_in_process_backend_leaves_the_environment_alone():
    pids, threads = _whoami(InProcessBackend())
    assert pids == {os.getpid()} and threads == {float(os.environ.get("WARPWALK_THREADS", "-1"))}


def test_process_pool_slices_rows_over_single_threaded_workers(tmp_path):
    pids, threads = _whoami(ProcessPoolBackend(2), meet=[str(tmp_path), 2])
    assert len(pids) == 2 and os.getpid() not in pids and threads == {1.0}


def test_dask_slices_rows_over_single_threaded_workers(dask_cluster, tmp_path):
    pids, threads = _whoami(DaskBackend(dask_cluster.scheduler_address), meet=[str(tmp_path), 2])
    assert len(pids) == 2 and os.getpid() not in pids and threads == {1.0}


def test_dask_retries_the_slice_of_a_lost_worker(dask_cluster, tmp_path):
    dask = DaskBackend(dask_cluster.scheduler_address)
    try:
        X = np.arange(4, dtype=np.float64)[:, None]
        rows = dask.evaluate("sweep_toy:die_once", {"marker": str(tmp_path / "died")}, [{}] * 4, X)
    finally:
        dask.close()
    assert (tmp_path / "died").exists() and [r["fitness"] for r in rows] == X[:, 0].tolist()


def test_backend_choice_errors(monkeypatch):
    with pytest.raises(UserError, match="exclusive"):
        open_backend(workers=2, scheduler="tcp://127.0.0.1:8786")
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if dask were not installed
    with pytest.raises(UserError, match=r"pip install warpwalk\[dask\]"):
        open_backend(scheduler="tcp://127.0.0.1:8786")


def test_two_worker_processes_match_in_process_bitwise(toy_config, reference, tmp_path):
    run_sweep(toy_config, tmp_path / "out", workers=2, progress=False)
    assert results(tmp_path / "out") == results(reference)


def test_dask_matches_in_process_bitwise(toy_config, reference, tmp_path, dask_cluster):
    run_sweep(toy_config, tmp_path / "out", scheduler=dask_cluster.scheduler_address, progress=False)
    assert results(tmp_path / "out") == results(reference)


# --- checkpoints ---------------------------------------------------------------------------------


def test_resume_after_kill_9_gives_the_uninterrupted_result(toy_config, reference, tmp_path):
    out = tmp_path / "out"
    code = f"import sys; sys.path.insert(0, {str(TESTS)!r}); from warpwalk.sweep import run_sweep; " \
           f"run_sweep({str(toy_config)!r}, {str(out)!r}, workers=1, progress=False)"  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, "SWEEP_TOY_SLEEP": "0.15"})
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        if (out / CHECKPOINT).exists() and read_checkpoint(out)["generation"] >= 2:
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.01)
    assert proc.wait() == -signal.SIGKILL, "the sweep ended before it could be killed"
    assert 2 <= read_checkpoint(out)["generation"] < 10
    with pytest.raises(UserError, match="--resume"), options_named():
        run_sweep(toy_config, out, workers=1, progress=False)
    summary = run_sweep(toy_config, out, resume=True, workers=1, progress=False)
    assert summary["generations"] == 10 and summary["evaluations"] == 2 * 10 * 8
    assert results(out) == results(reference)


def test_interrupted_checkpoint_write_keeps_the_previous_one(toy_config, reference, tmp_path, monkeypatch):
    out = tmp_path / "out"
    replace, writes = os.replace, []

    def failing_replace(src, dst):
        if Path(dst).name == CHECKPOINT:
            writes.append(dst)
            if len(writes) == 3:
                raise OSError("disk gone")
        replace(src, dst)

    monkeypatch.setattr(files.os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk gone"):
        run_sweep(toy_config, out, workers=1, progress=False)
    monkeypatch.undo()
    assert read_checkpoint(out)["generation"] == 2
    assert len(history(out)) == 3 * 2  # generation 3's lines were written, not covered by the checkpoint
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []  # temp file removed
    # temporary files as left by a kill -9 mid-write (mkstemp names): removed by the resume
    (out / f".{CHECKPOINT}.k1ll9xab.pkl").write_bytes(b"half a checkpoint")
    best = next((out / "best").iterdir())
    (best.parent / f".{best.name}.k1ll9xcd.json").write_bytes(b'{"names": [')
    run_sweep(toy_config, out, resume=True, workers=1, progress=False)
    assert results(out) == results(reference)
    assert [p for p in out.rglob(".*") if p.is_file()] == []


def _refused(out: Path, config: Path, match: str, **kw):
    before = snapshot(out)
    with pytest.raises(UserError, match=match) as e, options_named():
        run_sweep(config, out, workers=1, progress=False, **kw)
    assert "\n" not in str(e.value)
    assert snapshot(out) == before  # nothing touched


def test_corrupt_foreign_or_mismatched_checkpoints_are_refused(toy_config, reference, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(reference, out)
    _refused(out, toy_config, r"already holds a sweep; pass --resume")
    other = write(tmp_path, TOY.replace("popsize = 8", "popsize = 6"), "other.toml")
    _refused(out, other, "different sweep", resume=True)
    _refused(out, toy_config, "different sweep config or --seed", resume=True, seed=5)
    good = (out / CHECKPOINT).read_bytes()
    (out / CHECKPOINT).write_bytes(good[: len(good) // 2])
    _refused(out, toy_config, "corrupt checkpoint", resume=True)
    (out / CHECKPOINT).write_bytes(b"not a pickle at all")
    _refused(out, toy_config, "corrupt checkpoint", resume=True)
    (out / CHECKPOINT).write_bytes(good)
    (out / HISTORY).write_bytes((out / HISTORY).read_bytes().replace(b'"failed": 0', b'"failed": 9', 1))
    _refused(out, toy_config, "does not match", resume=True)
    shutil.copyfile(reference / HISTORY, out / HISTORY)
    run_sweep(toy_config, out, resume=True, workers=1, progress=False)  # finished sweep: nothing left to do
    assert results(out) == results(reference)
