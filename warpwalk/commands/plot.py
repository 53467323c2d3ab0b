"""``warpwalk plot``: PNG plots of a sweep directory or of a best walk, replayed as the sweep walked it."""

from __future__ import annotations

from pathlib import Path

from ..model import load_character
from ..plots import check_png_path, plot_sweep, plot_walk
from ..replay import existing_source, load_params, replay_walks

PLOT_FPS = 30.0  # frames per second of a replayed walk's recording (filmstrip, joint angles)


def run_plot(source, out=None) -> Path:
    """Plot ``source``: a sweep directory (``plot_sweep``, default ``<dir>/plots.png``) or a best file
    (replayed, ``plot_walk``, default: beside it with the suffix .png); returns the PNG's path, which
    is checked before any work."""
    src = existing_source(source)
    if src.is_dir():
        path = check_png_path(out or src / "plots.png")
        plot_sweep(src, path)
        return path
    params = load_params(src)
    path = check_png_path(out or src.with_suffix(".png"))
    model = load_character()
    replay = replay_walks(model, [params], fps=PLOT_FPS, progress=True)
    plot_walk(model, replay.result, path, delta_max=replay.controller.config.learning.delta_max)
    return path
