"""``warpwalk calibrate``: the derived single-criterion sweep, norms = means of the optimized raw terms
at the runs' best candidates, resume, refusals."""

from __future__ import annotations

import contextlib
import io
import json
import os
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from support.cli import assert_one_line_error, run_main
from support.sweeps import tiny_sweep_toml
from warpwalk.commands import cli
from warpwalk.calibrate import CALIBRATION, NORMS_FILE, UNIT_WEIGHTS, calibration_norms, calibration_sweep
from warpwalk.objective import NORMED, NORMS
from warpwalk.replay import read_sweep_dir
from warpwalk.sweep import HISTORY, expand_grid, load_sweep, parse_sweep

# 2 levels x 3 single criteria = 6 runs x 4 candidates x 1 generation of 1.5 s walks
SWEEP = tiny_sweep_toml(levels=(0.25, 0.5), duration=1.5)


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    """(sweep file, out dir, printed JSON) of ``warpwalk calibrate --sweep F --out DIR --workers 1 --json``."""
    d = tmp_path_factory.mktemp("calibrate")
    (d / "sweep.toml").write_text(SWEEP)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = cli.main(["calibrate", "--sweep", str(d / "sweep.toml"), "--out", str(d / "out"), "--workers", "1",
                         "--json"])  # fmt: skip
    return d / "sweep.toml", d / "out", (code, printed.getvalue())


def test_calibration_sweep_is_the_grid_with_single_criteria(calibration):
    _, out, _ = calibration
    cells = expand_grid(load_sweep(out / CALIBRATION))
    assert {(c["level"], c["speed"], tuple(c["weights"])) for c in cells} == {
        (h, 0.7, tuple(w)) for h in (0.25, 0.5) for w in UNIT_WEIGHTS}  # fmt: skip
    assert len(cells) == 6 and (out / HISTORY).exists()


def test_dry_levels_get_no_drag_only_runs(tmp_path):
    """Without liquid the drag is 0 whatever the controller: no (0,0,1) run there; a grid without
    liquid gives the energy and accel norms only."""
    (tmp_path / "sweep.toml").write_text(tiny_sweep_toml(levels=(0.0, 0.5), duration=1.5))
    text = calibration_sweep(tmp_path / "sweep.toml", None, "calibration.toml")
    (tmp_path / CALIBRATION).write_text(text)
    cells = {(c["study"], c["level"], tuple(c["weights"])) for c in expand_grid(load_sweep(tmp_path / CALIBRATION))}
    assert cells == {("t", 0.5, tuple(w)) for w in UNIT_WEIGHTS} | {("t-dry", 0.0, tuple(w)) for w in UNIT_WEIGHTS[:2]}
    (tmp_path / "dry.toml").write_text(tiny_sweep_toml(levels=(0.0,), duration=1.5))
    code = cli.main(["calibrate", "--sweep", str(tmp_path / "dry.toml"), "--out", str(tmp_path / "out"),
                     "--workers", "1"])  # fmt: skip
    norms_text = (tmp_path / "out" / NORMS_FILE).read_text()
    assert code == 0 and set(tomllib.loads(norms_text)) == {"norm_energy", "norm_accel"}
    assert "# norm_drag: none (no liquid in the grid" in norms_text


def test_norms_are_the_mean_raw_terms_of_the_single_criterion_bests(calibration):
    _, out, (code, printed) = calibration
    assert code == 0
    runs, best = read_sweep_dir(out)
    norms = tomllib.loads((out / NORMS_FILE).read_text())
    assert json.loads(printed)["norms"] == norms and set(norms) == set(NORMS)
    for (norm, metric, term), unit in zip(NORMED, UNIT_WEIGHTS):
        values = [best[r["name"]].metrics[f"{metric}_per_s"] for r in runs if r["weights"] == unit]
        assert len(values) == 2 and norms[norm] == np.mean(values)
        for r in runs:  # the recorded raw terms are the normalized ones times the norm the sweep used
            m = best[r["name"]].metrics
            assert m[f"{metric}_per_s"] == pytest.approx(m[term] * NORMS[norm], rel=1e-12)


def test_resume_and_refusals(calibration, capsys):
    sweep, out, _ = calibration
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    args = ["calibrate", "--sweep", sweep, "--out", out, "--workers", "1"]
    assert_one_line_error(capsys, "already holds a calibration; pass --resume", *args)
    assert_one_line_error(capsys, "holds another calibration", *args, "--resume", "--generations", "2")
    assert_one_line_error(capsys, "--generations: must be >= 1", *args, "--generations", "0")
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    respelled = os.path.join(os.path.dirname(sweep), ".", os.path.basename(sweep))  # the same sweep file
    code, printed, _ = run_main(capsys, "calibrate", "--sweep", respelled, "--out", out, "--workers", "1", "--resume")
    # finished: nothing left to run, same norms
    assert code == 0 and printed.endswith(f"wrote {out / NORMS_FILE}\n") and "norm_energy = " in printed
    assert (out / HISTORY).read_bytes() == before[out / HISTORY]
    assert (out / NORMS_FILE).read_bytes() == before[out / NORMS_FILE]


ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "sweeps" / "paper.toml"


def _paper_calibration_sweep():
    """The single-criterion sweep warpwalk calibrate derives from the shipped paper.toml at its 100 generations."""
    return parse_sweep(tomllib.loads(calibration_sweep(PAPER, 100, "paper.toml")), "t")


def test_the_committed_calibration_of_the_seed_study():
    """docs/paper_study/calibration (warpwalk calibrate of configs/sweeps/paper.toml at its 100 generations):
    its norms.toml is calibration_norms of its best files, one run per single criterion and cell of the sweep,
    and paper.toml carries those constants (to 0.1). The calibration ran while paper.toml still had the
    12-generation constants, which its single-criterion runs carry along unused in their ranking."""
    d = ROOT / "docs" / "paper_study" / "calibration"
    norms = tomllib.loads((d / NORMS_FILE).read_text())
    assert calibration_norms(d)["norms"] == norms and set(norms) == set(NORMS)
    assert {k: v for k, v in load_sweep(PAPER).problem.items() if k in NORMS} == {k: round(v, 1) for k, v in norms.items()}
    derived = _paper_calibration_sweep()
    committed = load_sweep(d / CALIBRATION)
    assert {k: round(v, 1) for k, v in committed.problem.items() if k in NORMS} == {
        "norm_energy": 199.9, "norm_accel": 221.0, "norm_drag": 19.8}  # fmt: skip
    assert committed.problem | {k: derived.problem[k] for k in NORMS} == derived.problem
    assert replace(committed, problem=derived.problem) == derived and len(expand_grid(derived)) == 28


def test_the_committed_calibration_check_on_the_shipped_controller():
    """docs/paper_study/calibration_check (warpwalk calibrate of configs/sweeps/paper.toml as shipped, on the
    shipped controller, after the study): its norms.toml is calibration_norms of its best files."""
    d = ROOT / "docs" / "paper_study" / "calibration_check"
    assert calibration_norms(d)["norms"] == tomllib.loads((d / NORMS_FILE).read_text())
    assert load_sweep(d / CALIBRATION) == _paper_calibration_sweep()
