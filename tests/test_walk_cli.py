"""``warpwalk walk`` end to end: JSON metrics, USD output, bad input."""

import json

import pytest

from support.cli import run_cli
from warpwalk.provenance import warp_version
from warpwalk.commands.walk import format_summary
from warpwalk.summary import CONVERGED_WINDOW

DOCUMENTED_KEYS = {
    "fell", "failed", "mean_speed", "speed_error", "steps", "unstable_steps", "max_stance_slip_m", "energy",
    "drag", "delta", "speed_window_s", "end_speed_error", "converged", "sim_seconds", "wall_seconds", "realtime_factor",
}  # fmt: skip


def test_walk_json_in_water_writes_usd(tmp_path):
    usd = tmp_path / "walk.usda"
    r = run_cli("walk", "--duration", "3", "--level", "0.5", "--speed", "0.5", "--usd", str(usd), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert DOCUMENTED_KEYS <= s.keys()
    assert s["sim_seconds"] == pytest.approx(3.0, abs=1e-3) and s["level"] == 0.5 and not s["fell"]
    assert s["drag"] > 0 and s["steps"] >= 3
    assert s["end_window_s"] == pytest.approx(1.0, abs=1e-3)  # 3 s walk, 2 s warm-up
    assert s["speed_window_s"] == pytest.approx(1.0, abs=1e-3)
    assert not s["converged"]  # too short a tail to call converged
    assert s["warp_version"] == warp_version() and s["warp_version"].count(".") == 2
    from pxr import Usd

    stage = Usd.Stage.Open(str(usd))
    assert stage.GetEndTimeCode() - stage.GetStartTimeCode() == pytest.approx(3.0 * 60, abs=1)


def test_walk_that_falls_before_the_end_window_reports_nothing_measured():
    # a 50 kg ball at 30 m/s (thrown at 4 s) knocks the character over, whatever the controller
    r = run_cli("walk", "--duration", "12", "--balls", "1", "--ball-mass", "50", "--ball-speed", "30", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["fell"] and s["fall_time"] < 12.0 - CONVERGED_WINDOW
    assert s["end_window_s"] is None and s["end_speed_error"] is None and s["converged"] is False
    text = format_summary(s)
    assert f"nothing measured in the last {CONVERGED_WINDOW:g} s" in text and "over the last 0.0 s" not in text


def test_walk_that_falls_within_its_warm_up_reports_no_speed():
    # maple syrup with the seed's drag (about 170 x water's) above the knees: the character falls within the
    # 2 s warm-up
    r = run_cli("walk", "--duration", "9", "--level", "0.8", "--liquid", "maple_syrup", "--drag-model", "seed", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["fell"] and s["fall_time"] < 2.0 and s["mean_speed"] is None and s["speed_error"] is None
    assert "speed: nothing measured (the walk ended within the controller's warm-up)" in format_summary(s)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--duration", "-1"], "duration"),
        (["--speed", "nan"], "speed"),
        (["--frobnicate"], "unrecognized"),
        (["--level", "0:0.2,x:0.8"], "level"),
        (["--liquid", "mercury_soup"], "mercury_soup"),
        (["--balls", "-2"], "balls"),
        (["--params", "no/such/file.json"], "no such file"),
        (["--usd", "out.obj"], "extension"),
        (["--window", "-1"], "--window"),
        (["--fps", "nan"], "--fps"),
        (["--fps", "4000"], "one frame per physics step"),
        (["--speed", "0.5"], "ends within its warm-up"),  # the 1 s walk
    ],
)
def test_bad_walk_input_one_line_exit_2(tmp_path, args, needle):
    r = run_cli("walk", "--duration", "1", *args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warpwalk: error:") and needle in lines[0], lines
    assert r.stdout == ""


def test_output_that_is_a_directory_is_refused_before_walking(tmp_path):
    (tmp_path / "walk.usda").mkdir()
    r = run_cli("walk", "--duration", "3", "--usd", str(tmp_path / "walk.usda"))
    assert r.returncode == 2 and r.stderr.strip() == f"warpwalk: error: {tmp_path / 'walk.usda'}: is a directory, expected a file name"
