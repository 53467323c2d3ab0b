"""``warpwalk plot`` of a sweep directory and of a best file, and output paths checked before any work
(also ``warpwalk walk --plot``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib.image
import pytest

from support.cli import assert_one_line_error, no_simulation, run_main
from warpwalk.commands import plot as plot_command
from warpwalk.commands import walk as walk_command
from warpwalk.plots import DPI, WALK_SIZE


def test_plot_of_a_sweep_dir_writes_its_png(tiny_sweep, tmp_path, capsys):
    out = tmp_path / "sweep.png"
    code, printed, _ = run_main(capsys, "plot", tiny_sweep, "--out", out)
    assert code == 0 and printed == f"wrote {out}\n" and out.stat().st_size > 10_000


def test_plot_of_a_best_file_replays_it_beside_the_file(tiny_sweep, tmp_path, capsys):
    best = Path(shutil.copy(sorted((tiny_sweep / "best").glob("*.json"))[0], tmp_path))
    code, printed, _ = run_main(capsys, "plot", best)
    png = tmp_path / best.name.replace(".json", ".png")
    assert code == 0 and printed == f"wrote {png}\n"
    assert matplotlib.image.imread(png).shape[:2] == (round(WALK_SIZE[1] * DPI), round(WALK_SIZE[0] * DPI))


@pytest.mark.parametrize("out, needle", [("plot.jpg", "must end in .png"), ("no/plot.png", "does not exist")])
def test_bad_png_paths_fail_before_any_work(tiny_sweep, tmp_path, capsys, monkeypatch, out, needle):
    monkeypatch.setattr(plot_command, "replay_walks", no_simulation)
    monkeypatch.setattr(plot_command, "plot_sweep", no_simulation)
    monkeypatch.setattr(walk_command, "run_walks", no_simulation)
    best = sorted((tiny_sweep / "best").glob("*.json"))[0]
    for argv in (["plot", tiny_sweep, "--out"], ["plot", best, "--out"], ["walk", "--plot"]):
        assert_one_line_error(capsys, needle, *argv, tmp_path / out)
    assert list(tmp_path.iterdir()) == []


def test_plot_of_a_missing_source(tmp_path, capsys):
    assert_one_line_error(capsys, "no such file or directory", "plot", tmp_path / "nothing")
    (tmp_path / "d").mkdir()
    assert_one_line_error(capsys, "not a sweep directory", "plot", tmp_path / "d")
