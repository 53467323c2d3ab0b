"""Strict JSON (warpwalk.jsonout): no NaN or Infinity in any --json output; null plus the reason."""

import json
import math

import pytest

from warpwalk import jsonout
from warpwalk.commands import cli
from warpwalk.commands import walk as walk_command


def strict_loads(text: str):
    """json.loads that fails on NaN / Infinity, as strict parsers (RFC 8259) do."""
    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null_with_their_reason():
    data = {"speed_error": math.nan, "realtime_factor": math.inf, "ok": 1.5, "n": 3, "flag": True,
            "fitness": [1.0, -math.inf, None], "run": {"delta": math.nan, "name": "a"}}  # fmt: skip
    out = strict_loads(jsonout.dumps(data))
    assert out == {"speed_error": None, "realtime_factor": None, "ok": 1.5, "n": 3, "flag": True,
                   "fitness": [1.0, None, None], "run": {"delta": None, "name": "a", "non_finite": {"delta": "nan"}},
                   "non_finite": {"speed_error": "nan", "realtime_factor": "inf", "fitness[1]": "-inf"}}  # fmt: skip
    assert strict_loads(jsonout.dumps([{"a": math.nan}])) == [{"a": None, "non_finite": {"a": "nan"}}]
    with pytest.raises(ValueError, match="top level"):
        jsonout.dumps([math.nan])


def test_walk_json_is_strict(monkeypatch, capsys):
    summary = {"fell": False, "failed": True, "mean_speed": math.nan, "speed_error": math.nan, "steps": 0}
    monkeypatch.setattr(walk_command, "run_walk_command", lambda args: dict(summary))
    assert cli.main(["walk", "--json"]) == 0
    out = strict_loads(capsys.readouterr().out)
    assert out["mean_speed"] is None and out["non_finite"] == {"mean_speed": "nan", "speed_error": "nan"}
    assert out["failed"] is True
