"""``warpwalk bench`` runs end to end on tiny batches and reports every figure, its profile, the CPU's
vector extensions and a warning on a shared machine (no timing assertions)."""

import json
import math
import os
import platform
from pathlib import Path

import pytest

from support.cli import run_cli, run_main
from warpwalk.bench import MUJOCO_VARIANTS, SCENARIOS, WATER, best_times, load_warning, run_bench
from warpwalk.commands.bench import format_profile, format_table
from warpwalk.controller_arrays import load_controller
from warpwalk.errors import UserError
from warpwalk.model import load_character
from warpwalk.profile import PARTS, run_profile
from warpwalk.provenance import cpu_name, cpu_vector_extensions, warp_version


def test_bench_reports_every_scenario():
    pytest.importorskip("mujoco", reason="the MuJoCo comparison needs the 'test' extra")
    r = run_bench(candidates=(1, 3), duration=0.002, min_work=0)
    assert [row["candidates"] for row in r["rows"]] == [1, 3]
    for row in r["rows"]:
        assert row["steps"] >= 4
        for s in SCENARIOS:
            assert row[f"warpwalk_{s}"] > 0 and row[f"realtime_{s}"] > 0 and row[f"ratio_{s}"] > 0
            assert row[f"setup_{s}_s"] >= 0
        for fluid, nthread in MUJOCO_VARIANTS:
            assert row[f"mujoco_{fluid}_{nthread}t"] > 0
    assert set(SCENARIOS) <= set(r["warmup_s"])
    mem = r["memory_per_candidate_bytes"]
    assert 0 < mem["simulation"] < mem["walk"] < 100_000
    text = format_table(r)
    assert "ww_walk" in text and "mujoco_fluid_2t" in text and "ratio_liquid" in text


def test_best_times_interleaves_the_measurements(monkeypatch):
    """Each round times every measurement once, in order; each figure is its shortest round."""
    calls, clock = [], iter(range(100))
    monkeypatch.setattr("warpwalk.bench.time.perf_counter", lambda: next(clock) ** 2)  # rounds take longer and longer
    best, spread = best_times({"a": (calls.append, ("a",)), "b": (calls.append, ("b",))}, repeat=3)
    assert calls == ["a", "b", "a", "b", "a", "b"]
    assert best == {"a": 1, "b": 5}  # the first round's: 1 - 0 and 9 - 4
    assert spread == {"a": 17 / 1 - 1, "b": 21 / 5 - 1}  # the last round's: 81 - 64 and 121 - 100


def test_bench_cli_json_without_mujoco():
    r = run_cli("bench", "--candidates", "2", "--duration", "0.002", "--threads", "1", "--repeat", "2", "--no-mujoco", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)  # the one JSON document, on stdout only
    assert '"rows"' not in r.stderr and out["warp_version"] == warp_version() and out["cpu_count"] >= 1
    assert out["threads"] == 1 and out["repeat"] == 2 and out["mujoco_version"] is None
    row = out["rows"][0]
    assert row["candidates"] == 2 and not any(k.startswith(("mujoco_", "ratio_")) for k in row)
    assert 0 <= row["round_spread"] < math.inf


@pytest.mark.parametrize("spread, noisy", [(0.05, False), (0.4, True)])
def test_bench_text_reports_the_round_spread(spread, noisy):
    r = run_bench(candidates=(2,), duration=0.002, mujoco=False, threads=1, repeat=2, min_work=0)
    r["rows"][0]["round_spread"] = spread
    text = format_table(r)
    assert f"round spread (slowest of the 2 rounds over the best, largest per row): N 2 {spread:.0%}" in text
    assert ("the machine moved while measuring" in text) == noisy


@pytest.mark.parametrize("kwargs", [{"candidates": (0,)}, {"duration": 0.0}, {"threads": 0}, {"repeat": 0}])
def test_bench_rejects_bad_arguments(kwargs):
    with pytest.raises(UserError):
        run_bench(**{"candidates": (1,), "duration": 0.001, "mujoco": False, "min_work": 0, **kwargs})


def test_profile_costs_every_part():
    model = load_character()
    p = run_profile(model, load_controller(model), WATER["seed"], 8, walk_seconds=0.05, reps=20, threads=2)
    assert list(p["parts"]) == list(PARTS) and p["candidates"] == 8 and p["fallen"] == p["failed"] == 0
    for cost in [*p["parts"].values(), p["sum_of_parts"], p["full_step"]]:
        assert all(math.isfinite(cost[k]) and cost[k] > 0 for k in ("cpu_us", "wall_us")), cost
    # the ratio is reported, not bounded: timings on shared cores vary (it read 3.5 with a sweep running)
    assert p["sum_over_full"] == pytest.approx(p["sum_of_parts"]["cpu_us"] / p["full_step"]["cpu_us"], rel=1e-12)
    text = "\n".join(format_profile(p))
    assert all(name in text for name in PARTS) and "full step" in text


def test_the_cpu_name_carries_the_x86_family_and_model(tmp_path):
    info = tmp_path / "cpuinfo"
    block = "processor\t: {}\nvendor_id\t: AuthenticAMD\ncpu family\t: 26\nmodel\t\t: 2\nmodel name\t: AMD EPYC\n\n"
    info.write_text(block.format(0) + block.format(1).replace("26", "25"))
    assert cpu_name(str(info)) == "AMD EPYC (family 26, model 2)"
    info.write_text("processor\t: 0\nmodel name\t: Some ARM core\n\n")
    assert cpu_name(str(info)) == "Some ARM core"


def test_bench_names_the_cpu_vector_extensions():
    r = run_bench(candidates=(1,), duration=0.001, mujoco=False, min_work=0)
    assert r["cpu_vector_extensions"] == cpu_vector_extensions() and r["profile"] is None
    if platform.machine() in ("x86_64", "AMD64") and Path("/proc/cpuinfo").exists():
        assert "sse2" in r["cpu_vector_extensions"]
    assert "vector extensions: " + " ".join(r["cpu_vector_extensions"]) in format_table(r)


@pytest.mark.parametrize("load, cpus, threads, warned", [(0.4, 2, 2, False), (0.6, 2, 2, True), (1.4, 2, 1, False),
                                                         (1.6, 2, 1, True), (12.0, 16, 2, False)])  # fmt: skip
def test_load_warning_rule(load, cpus, threads, warned):
    assert (load_warning(load, cpus, threads) is not None) == warned


def test_bench_warns_of_a_shared_machine_and_profiles(monkeypatch, capsys):
    monkeypatch.setattr(os, "getloadavg", lambda: (9.0, 9.0, 9.0))
    code, out, err = run_main(capsys, "bench", "--candidates", "1", "--duration", "0.001", "--threads", "2",
                              "--no-mujoco", "--profile", "4", "--json")  # fmt: skip
    assert code == 0, err
    assert "warpwalk bench: warning: load average 9.00" in err
    r = json.loads(out)
    assert r["load_warning"] in err and list(r["profile"]["parts"]) == list(PARTS)


def test_bench_quiet_on_an_idle_machine(monkeypatch, capsys):
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    code, out, err = run_main(capsys, "bench", "--candidates", "1", "--duration", "0.001", "--no-mujoco")
    assert code == 0 and "warning" not in err, err
    assert "profile:" not in out and "vector extensions:" in out
