"""``warpwalk bench`` runs end to end on tiny batches and reports every figure (no timing assertions)."""

import json

import pytest

from support.cli import run_cli
from warpwalk.bench import MUJOCO_VARIANTS, SCENARIOS, run_bench
from warpwalk.commands.bench import format_table
from warpwalk.errors import UserError
from warpwalk.provenance import warp_version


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


def test_bench_cli_json_without_mujoco():
    r = run_cli("bench", "--candidates", "2", "--duration", "0.002", "--threads", "1", "--repeat", "2", "--no-mujoco", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)  # the one JSON document, on stdout only
    assert '"rows"' not in r.stderr and out["warp_version"] == warp_version() and out["cpu_count"] >= 1
    assert out["threads"] == 1 and out["repeat"] == 2 and out["mujoco_version"] is None
    row = out["rows"][0]
    assert row["candidates"] == 2 and not any(k.startswith(("mujoco_", "ratio_")) for k in row)


@pytest.mark.parametrize("kwargs", [{"candidates": (0,)}, {"duration": 0.0}, {"threads": 0}, {"repeat": 0}])
def test_bench_rejects_bad_arguments(kwargs):
    with pytest.raises(UserError):
        run_bench(**{"candidates": (1,), "duration": 0.001, "mujoco": False, "min_work": 0, **kwargs})
