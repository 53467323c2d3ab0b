"""Gait traits (warpwalk.gait) against synthetic recordings built here with known traits, and on a real walk."""

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from support.quaternions import qmul, quat_exp
from warpwalk.gait import GAIT_TRAITS, TRAITS, gait_traits, walk_traits, window_steps
from warpwalk.liquid import LiquidSchedule
from warpwalk.recording import Recording
from warpwalk.walk import CommandSchedule, WalkResult, run_walks

NAMES = ["pelvis", "torso", "lLowerLeg", "lFoot", "rLowerLeg", "rFoot"]
FPS = 100
STEP = 50  # frames per step (0.5 s)
FRAMES = 8 * STEP + 1  # 4 s, the last frame a stance swap
WARMUP = 1.0  # s: the window holds steps 2..7
YAW = 0.3  # rad about y: the walk's heading, (sin, cos) in (x, z)
SPEED = 1.0  # m/s of the pelvis along the heading
FOOT_Y = 0.03  # m: a foot's COM on the ground
LIFT = (0.2, 0.3)  # m above FOOT_Y: swing heights of even and odd steps
BOW = 0.04  # m: lateral bow of the swing path at mid-swing
SHANK_MID = math.radians(30)  # swing shank pitch at mid-swing (knee ahead of ankle: tibia angle 60 deg)
SHANK_RATE = math.radians(40)  # its change per unit of the step's progress (mid-swing alone must be read)
STANCE_SHANK = math.radians(-5)
TORSO = math.radians(10)


def pitched(angle):
    """(w, x, y, z) of the heading's yaw, then a pitch ``angle`` [rad] about the body's x (y tilts to the heading)."""
    return qmul(quat_exp([0.0, YAW, 0.0]), quat_exp([angle, 0.0, 0.0]))


def synthetic(level=0.3, stance=None, bow=BOW, torso=TORSO):
    """A recording of a walk with the traits above: steps of 0.5 s, stance 0 (right foot swings) first;
    the swing foot on a parabola of height LIFT[step % 2] and a lateral parabola of height ``bow`` [m],
    from its lift-off point to a point 0.5 m ahead; its shank pitched SHANK_MID at mid-swing; the torso
    pitched ``torso`` [rad]; the liquid's surface at ``level`` [m]."""
    k = np.arange(FRAMES)
    j, s = k // STEP, (k % STEP) / STEP
    stance = (j % 2) if stance is None else stance
    ahead = np.array([math.sin(YAW), 0.0, math.cos(YAW)])
    side = np.array([math.cos(YAW), 0.0, -math.sin(YAW)])
    pos = np.zeros((FRAMES, len(NAMES), 3))
    quat = np.tile([1.0, 0, 0, 0], (FRAMES, len(NAMES), 1))
    pos[:, 0] = np.outer(k / FPS * SPEED, ahead) + [0.0, 1.0, 0.0]
    quat[:, 1] = pitched(torso)
    for leg, (shank, foot) in enumerate(((2, 3), (4, 5))):
        swings = (1 - j % 2) == leg
        landed = (j + leg) // 2 * 0.5  # m: where the foot stands, 0.5 m ahead after each of its swings before step j
        bump = 4 * s * (1 - s)
        along = np.where(swings, landed + 0.5 * s, landed)
        pos[:, foot] = np.outer(along, ahead) + np.outer(np.where(swings, bow * bump, 0.0), side) + side * 0.1 * leg
        pos[:, foot, 1] = FOOT_Y + np.where(swings, np.take(LIFT, j % 2) * bump, 0.0)
        angle = np.where(swings, SHANK_MID + SHANK_RATE * (s - 0.5), STANCE_SHANK)
        quat[:, shank] = np.array([pitched(a) for a in angle])
    rec = Recording(fps=FPS, time=k / FPS, body_pos=pos, body_quat=quat, liquid_level=np.full(FRAMES, level))
    return rec, stance


def test_steps_of_the_window():
    _, stance = synthetic()
    steps = window_steps(np.arange(FRAMES) / FPS, stance, WARMUP)
    expected = [(i * STEP, (i + 1) * STEP, 1 - i % 2) for i in range(2, 8)]  # right foot swings in even steps
    assert [(st.start, st.end, st.swing) for st in steps] == expected


