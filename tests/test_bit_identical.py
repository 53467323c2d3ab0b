"""Bit-for-bit regression: a water-grid batch, a ball walk and quick.toml's sweep outputs against
values recorded from the code they were taken with (tests/data/reference_walks.npz).

A change that should not move a result (a restructure, a rename) must leave every array here equal
to the last bit. A change that moves results on purpose re-records the file, says so in its commit
and shows, in its own tests, that the new values agree with physics or with the old ones within
the change's tolerance. Record: ``python tests/test_bit_identical.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from support.sweeps import DATA

SPEEDS, LEVELS = (0.3, 0.5, 0.7), (0.0, 0.5, 1.0)


def reference_walks() -> dict[str, np.ndarray]:
    """Trajectories (q, qd at 10 frames/s) and metrics of a 3 x 3 water grid (6 s) and of a walk
    with three balls in 0.5 m of water (8 s)."""
    import warpwalk as ww
    from warpwalk.balls import BallThrows
    from warpwalk.liquid import LiquidSchedule
    from warpwalk.walk import CommandSchedule, run_walks

    model = ww.load_character()
    ctrl = ww.load_controller(model)
    cells = [(v, h) for v in SPEEDS for h in LEVELS]
    runs = {
        "grid": run_walks(model, ctrl, duration=6.0, fps=10, commands=[CommandSchedule.make(speed=v) for v, _ in cells],
                          liquid=[LiquidSchedule.make(level=h) for _, h in cells]),
        "balls": run_walks(model, ctrl, duration=8.0, fps=10, commands=CommandSchedule.make(speed=0.5),
                           liquid=LiquidSchedule.make(level=0.5), balls=BallThrows(count=3, first=4.0)),
    }  # fmt: skip
    out = {}
    for name, res in runs.items():
        for k in ("q", "qd", "target", "stance", "drag_force", "buoyancy"):
            out[f"{name}/frames/{k}"] = np.asarray(res.frames[k])
        for k, v in res.metrics.items():
            v = np.asarray(v)
            if v.dtype.kind in "biuf":
                out[f"{name}/metrics/{k}"] = v
    return out


def test_walks_bit_identical_to_the_reference():
    ref = np.load(DATA)
    now = reference_walks()
    walk_keys = sorted(k for k in ref.files if not k.startswith("quick/"))
    assert sorted(now) == walk_keys
    differ = [k for k in walk_keys if not np.array_equal(now[k], ref[k], equal_nan=True)]
    assert not differ, f"{len(differ)} arrays differ from the reference, first: {differ[:5]}"


if __name__ == "__main__":  # record the reference (walks; the sweep digest from a quick.toml run)
    import subprocess
    import tempfile

    from support.sweeps import QUICK, results, sweep_digest

    arrays = reference_walks()
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "warpwalk", "optimize", "--sweep", str(QUICK), "--out", f"{tmp}/out"],
                       check=True, stdout=subprocess.DEVNULL)  # fmt: skip
        arrays["quick/digest"] = sweep_digest(results(Path(tmp) / "out"))
    np.savez_compressed(DATA, **arrays)
    print(f"wrote {DATA} ({DATA.stat().st_size} bytes, {len(arrays)} arrays)")
