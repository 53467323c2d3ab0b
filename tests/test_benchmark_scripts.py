"""Every script under benchmarks/ imports (its names still exist in warpwalk) without running its main."""

import importlib.util
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load(path: Path):
    """The benchmark script at ``path``, imported as module benchmark_<stem> (its main not run)."""
    spec = importlib.util.spec_from_file_location(f"benchmark_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("path", sorted(BENCHMARKS.glob("*.py")), ids=lambda p: p.name)
def test_benchmark_script_imports(path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # scripts import each other (readme_figures: threshold, lanes_vector: lanes_aba)
    module = load(path)
    assert callable(getattr(module, "main", None)), f"{path.name} has no main()"
    sys.modules.pop(module.__name__, None)


def test_controller_stages_runs(monkeypatch, capsys):
    """benchmarks/controller_stages.py (a copy of eval_walk_controller's stage calls) still builds and runs:
    one row per stage and a positive total."""
    module = load(BENCHMARKS / "controller_stages.py")
    monkeypatch.setattr(sys, "argv", ["controller_stages.py", "--candidates", "2", "--reps", "1", "--repeat", "1"])
    module.main()
    out = capsys.readouterr().out
    assert all(name in out for name in module.STAGES)
    assert float(out.strip().splitlines()[-1].split()[-1]) > 0.0