def test_traits_of_a_known_gait():
    rec, stance = synthetic(level=0.3)
    t = gait_traits(rec, stance, NAMES, WARMUP)
    peaks = FOOT_Y + np.array(LIFT)  # three steps of each
    assert t["steps"] == 6
    assert t["peak_height"] == pytest.approx(peaks.mean(), abs=1e-12)
    assert t["peak_above_surface"] == pytest.approx(peaks.mean() - 0.3, abs=1e-12)
    assert t["leaves_liquid"] == pytest.approx(0.5)
    assert t["tibia_angle"] == pytest.approx(90 - math.degrees(SHANK_MID), abs=1e-9)
    assert t["torso_lean"] == pytest.approx(math.degrees(TORSO), abs=1e-9)
    assert t["lateral_excursion"] == pytest.approx(BOW, abs=1e-12)


def test_leaning_back_and_a_straight_swing():
    rec, stance = synthetic(bow=0.0, torso=-TORSO)
    t = gait_traits(rec, stance, NAMES, WARMUP)
    assert t["torso_lean"] == pytest.approx(-math.degrees(TORSO), abs=1e-9)
    assert t["lateral_excursion"] == pytest.approx(0.0, abs=1e-12)


def test_no_liquid_leaves_the_surface_traits_undefined():
    rec, stance = synthetic(level=0.0)
    t = gait_traits(rec, stance, NAMES, WARMUP)
    assert t["peak_height"] == pytest.approx(FOOT_Y + np.mean(LIFT), abs=1e-12)
    assert math.isnan(t["peak_above_surface"]) and math.isnan(t["leaves_liquid"])


@pytest.mark.parametrize("case", ["fell", "warm-up past the last step", "no stance swap"])
def test_no_steps_no_traits(case):
    rec, stance = synthetic(stance=np.zeros(FRAMES, int) if case == "no stance swap" else None)
    t = gait_traits(rec, stance, NAMES, 3.8 if case.startswith("warm-up") else WARMUP, fell=case == "fell")
    assert list(t) == list(GAIT_TRAITS) and t["steps"] == 0
    assert all(math.isnan(t[k]) for k in GAIT_TRAITS if k != "steps")


def test_walk_traits_add_the_metrics_per_second():
    rec, stance = synthetic()
    metrics = {"energy": np.array([100.0, 80.0]), "accel": np.array([40.0, 8.0]), "drag": np.array([12.0, 4.0]),
               "window_time": np.array([4.0, 2.0]), "speed_error": np.array([0.005, np.nan]),
               "fell": np.array([False, True]), "failed": np.array([False, False])}  # fmt: skip
    result = WalkResult(metrics=metrics, recordings=[rec, rec], frames={"stance": np.stack([stance, stance], 1)})
    walked, fell = walk_traits(result, NAMES, WARMUP)
    assert list(walked) == list(TRAITS)
    assert (walked["energy_per_s"], walked["accel_per_s"], walked["drag_per_s"]) == (25.0, 10.0, 3.0)
    assert walked["speed_error"] == 0.005 and walked["steps"] == 6
    assert (fell["energy_per_s"], fell["steps"]) == (40.0, 0) and math.isnan(fell["peak_height"])


def test_traits_of_a_real_walk(model):
    """The default controller for 6 s at 0.7 m/s in 0.5 m of water, recorded at 50 fps."""
    from warpwalk.controller_arrays import load_controller

    ctrl = load_controller(model, None)
    res = run_walks(model, ctrl, duration=6.0, commands=CommandSchedule.make(speed=0.7),
                    liquid=LiquidSchedule.make(level=0.5), fps=50)  # fmt: skip
    (t,) = walk_traits(res, model.body_names, ctrl.config.warmup)
    assert t["steps"] >= 4
    assert all(math.isfinite(v) for v in t.values()), t
    assert 0 < t["peak_height"] < 0.5 and t["peak_above_surface"] == pytest.approx(t["peak_height"] - 0.5)
    assert abs(t["torso_lean"]) < 30 and 0 < t["tibia_angle"] < 180 and 0 <= t["lateral_excursion"] < 0.2


