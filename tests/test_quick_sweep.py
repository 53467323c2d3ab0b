"""End to end on the real objective: ``warpwalk optimize`` with configs/sweeps/quick.toml, a kill -9
in the middle of a generation and ``--resume``, and the best parameters replayed with ``warpwalk walk``."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from support.cli import run_cli
from support.sweeps import QUICK, results
from warpwalk.sweep import CHECKPOINT, HISTORY, read_checkpoint

def children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("quick") / "out"
    r = run_cli("optimize", "--sweep", str(QUICK), "--out", str(out), "--json", timeout=1200)
    assert r.returncode == 0, r.stderr
    return out


def test_quick_sweep_improves_over_generations(quick):
    lines = [json.loads(x) for x in (quick / HISTORY).read_text().splitlines()]
    for run in {x["run"] for x in lines}:
        best = [x["best"] for x in lines if x["run"] == run]
        assert len(best) == 6 and best[-1] < best[0], best


def test_kill_9_mid_generation_and_resume_gives_the_same_result(quick, tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "warpwalk", "optimize", "--sweep", str(QUICK), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 900
    while proc.poll() is None and time.monotonic() < deadline:
        if (out / CHECKPOINT).exists() and read_checkpoint(out)["generation"] >= 2:
            time.sleep(1.0)  # into the next generation's walks
            workers = children(proc.pid)
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.05)
    assert proc.wait() == -signal.SIGKILL, "the sweep ended before it could be killed"
    # its worker processes notice and end too (they would otherwise idle on, holding memory)
    assert len(workers) >= 2
    gone = time.monotonic() + 60
    while any(Path(f"/proc/{p}").exists() for p in workers) and time.monotonic() < gone:
        time.sleep(0.2)
    assert not [p for p in workers if Path(f"/proc/{p}").exists()], "orphaned sweep workers"
    assert read_checkpoint(out)["generation"] < 6
    r = run_cli("optimize", "--sweep", str(QUICK), "--out", str(out), "--resume", timeout=1200)
    assert r.returncode == 0, r.stderr
    assert results(out) == results(quick)
    for line in r.stdout.splitlines()[1:]:  # each run's best; a penalty in it is named
        fitness = float(line.split("best fitness ")[1].split(";")[0])
        assert ("speed penalty: mean speed" in line) == (1e10 <= fitness < 1e15), line


def test_best_parameters_replay_without_falling(quick):
    for best in sorted((quick / "best").glob("*.json")):
        r = run_cli("walk", "--params", str(best), "--json")
        assert r.returncode == 0, r.stderr
        s = json.loads(r.stdout)
        stored = json.loads(best.read_text())
        assert not s["fell"] and not s["failed"], best.name
        assert s["level"] == stored["cell"]["level"] and s["desired_speed"] == pytest.approx(stored["cell"]["speed"])
        assert s["mean_speed"] == pytest.approx(stored["metrics"]["mean_speed"], abs=1e-12)  # the same walk


def test_outputs_bit_identical_to_the_reference(quick):
    """quick.toml's history and best files hash to the digest recorded in tests/data/reference_walks.npz."""
    import numpy as np

    from support.sweeps import DATA, sweep_digest

    assert np.array_equal(sweep_digest(results(quick)), np.load(DATA)["quick/digest"])
