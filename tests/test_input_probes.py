"""What a careless or hostile user may type: every bad value, file or size is one line on stderr with
exit code 2, found before anything is simulated or written (a probe per case of the hardening table)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w

from warpwalk import registry
from warpwalk.commands import cli
from warpwalk.commands import walk as walk_command
from warpwalk.controller import default_controller_path

from support.cli import assert_one_line_error, no_simulation
from support.sweeps import TOY, tiny_sweep_toml, write

DEEP = 5000  # nesting depth beyond Python's recursion limit


@pytest.fixture
def no_walk(monkeypatch):
    monkeypatch.setattr(walk_command, "run_walks", no_simulation)


@pytest.mark.parametrize("args, needle", [
    (["--duration", "1e300"], "--duration: 1 walk(s) of 1e+300 s would need about"),
    (["--duration", "1e7", "--usd", "{tmp}/w.usda"], "--duration: 1 walk(s) of 1e+07 s at 60 fps would need about"),
    (["--speed", "1e300"], "--speed: 1e+300 m/s is outside -3 to 3 m/s"),
    (["--speed", "0"], "--speed: the desired speed must reach 0.05 m/s"),
    (["--speed", "0:0.2,10:9"], "--speed: 9 m/s is outside"),
    (["--level", "1e300"], "--level: 1e+300 m is outside 0 to 5 m"),
    (["--density", "1e300"], "--density: 1e+300 kg/m^3 is outside 0 to 14000 kg/m^3"),
    (["--viscosity", "1e9"], "--viscosity: 1e+09 x water is outside"),
    (["--ball-mass", "1e300"], "--ball-mass: 1e+300 kg is outside 0 to 50 kg"),
    (["--ball-speed", "400"], "--ball-speed: 400 m/s is outside"),
    (["--step-width", "3"], "--step-width: 3 m is outside"),
    (["--balls", "1000000"], "--balls: a walk of 3 s throws at most 0 (the first at 4 s, then one every 3 s)"),
    (["--balls", "4", "--duration", "10"], "--balls: a walk of 10 s throws at most 3"),
    (["--usd", "/proc/x.usda"], "/proc/x.usda: directory /proc is not writable"),
    (["--usd", "{tmp}/ok.usda", "--plot", "/proc/x.png"], "/proc/x.png: directory /proc is not writable"),
])  # fmt: skip
def test_bad_walk_values_fail_before_the_walk(tmp_path, capsys, no_walk, args, needle):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert_one_line_error(capsys, needle, "walk", "--duration", "3", *args)
    assert list(tmp_path.iterdir()) == []


def test_bench_batch_beyond_memory_is_refused(capsys):
    assert_one_line_error(capsys, "--candidates: 1e+09 walk(s) of 0.1 s would need about", "bench", "--candidates",
                          "16", "1000000000", "--no-mujoco")  # fmt: skip


def test_a_failed_plot_leaves_no_usd(tmp_path, capsys, monkeypatch):
    def full_disk(*_, **__):
        raise OSError(28, "No space left on device", str(tmp_path / "w.png"))

    monkeypatch.setattr(walk_command, "plot_walk", full_disk)
    assert_one_line_error(capsys, f"{tmp_path / 'w.png'}: No space left on device", "walk", "--duration", "2.5",
                          "--usd", tmp_path / "w.usda", "--plot", tmp_path / "w.png")  # fmt: skip
    assert list(tmp_path.iterdir()) == []  # the USD was written, then withdrawn with the plot


def deep_toml() -> str:
    return "x = " + "[" * DEEP + "]" * DEEP + "\n"


@pytest.mark.parametrize("command", ["optimize", "walk-config", "walk-params", "calibrate"])
def test_deeply_nested_files_are_one_line(tmp_path, capsys, no_walk, command):
    toml = tmp_path / "deep.toml"
    toml.write_text(deep_toml())
    params = tmp_path / "deep.json"
    params.write_text('{"names": ' + "[" * DEEP + "]" * DEEP + "}")
    argv = {"optimize": ["optimize", "--sweep", toml, "--out", tmp_path / "o"],
            "calibrate": ["calibrate", "--sweep", toml, "--out", tmp_path / "o"],
            "walk-config": ["walk", "--config", toml], "walk-params": ["walk", "--params", params]}[command]  # fmt: skip
    source = params if command == "walk-params" else toml
    assert_one_line_error(capsys, f"{source}: ", *argv)
    assert not (tmp_path / "o").exists()


def test_recursion_and_memory_errors_anywhere_are_one_line(monkeypatch, capsys):
    for error in (RecursionError("maximum recursion depth exceeded"), MemoryError()):
        def fail(args, error=error):
            raise error

        monkeypatch.setattr(walk_command, "run_walk_command", fail)
        assert_one_line_error(capsys, "warpwalk: error:", "walk")
        with pytest.raises(type(error)):  # --debug shows the traceback
            cli.main(["--debug", "walk"])


@pytest.mark.parametrize("key, value, needle", [
    ("evaluate", "builtins:print", "problem.evaluate: 'builtins:print' is not a registered objective"),
    ("space", "json:dumps", "problem.space: 'json:dumps' is not a registered parameter space"),
])  # fmt: skip
def test_unregistered_objectives_are_refused_before_anything_is_written(tmp_path, capsys, key, value, needle):
    config = write(tmp_path, TOY.replace(f'{key} = "sweep_toy:{key}"', f'{key} = "{value}"'))
    assert_one_line_error(capsys, needle, "optimize", "--sweep", config, "--out", tmp_path / "out", "--workers", "1")
    assert not (tmp_path / "out").exists()


def test_registered_names_and_their_targets_resolve():
    assert registry.resolve("evaluate", "walking") == "warpwalk.objective:evaluate"
    assert registry.resolve("evaluate", "warpwalk.objective:evaluate") == "warpwalk.objective:evaluate"
    assert registry.resolve("space", "toy") == "sweep_toy:space"  # an entry point (tests/sweep_toy-0.dist-info)
    assert registry.registered("evaluate")["tuning"] == "warpwalk.tuning:evaluate"


def sweep_problem(tmp_path, **problem) -> Path:
    """The tiny walking sweep with ``problem`` entries added to its [problem] table."""
    raw = tomllib.loads(tiny_sweep_toml())
    raw["problem"].update(problem)
    return write(tmp_path, tomli_w.dumps(raw), "walk.toml")


@pytest.mark.parametrize("problem, needle", [
    ({"duration": 1e7}, "problem.duration: 1 walk(s) of 1e+07 s would need about"),
    ({"durration": 10.0}, "problem.durration: unknown key for this objective"),
    ({"density": 1e300}, "problem.density: 1e+300 kg/m^3 is outside"),
])  # fmt: skip
def test_walking_problem_values_are_checked_before_anything_is_written(tmp_path, capsys, problem, needle):
    config = sweep_problem(tmp_path, **problem)
    assert_one_line_error(capsys, needle, "optimize", "--sweep", config, "--out", tmp_path / "out", "--workers", "1")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("old, new, needle", [
    ("levels = [0.0, 0.5]", "levels = [1e300]", "study[0].levels: 1e+300 m is outside 0 to 5 m"),
    ("speeds = [0.7]", "speeds = [40.0]", "study[0].speeds: 40 m/s is outside"),
])  # fmt: skip
def test_sweep_grid_values_are_checked(tmp_path, capsys, old, new, needle):
    config = write(tmp_path, TOY.replace(old, new))
    assert_one_line_error(capsys, needle, "optimize", "--sweep", config, "--out", tmp_path / "out")


@pytest.mark.parametrize("text, needle", [
    ('{"names": ["root.x[0]"], "names": ["root.x[1]"], "values": [0.1]}', "duplicate key 'names'"),
    ('{"names": ["root.x[0]", "root.x[0]"], "values": [0.1, 0.2]}', "parameter 'root.x[0]' is given more than once"),
    ('{"names": ["root.x[0]"], "values": [true]}', "'values' must be 1 finite numbers (not true/false)"),
    ('{"names": ["root.x[0]"], "values": [0.1], "replay": {"duration": 1e300}}',
     "--duration: 1 walk(s) of 1e+300 s would need about"),
    ('{"names": ["root.x[0]"], "values": [0.1], "cell": {"speed": 0.7, "level": 1e300}}', "'cell' must be a table"),
])  # fmt: skip
def test_bad_parameter_files_are_refused(tmp_path, capsys, no_walk, text, needle):
    p = tmp_path / "p.json"
    p.write_text(text)
    assert_one_line_error(capsys, needle, "walk", "--params", p)


@pytest.mark.parametrize("old, new, needle", [
    ("lKnee = {", "# lKnee = {", "gains.lKnee: missing"),
    ("delta_max = 0.25", "delta_max = -0.09", "learning.delta_max: must be > 0"),
    ("delta_rate = 0.02", "delta_rate = 0", "learning.delta_rate: must be > 0"),
    ("pelvis_height = 0.5", "pelvis_height = -1", "fall.pelvis_height: must be > 0 m"),
])  # fmt: skip
def test_bad_controller_files_are_refused(tmp_path, capsys, no_walk, old, new, needle):
    text = default_controller_path().read_text()
    assert old in text
    p = tmp_path / "c.toml"
    p.write_text(text.replace(old, new, 1))
    assert_one_line_error(capsys, needle, "walk", "--config", p)


def test_help_and_argument_errors_do_not_import_warp():
    code = ("import sys, contextlib, io\nfrom warpwalk.commands import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n        cli.main(['--help'])\n    except SystemExit:\n        pass\n"
            "with contextlib.redirect_stderr(io.StringIO()):\n"
            "    assert cli.main(['walk', '--frobnicate']) == 2\n"
            "    assert cli.main(['optimize', '--sweep']) == 2\n"
            "print(sorted(m for m in ('warp', 'cma', 'pxr', 'matplotlib', 'numpy') if m in sys.modules))")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_public_names_resolve_lazily_to_the_api():
    code = ("import warpwalk as ww, warpwalk.simulate, warpwalk.bench\n"
            "assert callable(ww.simulate) and ww.simulate.__module__ == 'warpwalk.simulate'\n"
            "assert all(hasattr(ww, n) for n in ww.__all__) and ww.__version__\n"
            "print('ok')")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_a_refused_calibration_leaves_nothing(tmp_path, capsys):
    config = sweep_problem(tmp_path, durration=10.0)
    assert_one_line_error(capsys, "problem.durration: unknown key", "calibrate", "--sweep", config, "--out",
                          tmp_path / "cal", "--workers", "1")  # fmt: skip
    assert not (tmp_path / "cal").exists()