def test_paper_study_of_a_sweep(tiny_sweep, tmp_path):
    """benchmarks/paper_study.py on the tiny sweep: a row per run and per default-controller cell, the
    replays equal to the sweep's walks, the figure and the JSON written."""
    script = Path(__file__).parents[1] / "benchmarks" / "paper_study.py"
    subprocess.run([sys.executable, str(script), str(tiny_sweep), str(tmp_path), "--fps", "50"], check=True,
                   capture_output=True)  # fmt: skip
    study = json.loads((tmp_path / "traits.json").read_text())
    assert [(r["criterion"], r["level"]) for r in study["rows"]] == [
        ("f(3,6,1)", 0.0), ("f(3,6,1)", 0.5), ("default controller", 0.0), ("default controller", 0.5)]
    assert study["replay_mismatch"] < 1e-9 and study["missing"] == []
    assert (tmp_path / "peak_height.png").stat().st_size > 0 and (tmp_path / "swing_ankle.png").stat().st_size > 0
    table = (tmp_path / "study.md").read_text()
    assert table.count("| f(3,6,1) | t | 0.7 |") == 2
    # swing-ankle knots: the decoded best values (the files name SWING_Ankle.x[j]) or the default's, and their
    # spread about the mean of the levels >= 0.25 m (here only 0.5 m: distance 0 there)
    files = {json.loads(f.read_text())["cell"]["level"]: json.loads(f.read_text()) for f in (tiny_sweep / "best").glob("*.json")}
    for r in study["rows"][:2]:
        named = {n: v for n, v in zip(files[r["level"]]["names"], files[r["level"]]["values"]) if n.startswith("SWING_Ankle.x")}
        assert len(named) == len(r["swing_ankle"]) == 2
        assert all(r["swing_ankle"][int(n[-2])] == v for n, v in named.items())
    row = next(line for line in table.splitlines() if line.startswith("| f(3,6,1) | 0.7 | ("))
    assert row.rstrip(" |").endswith("| 0.000")
    # convergence per run, from the history: the best so far's generations and final value
    history = [json.loads(line) for line in (tiny_sweep / "history.jsonl").read_text().splitlines()]
    for c in study["convergence"]:
        lines = [h for h in history if h["name"] == c["run"]]
        assert c["generations"] == max(h["generation"] for h in lines) and c["best"] == lines[-1]["best"]
        assert c["converged"] is None or c["passes"] <= c["converged"] <= c["generations"]


def _paper_study_module():
    spec = importlib.util.spec_from_file_location("paper_study", Path(__file__).parents[1] / "benchmarks" / "paper_study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    return study


def _row(crit, level, walks, result):
    return {"criterion": crit, "speed": 0.7, "level": level, "walks": walks, "outcome": result}


def test_paper_study_lists_the_default_controller_once_per_walk():
    """paper_study.once_per_walk: sweeps sharing a cell and its walks walk the default alike; one row of it
    stays per (speed, level, walks), every optimized row stays."""
    study = _paper_study_module()
    rows = [_row("f(3,6,1)", 0.25, "10/2", "no penalty"), _row("default controller", 0.25, "10/2", "not optimized"),
            _row("f(1,0,0)", 0.25, "10/2", "no penalty"), _row("default controller", 0.25, "10/2", "not optimized"),
            _row("default controller", 0.25, "20/10", "not optimized"), _row("f(1,0,0)", 0.25, "10/2", "no penalty")]  # fmt: skip
    kept = study.once_per_walk(rows)
    assert kept == [rows[0], rows[1], rows[2], rows[4], rows[5]] and kept[1] is rows[1]


def test_paper_study_chooses_the_passing_run_of_a_cell():
    """paper_study.chosen: a (criterion, speed, level) in several sweeps shows its passing run, else the last."""
    study = _paper_study_module()

    rows = [_row("f(3,6,1)", 0.75, "10/2", "speed penalty"), _row("f(3,6,1)", 0.5, "10/2", "no penalty"),
            _row("default controller", 0.75, "10/2", "not optimized"), _row("f(3,6,1)", 0.75, "20/10", "no penalty"),
            _row("f(3,6,1)", 0.5, "20/10", "no penalty"), _row("default controller", 0.75, "20/10", "not optimized"),
            _row("f(1,0,0)", 0.75, "20/10", "speed penalty")]  # fmt: skip
    picked = {(r["criterion"], r["level"]): r["walks"] for r in study.chosen(rows)}
    assert picked == {("f(3,6,1)", 0.75): "20/10", ("f(3,6,1)", 0.5): "10/2", ("default controller", 0.75): "20/10",
                      ("f(1,0,0)", 0.75): "20/10"}  # fmt: skip
