"""Best walks replayed (warpwalk.replay) and exported (``warpwalk export``), ``warpwalk walk --params``:
the replay reproduces the objective's walk, the USD files carry the run's metadata, and bad inputs are
one-line errors (exit 2) found before anything is simulated or written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from pxr import Usd

from support.cli import assert_one_line_error, no_simulation, run_main
from warpwalk.commands import cli
from warpwalk.commands import export as export_command
from warpwalk.commands import walk as walk_command
from warpwalk.liquid import load_liquid
from warpwalk.replay import load_params, read_sweep_dir, replay_walks

FPS = 30.0


def best_files(sweep: Path) -> list:
    runs, best = read_sweep_dir(sweep)
    return [best[r["name"]] for r in runs]


@pytest.fixture(scope="module")
def exported(tiny_sweep, tmp_path_factory):
    """``warpwalk export SWEEP --usd DIR --fps 30 --json``: (usd dir, printed summaries)."""
    usd = tmp_path_factory.mktemp("export") / "usd"
    summaries = export_command.run_export(cli.build_parser().parse_args(
        ["export", str(tiny_sweep), "--usd", str(usd), "--fps", str(FPS), "--json"]))  # fmt: skip
    return usd, summaries


def test_best_files_carry_the_objective_replay_settings(tiny_sweep):
    for f in best_files(tiny_sweep):
        assert f.replay == {"controller": None, "duration": 2.0, "warmup": 1.0, "manual_swing": True,
                            "density": 1000.0, "viscosity": 1.0}  # fmt: skip
        assert f.cell["speed"] == 0.7 and f.fitness is not None


def test_replay_reproduces_the_objective_walks(model, tiny_sweep):
    files = best_files(tiny_sweep)
    m = replay_walks(model, files).result.metrics
    for i, f in enumerate(files):
        assert m["mean_speed"][i] == f.metrics["mean_speed"]
        assert float(m["fell"][i]) == f.metrics["fell"] and float(m["unstable_steps"][i]) == f.metrics["unstable_steps"]
        assert m["max_stance_slip"][i] == f.metrics["max_slip_m"]
        window = f.replay["duration"] - f.replay["warmup"]
        assert m["energy"][i] / window == pytest.approx(f.metrics["energy_per_s"], rel=1e-12)


def test_export_writes_one_stage_per_run_with_its_metadata(tiny_sweep, exported):
    usd, summaries = exported
    files = best_files(tiny_sweep)
    assert sorted(p.name for p in usd.iterdir()) == sorted(f"{f.run}.usda" for f in files)
    for f, s in zip(files, summaries):
        assert s["usd"] == str(usd / f"{f.run}.usda") and s["run"] == f.run and s["fitness"] == f.fitness
        assert s["mean_speed"] == f.metrics["mean_speed"]  # the exported walk is the objective's
        stage = Usd.Stage.Open(s["usd"])
        assert stage.GetEndTimeCode() - stage.GetStartTimeCode() == 2.0 * FPS and stage.GetTimeCodesPerSecond() == FPS
        meta = stage.GetRootLayer().customLayerData
        assert meta["run"] == f.run and meta["fitness"] == f.fitness and meta["speed"] == 0.7
        assert meta["level"] == f.cell["level"] and meta["density"] == 1000.0 and meta["viscosity"] == 1.0
        assert list(meta["parameter_names"]) == f.names and list(meta["parameter_values"]) == f.values.tolist()
        assert meta["objective_metrics"]["mean_speed"] == f.metrics["mean_speed"]
        assert meta["params_file"] == str(f.path) and meta["warpwalk_version"]


def test_export_of_one_best_file_and_its_printed_line(tiny_sweep, tmp_path, capsys):
    f = best_files(tiny_sweep)[1]
    target = tmp_path / "walk.usdc"
    code, out, _ = run_main(capsys, "export", f.path, "--usd", target, "--fps", FPS)
    assert code == 0 and out.startswith(f"wrote {target}: {f.run}, ") and len(out.splitlines()) == 1
    stage = Usd.Stage.Open(str(target))  # keep: the stage owns its root layer
    assert stage.GetRootLayer().customLayerData["run"] == f.run


def test_walk_params_replays_the_best_walk_unless_told_otherwise(tiny_sweep, capsys):
    f = best_files(tiny_sweep)[1]
    code, out, _ = run_main(capsys, "walk", "--params", f.path, "--json")
    s = json.loads(out)
    assert code == 0 and s["mean_speed"] == f.metrics["mean_speed"]
    assert (s["level"], s["duration"], s["density"]) == (0.5, 2.0, 1000.0)
    code, out, _ = run_main(capsys, "walk", "--params", f.path, "--json", "--level", "0.25", "--duration", "1.5",
                            "--liquid", "olive_oil")  # fmt: skip
    s = json.loads(out)
    assert (s["level"], s["duration"], s["density"]) == (0.25, 1.5, load_liquid("olive_oil").density)  # given win


@pytest.mark.parametrize("case", ["missing", "empty dir", "bad config", "bad json", "bad values", "bad replay"])
def test_bad_sources_are_one_line_errors(tiny_sweep, tmp_path, capsys, monkeypatch, case):
    monkeypatch.setattr(export_command, "replay_walks", no_simulation)
    src = tmp_path / "src"
    best = json.loads(best_files(tiny_sweep)[0].path.read_text())
    if case == "empty dir":
        src.mkdir()
    elif case == "bad config":
        shutil.copytree(tiny_sweep, src)
        (src / "config.json").write_text('{"runs": [{"name": "x"}]}')
    elif case != "missing":
        broken = {"bad json": "{not json", "bad values": json.dumps({**best, "values": best["values"][:-1]}),
                  "bad replay": json.dumps({**best, "replay": {"duration": -1}})}  # fmt: skip
        src.write_text(broken[case])
    needle = {"missing": "no such file or directory", "empty dir": "not a sweep directory",
              "bad config": "config.json: 'runs' must be", "bad json": "not a parameter file",
              "bad values": "'values' must be 14 finite numbers", "bad replay": "replay.duration"}[case]  # fmt: skip
    before = sorted(tmp_path.rglob("*"))
    assert_one_line_error(capsys, needle, "export", src, "--usd", tmp_path / "out")
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("case", ["no parent", "usd is a file", "bad extension", "format with a file"])
def test_bad_outputs_fail_before_simulating(tiny_sweep, tmp_path, capsys, monkeypatch, case):
    monkeypatch.setattr(export_command, "replay_walks", no_simulation)
    (tmp_path / "a_file").write_text("x")
    f = best_files(tiny_sweep)[0].path
    argv, needle = {
        "no parent": ([tiny_sweep, "--usd", tmp_path / "no" / "usd"], "does not exist"),
        "usd is a file": ([tiny_sweep, "--usd", tmp_path / "a_file"], "not a directory"),
        "bad extension": ([f, "--usd", tmp_path / "walk.obj"], "unknown USD file extension"),
        "format with a file": ([f, "--usd", tmp_path / "walk.usda", "--format", "usdc"], "--format"),
    }[case]  # fmt: skip
    before = sorted(tmp_path.rglob("*"))
    assert_one_line_error(capsys, needle, "export", *argv)
    assert sorted(tmp_path.rglob("*")) == before


def test_walk_params_checks_the_file(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(walk_command, "run_walks", no_simulation)
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"names": ["root.x[0]"], "values": [0.1], "cell": {"speed": "fast", "level": 0.0}}))
    assert_one_line_error(capsys, "'cell' must be a table", "walk", "--params", p)
    p.write_text(json.dumps({"names": ["root.x[0]"], "values": [0.1], "replay": {"warmpu": 1.0}}))
    assert_one_line_error(capsys, "replay.warmpu: unknown key", "walk", "--params", p)


def test_params_without_a_cell_need_walk_params(tmp_path, capsys):
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"names": ["root.x[0]"], "values": [0.1]}))
    assert load_params(p).cell == {} and load_params(p).replay == {}
    assert_one_line_error(capsys, "use warpwalk walk --params", "export", p, "--usd", tmp_path / "w.usda")
