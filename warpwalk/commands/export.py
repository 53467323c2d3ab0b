"""``warpwalk export``: best walks replayed exactly as the sweep walked them, written as USD (SPEC 8, 9).

A sweep directory exports the best walk of every run that has one into ``PATH/<run>.<format>``
(all runs replayed in one batch); a best file exports its walk to the file ``PATH``. Every output
path is checked before the walks are simulated, and each file is written atomically.
"""

from __future__ import annotations

from pathlib import Path

from ..balls import NO_BALLS
from ..errors import UserError
from ..files import check_output_dir, output_group
from ..model import load_character
from ..summary import usd_metadata, walk_summary
from ..replay import existing_source, load_params, read_sweep_dir, replay_walks
from ..usd_export import check_usd_path, export_usd
from ..walk import require_frame_rate


def _targets(source: Path, usd: Path, fmt: str | None, shapes: str):
    """The best files to export and their checked USD paths (for a sweep: inside the directory ``usd``,
    which must exist or have an existing writable parent)."""
    if not source.is_dir():
        if fmt:
            raise UserError("--format: only with a sweep directory (a file's extension sets its format)")
        params = load_params(source)
        if not params.cell:
            raise UserError(f"{source}: no cell (speed, level): not a sweep's best file; use warpwalk walk --params")
        return [params], [check_usd_path(usd, shapes)]
    runs, best = read_sweep_dir(source)
    files = [best[r["name"]] for r in runs if r["name"] in best]
    if not files:
        raise UserError(f"{source}: no run has a best candidate yet")
    if usd.exists() and not usd.is_dir():
        raise UserError(f"{usd}: not a directory (a sweep exports one file per run into the directory --usd)")
    check_output_dir(usd / "x" if usd.is_dir() else usd)
    return files, [usd / f"{f.run}.{fmt or 'usda'}" for f in files]


def run_export(args) -> list[dict]:
    """Replay and write the walks of ``args.source``; one summary per written file (``walk_summary``
    plus run, params_file, fitness of the sweep and usd path)."""
    source, usd = existing_source(args.source), Path(args.usd)
    files, paths = _targets(source, usd, args.format, args.usd_shapes)
    model = load_character()
    require_frame_rate(args.fps, model.timestep, "--fps")
    replay = replay_walks(model, files, fps=args.fps, progress=True)
    created = source.is_dir() and not usd.exists()
    if created:
        usd.mkdir()
    out = []
    try:
        with output_group():  # every file appears, or none
            for i, (f, path) in enumerate(zip(files, paths)):
                walks = replay.walks
                summary = walk_summary(replay.result, walks["liquid"][i], NO_BALLS, walks["duration"],
                                       replay.wall_seconds, i)  # fmt: skip
                rec = replay.result.recordings[i]
                rec.metadata = usd_metadata(summary, f.replay.get("controller"), f)
                export_usd(model, rec, path, shapes=args.usd_shapes)
                out.append({"run": f.run, "params_file": str(f.path), "fitness": f.fitness, **summary, "usd": str(path)})
    except BaseException:
        if created:
            usd.rmdir()
        raise
    return out


def format_exports(summaries: list[dict]) -> str:
    """One line per written file."""
    return "\n".join(
        f"wrote {s['usd']}: {s['run']}, {'FELL' if s['fell'] else 'walked'} at {s['mean_speed']:.3f} m/s "
        f"(desired {s['desired_speed']:.3f}) in {s['level']:g} m of liquid"
        + ("" if s["fitness"] is None else f", sweep fitness {s['fitness']:.6g}")
        for s in summaries
    )
