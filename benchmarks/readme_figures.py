"""Regenerate the README's result figures on this machine, labelled with where they were measured.

Prints Markdown: first the warpwalk and warp-lang versions, the CPU and the load average, then one
section per group of figures, in the README's order. Each section runs what the README names as
its source:

- ``walking``: the default controller's acceptance walks of tests/test_walking.py (60 s on land at
  four speeds; 60 s at 3 speeds x 5 water levels, one batch);
- ``threshold``: ``python benchmarks/threshold.py`` (the instability-threshold table);
- ``balls``: ``python benchmarks/ball_slip.py --plot docs/ball_slip.png`` (slip under ball hits);
- ``speed``: ``warpwalk bench --repeat 3 --candidates 1 256 4096`` (run it on an idle machine);
- ``quick``: ``warpwalk optimize --sweep configs/sweeps/quick.toml`` into a temporary directory
  (best fitness of each run, first and last generation; wall time);
- ``usd``: ``warpwalk walk --level 0.5 --duration 60 --usd out/usd/walk.usdc`` (wall time in all);
- ``plots``: the README's images docs/walk.png (``warpwalk walk --level 0.5 --duration 30 --plot``)
  and docs/sweep.png (``warpwalk plot`` of the quick sweep).

    python benchmarks/readme_figures.py [--only quick,plots] [--skip speed]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from threshold import GRID
from warpwalk.controller_arrays import load_controller
from warpwalk.liquid import LiquidSchedule
from warpwalk.model import load_character
from warpwalk.objective import BALANCE_PENALTY, SPEED_PENALTY
from warpwalk.provenance import measured_on
from warpwalk.walk import CommandSchedule, run_walks

ROOT = Path(__file__).resolve().parents[1]
LAND_SPEEDS = (0.3, 0.5, 0.7, 1.0)  # m/s, as tests/test_walking.py
WALK_DURATION = 60.0  # s
LAND_WINDOW, WATER_WINDOW = 30.0, 20.0  # s: the mean speed is measured over the walk's last seconds
BENCH_CANDIDATES = ("1", "256", "4096")


def warpwalk(*args: str) -> subprocess.CompletedProcess:
    """``warpwalk ARGS`` in a subprocess (stdout captured, stderr passed on); exits on failure."""
    r = subprocess.run([sys.executable, "-m", "warpwalk", *args], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    if r.returncode != 0:
        sys.exit(f"readme_figures: warpwalk {' '.join(args)} failed (exit code {r.returncode})")
    return r


def script(name: str, *args: str) -> None:
    """Run ``benchmarks/<name>`` and pass its output on."""
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / name), *args], stdout=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"readme_figures: {name} failed (exit code {r.returncode})")
    print(r.stdout)


def walking() -> None:
    model = load_character()
    ctrl = load_controller(model)
    land = run_walks(model, ctrl, duration=WALK_DURATION, window=LAND_WINDOW,
                     commands=[CommandSchedule.make(speed=v) for v in LAND_SPEEDS]).metrics  # fmt: skip
    print(f"| land, {WALK_DURATION:g} s | " + " | ".join(f"{v} m/s" for v in LAND_SPEEDS) + " |")
    print("|---|" + "---:|" * len(LAND_SPEEDS))
    rows = (
        (f"mean speed, last {LAND_WINDOW:g} s [m/s]", lambda i: f"{land['mean_speed'][i]:.3f}"),
        ("speed error [%]", lambda i: f"{100 * land['speed_error'][i]:.2f}"),
        ("max stance slip [mm]", lambda i: f"{1000 * land['max_stance_slip'][i]:.1f}"),
        ("learned IPM offset Δ [m]", lambda i: f"{land['delta'][i]:.3f}"),
        ("falls", lambda i: f"{int(land['fell'][i])}"),
    )
    for name, cell in rows:
        print(f"| {name} | " + " | ".join(cell(i) for i in range(len(LAND_SPEEDS))) + " |")
    water = run_walks(model, ctrl, duration=WALK_DURATION, window=WATER_WINDOW,
                      commands=[CommandSchedule.make(speed=v) for v, _ in GRID],
                      liquid=[LiquidSchedule.make(level=h) for _, h in GRID]).metrics  # fmt: skip
    speeds, levels = sorted({v for v, _ in GRID}), sorted({h for _, h in GRID})
    print(f"\n| water, {WALK_DURATION:g} s: speed error over the last {WATER_WINDOW:g} s [%] (max stance slip [mm]) | "
          + " | ".join(f"h {h} m" for h in levels) + " |")  # fmt: skip
    print("|---|" + "---:|" * len(levels))
    for v in speeds:
        cells = [GRID.index((v, h)) for h in levels]
        print(f"| {v} m/s | " + " | ".join(f"{100 * water['speed_error'][i]:.2f} ({1000 * water['max_stance_slip'][i]:.1f})"
                                          for i in cells) + " |")  # fmt: skip
    print(f"\nfalls {int(water['fell'].sum())}, unstable steps {int(water['unstable_steps'].sum())}")


def speed() -> None:
    r = json.loads(warpwalk("bench", "--repeat", "3", "--candidates", *BENCH_CANDIDATES, "--json").stdout)
    print(f"load average {r['load_average_before'][0]:.2f} before, {r['load_average_after'][0]:.2f} after\n")
    cols = ("warpwalk_passive", "warpwalk_liquid", "warpwalk_walk", "mujoco_fluid_2t", "ratio_liquid", "ratio_walk")
    print("| N | passive | liquid (0.5 m) | walk (0.5 m) | MuJoCo rollout, fluid, 2 threads | liquid / MuJoCo | walk / MuJoCo |")
    print("|---:|" + "---:|" * len(cols))
    for row in r["rows"]:
        cells = [f"{row[c]:,.0f}" if not c.startswith("ratio") else f"{row[c]:.2f}" for c in cols]
        print(f"| {row['candidates']} | " + " | ".join(cells) + " |")
    print(f"\none candidate: {r['rows'][0]['realtime_walk']:.0f}x real time (walk)")


def fitness_text(f: float) -> str:
    """A walking-objective fitness with its penalties apart, e.g. "1e10 + 9.88"."""
    parts = []
    for penalty, name in ((BALANCE_PENALTY, "1e15"), (SPEED_PENALTY, "1e10")):
        if f >= penalty:
            f -= penalty
            parts.append(name)
    return " + ".join([*parts, f"{f:.2f}"])


def quick(out: Path) -> None:
    summary = json.loads(warpwalk("optimize", "--sweep", "configs/sweeps/quick.toml", "--out", str(out), "--json").stdout)
    lines = [json.loads(x) for x in (out / "history.jsonl").read_text().splitlines()]
    print(f"quick.toml: {summary['generations']} generations in {summary['wall_seconds']:.1f} s, "
          f"{summary['evaluations']} evaluations, {summary['failed_evaluations']} failed")  # fmt: skip
    for run in summary["runs"]:
        best = [x for x in lines if x["name"] == run["name"]]
        reached = next((x["generation"] for x in best if x["metrics"].get("f_speed") == 0.0), None)
        print(f"- {run['name']}: best fitness {fitness_text(best[0]['best'])} after generation 1, "
              f"{fitness_text(best[-1]['best'])} at the end"
              + (f"; speed target first met in generation {reached}" if reached else "; speed target not met"))  # fmt: skip


def usd() -> None:
    t = time.perf_counter()
    s = json.loads(warpwalk("walk", "--level", "0.5", "--duration", "60", "--usd", "out/usd/walk.usdc", "--json").stdout)
    print(f"`warpwalk walk --level 0.5 --duration 60 --usd out/usd/walk.usdc`: {time.perf_counter() - t:.1f} s in all, "
          f"{s['wall_seconds']:.1f} s of simulation")  # fmt: skip


def plots(out: Path) -> None:
    warpwalk("walk", "--level", "0.5", "--duration", "30", "--plot", "docs/walk.png")
    if not (out / "summary.json").is_file():
        warpwalk("optimize", "--sweep", "configs/sweeps/quick.toml", "--out", str(out))
    warpwalk("plot", str(out), "--out", "docs/sweep.png")
    print("wrote docs/walk.png, docs/sweep.png")


SECTIONS = ("walking", "threshold", "balls", "speed", "quick", "usd", "plots")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", help=f"comma-separated sections (default: all of {','.join(SECTIONS)})")
    p.add_argument("--skip", default="", help="comma-separated sections to leave out")
    a = p.parse_args()
    chosen = a.only.split(",") if a.only else list(SECTIONS)
    unknown = (set(chosen) | set(filter(None, a.skip.split(",")))) - set(SECTIONS)
    if unknown:
        p.error(f"unknown sections {sorted(unknown)}; choose from {','.join(SECTIONS)}")
    chosen = [s for s in chosen if s not in a.skip.split(",")]
    m = measured_on()
    print(f"Measured {time.strftime('%Y-%m-%d', time.gmtime())} with warpwalk {m['warpwalk_version']}, warp-lang "
          f"{m['warp_version']}, on {m['cpu']} ({m['cpu_count']} logical cores), load average {os.getloadavg()[0]:.2f}")  # fmt: skip
    sweep_dir = Path(tempfile.mkdtemp(prefix="readme_quick_"))
    shutil.rmtree(sweep_dir)  # optimize creates it
    try:
        runs = {"walking": walking, "threshold": lambda: script("threshold.py"),
                "balls": lambda: script("ball_slip.py", "--plot", str(ROOT / "docs" / "ball_slip.png")),
                "speed": speed, "quick": lambda: quick(sweep_dir), "usd": usd, "plots": lambda: plots(sweep_dir)}  # fmt: skip
        for name in chosen:
            print(f"\n## {name}\n", flush=True)
            runs[name]()
    finally:
        shutil.rmtree(sweep_dir, ignore_errors=True)


if __name__ == "__main__":
    main()
