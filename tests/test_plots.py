"""PNG plots (warpwalk.plots): pixel size, the plotted series against the walk metrics and the sweep
history, atomic writes and one-line errors for bad paths and directories."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from matplotlib.figure import Figure

from support.sweeps import TOY
from warpwalk.balls import BallThrows
from warpwalk.controller import load_controller_config
from warpwalk.controller_arrays import load_controller
from warpwalk.errors import UserError
from warpwalk.liquid import LiquidSchedule
from warpwalk.plots import DPI, SWEEP_COLUMNS, SWEEP_PANEL, WALK_SIZE, plot_sweep, plot_walk, twist_angle
from warpwalk.sweep import HISTORY, run_sweep
from warpwalk.walk import CommandSchedule, WalkResult, run_walks

DURATION = 4.0  # s: 2 s warm-up + a 2 s metric window (about 3 steps)
FPS = 30.0


def png_shape(path: Path) -> tuple[int, int]:
    """(height, width) [px] of a PNG read back from disk."""
    return matplotlib.image.imread(path).shape[:2]


def expected_shape(size_inches) -> tuple[int, int]:
    return round(size_inches[1] * DPI), round(size_inches[0] * DPI)


def assert_user_error_no_file(call, target: Path, needle: str) -> None:
    """``call()`` raises a one-line UserError containing ``needle`` and leaves nothing at or beside ``target``."""
    parent = target.parent if target.parent.is_dir() else None
    before = sorted(parent.iterdir()) if parent else None
    with pytest.raises(UserError) as e:
        call()
    assert needle in str(e.value) and "\n" not in str(e.value)
    assert not target.exists() and (parent is None or sorted(parent.iterdir()) == before)


@pytest.fixture(scope="module")
def walk(model):
    ctrl = load_controller(model)
    res = run_walks(model, ctrl, duration=DURATION, commands=CommandSchedule.make(speed=0.7),
                    liquid=LiquidSchedule.make(level=0.5), fps=FPS)  # fmt: skip
    assert not res.metrics["fell"][0]
    return res


@pytest.fixture(scope="module")
def walk_plot(model, walk, tmp_path_factory):
    path = tmp_path_factory.mktemp("walk") / "walk.png"
    return path, plot_walk(model, walk, path)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sweep")
    (d / "toy.toml").write_text(TOY)
    run_sweep(d / "toy.toml", d / "out", workers=1, progress=False)
    return d / "out"


# --- walk ----------------------------------------------------------------------------------------


def test_walk_png_has_the_fixed_pixel_size(walk_plot):
    path, _ = walk_plot
    assert path.stat().st_size > 10_000 and png_shape(path) == expected_shape(WALK_SIZE)


def test_walk_speeds_reproduce_the_mean_speed_metric(walk, walk_plot):
    _, d = walk_plot
    m, s = walk.metrics, walk.series
    dt = np.diff(s["window_time"][:, 0])  # metric time in each sample interval (0 in the warm-up)
    # the per-sample means telescope back to distance / window_time: equal up to rounding
    for key in ("sample_speed", "desired_speed"):
        assert np.isnan(d[key][1:][dt == 0]).all()
        mean = np.nansum(d[key][1:] * dt) / dt.sum()
        assert mean == pytest.approx(m["mean_speed" if key == "sample_speed" else "desired_speed"][0], rel=1e-12)
    # The instantaneous COM speed (forward kinematics at the frames) integrated by the trapezoid
    # rule over the metric window, against the kernel's every-step integral. Euler-Maclaurin: the
    # mean's error is ~ h^2/12 |v'(b) - v'(a)| / T <= (1/30 s)^2/12 * 8 m/s^2 / 2 s = 3e-4 m/s
    # (|v'| < 4 m/s^2 at the frames of this walk); the window starts within one 0.5 ms step of a
    # frame: |v| dt / T < 2e-4 m/s. The pelvis instead of the COM is off by 2e-3 m/s.
    warmup = load_controller_config().warmup
    t = d["time"]
    w = t >= warmup - 1e-9
    mean = np.trapezoid(d["com_speed"][w], t[w]) / (t[w][-1] - t[w][0])
    assert abs(mean - m["mean_speed"][0]) < 1e-3


def test_walk_series_are_the_result_series(model, walk, walk_plot):
    _, d = walk_plot
    s, f = walk.series, walk.frames
    np.testing.assert_array_equal(d["delta"], s["delta"][:, 0])
    np.testing.assert_array_equal(d["sample_time"], s["time"])
    # the liquid forces at every frame (30 fps, not every 0.25 s sample); where a frame and a sample
    # fall on the same physics step, the same values
    same = np.flatnonzero(np.isin(np.round(f["time"] / model.timestep), np.round(s["time"] / model.timestep)))
    assert len(same) >= DURATION / 0.5
    for key, series_key in (("drag", "drag_force"), ("buoyancy", "buoyancy")):
        np.testing.assert_array_equal(d[key], f[series_key][:, 0])
        assert d[key].shape == f["time"].shape
        sample = np.searchsorted(np.round(s["time"] / model.timestep), np.round(f["time"][same] / model.timestep))
        np.testing.assert_array_equal(d[key][same], s[series_key][sample, 0])
    np.testing.assert_array_equal(d["curve"], walk.metrics["curve_sagittal"][0])
    assert d["curve_phase"][[0, -1]].tolist() == [0.0, 1.0] and len(d["curve"]) == 10
    assert d["buoyancy"][-1] > 0 and d["drag"][-1] > 0  # waist-deep liquid
    np.testing.assert_array_equal(d["level"], 0.5)
    qs = model.body_q_start.numpy()
    knees = [qs[model.body_index(b)] for b in ("lLowerLeg", "rLowerLeg")]
    np.testing.assert_array_equal(d["knee_actual"], f["q"][:, 0, knees])
    # target and actual in the same convention: the PD (soft under the stance load) keeps the mean
    # error ~0.13 rad; a flipped sign or a wrong axis would be off by about the 1 rad knee swing
    assert np.nanmean(np.abs(d["knee_target"] - d["knee_actual"])) < 0.25
    # a hip target is shown exactly while that hip swings (frame 0 precedes the first target)
    swing = np.stack([f["stance"][:, 0] == 1, f["stance"][:, 0] == 0], 1)
    np.testing.assert_array_equal(np.isfinite(d["hip_target"][1:]), swing[1:])
    assert np.isfinite(d["hip_actual"]).all()
    assert len(d["stick_frames"]) == 10 and d["stick_frames"][[0, -1]].tolist() == [0, len(f["time"]) - 1]
    assert math.isnan(d["fall_time"])


def test_filmstrip_of_a_fall_ends_at_the_fall(model, tmp_path):
    # a 50 kg ball at 30 m/s, thrown 4 s into the walk, knocks the character over; it then lies still
    res = run_walks(model, load_controller(model), duration=8.0, balls=BallThrows(count=1, mass=50.0, speed=30.0), fps=FPS)
    fall = res.metrics["fall_time"][0]
    assert res.metrics["fell"][0] and 4.0 < fall < 6.0
    d = plot_walk(model, res, tmp_path / "fall.png")
    t = res.frames["time"]
    stick = d["stick_frames"]
    assert d["fall_time"] == fall and len(stick) == 10 and stick[0] == 0
    assert t[stick[-1]] >= fall - 1e-9 > t[stick[-1] - 1]  # the first frame at or after the fall


def test_twist_angle_of_hinge_rotations():
    a = np.array([-3.0, -1.0, 0.0, 0.5, 3.1])
    quat = np.stack([np.cos(a / 2), np.sin(a / 2), 0 * a, 0 * a], 1)  # about x by a
    np.testing.assert_allclose(twist_angle(quat, np.array([1.0, 0, 0])), a, atol=1e-15)
    np.testing.assert_allclose(twist_angle(-quat, np.array([1.0, 0, 0])), a, atol=1e-15)  # same rotation
    assert np.isnan(twist_angle(np.zeros(4), np.array([1.0, 0, 0])))


def test_walk_bad_path_or_no_frames_is_a_user_error(model, walk, tmp_path):
    missing = tmp_path / "no" / "walk.png"
    assert_user_error_no_file(lambda: plot_walk(model, walk, missing), missing, "does not exist")
    wrong = tmp_path / "walk.jpg"
    assert_user_error_no_file(lambda: plot_walk(model, walk, wrong), wrong, "must end in .png")
    bare = WalkResult(metrics=walk.metrics, series=walk.series)
    target = tmp_path / "walk.png"
    assert_user_error_no_file(lambda: plot_walk(model, bare, target), target, "fps")


# --- sweep ---------------------------------------------------------------------------------------


def history_by_run(sweep: Path) -> dict[str, list[dict]]:
    lines = [json.loads(ln) for ln in (sweep / HISTORY).read_text().splitlines()]
    return {name: [ln for ln in lines if ln["name"] == name] for name in dict.fromkeys(ln["name"] for ln in lines)}


def test_sweep_plot_data_is_the_history_and_the_best_files(sweep):
    d = plot_sweep(sweep)
    path = sweep / "plots.png"
    # fitness, outcomes, one parameter panel (the toy's names have no unit), both metrics
    rows = math.ceil((3 + len(d["metrics"])) / SWEEP_COLUMNS)
    assert png_shape(path) == expected_shape((SWEEP_PANEL[0] * SWEEP_COLUMNS, SWEEP_PANEL[1] * rows))
    runs = history_by_run(sweep)
    assert d["runs"] == list(runs) and len(runs) == 2 and sorted(d["metrics"]) == ["distance", "first"]
    assert "unpenalized" not in d and list(d["outcomes"]) == ["finite", "failed"]
    failed = [sum(ln["failed"] for ln in (runs[r][g] for r in runs)) for g in range(10)]
    assert d["outcomes"]["failed"].tolist() == failed and sum(failed) > 0
    assert (d["outcomes"]["finite"] + d["outcomes"]["failed"]).tolist() == [2 * 8] * 10
    for name, lines in runs.items():
        assert d["generation"][name].tolist() == [ln["generation"] for ln in lines] == list(range(1, 11))
        assert d["best"][name].tolist() == [ln["best"] for ln in lines]
        for key, series in d["metrics"].items():
            expected = [ln["metrics"].get(key, math.nan) for ln in lines]
            np.testing.assert_array_equal(series[name], np.array(expected, dtype=float))
        best = json.loads((sweep / "best" / f"{name}.json").read_text())
        assert d["parameter_names"] == best["names"] and d["parameters"][name].tolist() == best["values"]


def walking_history_line(run: int, generation: int, fitness: list, best: float, generation_best, **metrics) -> dict:
    name = f"w_L{run}"
    return {"run": run, "name": name, "generation": generation, "evaluations": 4 * generation, "fitness": fitness,
            "failed": sum(f is None for f in fitness), "generation_best": generation_best, "best": best,
            "sigma": 0.1, "metrics": metrics}  # fmt: skip


def walking_metrics(weighted: float, speed: float, balance: float, mean_speed: float) -> dict:
    return {"f_weighted": weighted, "f_energ": 1.0, "f_acc": 1.0, "f_drag": 0.0, "f_speed": speed, "f_balance": balance,
            "energy_per_s": 260.0, "drag_per_s": 0.0, "mean_speed": mean_speed, "unstable_steps": 0.0, "fell": 0.0,
            "failed": 0.0}  # fmt: skip


def test_sweep_plot_of_the_walking_objective_splits_the_penalties(tmp_path):
    # two runs x 3 generations of 4 candidates, written by hand: run 0 carries the speed penalty until
    # generation 3; run 1 falls in generation 1 (balance penalty), has its best in generation 2, none in 3
    s, b = 1e10, 1e15
    lines = [
        walking_history_line(0, 1, [s + 12.0, s + 11.0, None, b + s + 9.0], s + 11.0, s + 11.0, **walking_metrics(11.0, s, 0, 0.66)),
        walking_history_line(1, 1, [b + 8.0, b + s + 7.0, None, None], b + 8.0, b + 8.0, **walking_metrics(8.0, 0, b, 0.7)),
        walking_history_line(0, 2, [s + 10.5, s + 12.0, s + 13.0, b + 1.0], s + 10.5, s + 10.5, **walking_metrics(10.5, s, 0, 0.68)),
        walking_history_line(1, 2, [9.5, s + 9.0, b + 2.0, 10.0], 9.5, 9.5, **walking_metrics(9.5, 0, 0, 0.701)),
        walking_history_line(0, 3, [12.0, s + 9.0, 14.0, 13.0], 12.0, 12.0, **walking_metrics(12.0, 0, 0, 0.703)),
        walking_history_line(1, 3, [11.0, 10.5, 12.0, s + 1.0], 9.5, 10.5, **walking_metrics(10.5, 0, 0, 0.702)),
    ]  # fmt: skip
    (tmp_path / HISTORY).write_text("".join(json.dumps(ln) + "\n" for ln in lines))
    (tmp_path / "config.json").write_text(json.dumps({"runs": [{"name": "w_L0", "speed": 0.7}, {"name": "w_L1", "speed": 0.7}]}))
    (tmp_path / "best").mkdir()
    names = ["swing.height[0]", "root.x[0]", "STANCE_Knee.x[1]"]
    for run, values in (("w_L0", [0.1, 0.2, 0.3]), ("w_L1", [0.15, -0.1, 0.4])):
        (tmp_path / "best" / f"{run}.json").write_text(json.dumps({"names": names, "values": values, "cell": {"name": run}}))
    d = plot_sweep(tmp_path)
    assert d["unpenalized"]["w_L0"].tolist() == [11.0, 10.5, 12.0]
    assert d["unpenalized"]["w_L1"].tolist() == [8.0, 9.5, 9.5]  # the best so far, not generation 3's best
    assert d["penalty"] == {"w_L0": ["speed", "speed", ""], "w_L1": ["balance", "", ""]}
    assert {k: v.tolist() for k, v in d["outcomes"].items()} == {
        "no penalty": [0, 2, 6], "speed penalty": [2, 4, 2], "balance penalty": [3, 2, 0], "failed": [3, 0, 0]}
    assert d["speeds"] == [0.7]
    # panels: fitness, outcomes, parameters in m and in rad, then the metrics not zero throughout and not
    # repeated (mean speed, energy): 6 panels in 2 rows
    assert png_shape(tmp_path / "plots.png") == expected_shape((SWEEP_PANEL[0] * SWEEP_COLUMNS, SWEEP_PANEL[1] * 2))


def test_sweep_plot_skips_an_unfinished_history_line(sweep, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(sweep, copy)
    with open(copy / HISTORY, "a") as fh:
        fh.write('{"run": 0, "name": "t_L0.0')  # a sweep killed mid-append
    d, ref = plot_sweep(copy, tmp_path / "sweep.png"), plot_sweep(sweep, tmp_path / "ref.png")
    assert {r: v.tolist() for r, v in d["best"].items()} == {r: v.tolist() for r, v in ref["best"].items()}
    assert png_shape(tmp_path / "sweep.png") == png_shape(tmp_path / "ref.png")


def test_sweep_bad_dir_or_path_is_a_user_error(sweep, tmp_path):
    assert_user_error_no_file(lambda: plot_sweep(tmp_path), tmp_path / "plots.png", "history.jsonl")
    missing = tmp_path / "no" / "sweep.png"
    assert_user_error_no_file(lambda: plot_sweep(sweep, missing), missing, "does not exist")


def test_failed_write_leaves_no_file(sweep, tmp_path, monkeypatch):
    def broken(self, fname, **kwargs):
        Path(fname).write_bytes(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", broken)
    target = tmp_path / "sweep.png"
    assert_user_error_no_file(lambda: plot_sweep(sweep, target), target, "No space left on device")
