"""The robustness-tuning objective that chose the default controller's constants (warpwalk/tuning.py)."""

from pathlib import Path

import numpy as np
import pytest

from support.controller_files import default_liquid_sets, default_without_liquid_sets
from warpwalk import tuning
from warpwalk.controller import PARAM_NAMES
from warpwalk.controller_arrays import load_controller
from warpwalk.errors import UserError
from warpwalk.liquid import LiquidSchedule
from warpwalk.sweep.schema import load_sweep
from warpwalk.walk import CommandSchedule, run_walks


def walks(**kw):
    """Metrics of one candidate over two scenarios, a clean walk unless overridden."""
    base = dict(fell=[False, False], failed=[False, False], fall_time=[-1.0, -1.0], speed_error=[0.0, 0.0], max_stance_slip=[0.001, 0.001],
                unstable_steps=[0, 0], delta=[0.0, 0.0])  # fmt: skip
    base.update(kw)
    return {k: np.array([v]) for k, v in base.items()}


def test_fitness_terms_by_hand():
    assert tuning.robustness_fitness(walks(), 12.0) == pytest.approx([0.0])
    assert tuning.robustness_fitness(walks(speed_error=[0.005, 0.5]), 12.0) == pytest.approx([0.5 + 20.0])
    assert tuning.robustness_fitness(walks(max_stance_slip=[0.0045, 0.1]), 12.0) == pytest.approx([1.5 + 20.0])
    assert tuning.robustness_fitness(walks(unstable_steps=[3, 50], delta=[-0.09, 0.045]), 12.0) == pytest.approx([23 + 3])
    # a fall at 3 s of 12: 100 (1 + 9/12), and the speed term at its cap
    assert tuning.robustness_fitness(walks(fell=[True, False], fall_time=[3.0, -1.0]), 12.0) == pytest.approx([175.0 + 20.0])
    # a walk that went non-finite: the worst fall, and every other term at its cap, whatever its metrics
    nan = walks(failed=[True, False], speed_error=[np.nan, 0.0], max_stance_slip=[np.nan, 0.001], delta=[np.nan, 0.0])
    assert tuning.robustness_fitness(nan, 12.0) == pytest.approx([200.0 + 20.0 + 20.0 + 2.0])


def test_speed_error_cap():
    """problem.speed_error_cap bounds the speed term (and is a fall's speed term); bad values are one-line errors."""
    assert tuning.robustness_fitness(walks(speed_error=[0.005, 0.5]), 12.0, 60.0) == pytest.approx([0.5 + 50.0])
    assert tuning.robustness_fitness(walks(speed_error=[0.005, 0.7]), 12.0, 60.0) == pytest.approx([0.5 + 60.0])
    assert tuning.robustness_fitness(walks(fell=[True, False], fall_time=[3.0, -1.0]), 12.0, 60.0) == pytest.approx([175.0 + 60.0])
    assert tuning.speed_error_cap({}) == tuning.SPEED_ERROR_CAP == 20.0
    assert tuning.speed_error_cap({"speed_error_cap": 45}) == 45.0
    for bad in (0, -1.0, float("nan"), "20", True):
        with pytest.raises(UserError, match="problem.speed_error_cap: must be a positive number"):
            tuning.space({"scenarios": [[0.5, 0.0]], "duration": 3.0, "window": 1.0, "speed_error_cap": bad}, {})


def test_evaluate_walks_every_scenario(model):
    problem = {"scenarios": [[0.5, 0.0], [0.5, 0.5]], "duration": 3.0, "window": 1.0}
    space = tuning.space(problem, {})
    x = np.stack([space["x0"], space["lower"]])
    out = tuning.evaluate(problem, [{}, {}], x)
    assert len(out) == 2 and out[0]["falls"] == 0.0 and out[0]["fitness"] < out[1]["fitness"]


DEEP = {"scenarios": [[0.7, 1.0], [0.5, 0.9, 1200.0, 1.9]], "duration": 3.0, "window": 1.0, "value_set": "deep_liquid"}


def test_deep_set_folded_walks_as_the_set(model):
    """value_set: the deep set folded into the base and switched off walks as the set at full weight does
    (1 m of water, 1.5 s: the same to rounding), and the tuned vector starts at the set's values."""
    ctrl = load_controller(model)
    folded = tuning.fold_value_sets(ctrl)
    cfg = ctrl.config.deep_liquid
    for curve, values in cfg.knots.items():
        c = ctrl.curve_names.index(curve)
        assert folded.knot_value[c, : len(values)] == pytest.approx(values)
        assert ctrl.knot_value[c, 0] != pytest.approx(values[0])  # the set differs from the base
    walk = dict(duration=1.5, fps=2.0, commands=CommandSchedule.make(speed=0.7), liquid=LiquidSchedule.make(level=1.0))
    rows = dict(knot_values=folded.knot_value[None], params=folded.params[None])
    own = run_walks(model, ctrl, **walk).frames["q"][-1, 0]
    same = run_walks(model, folded, **walk, **rows).frames["q"][-1, 0]
    twice = run_walks(model, ctrl, **walk, **rows).frames["q"][-1, 0]  # the set on top of its own values
    assert np.abs(same - own).max() < 1e-9
    assert np.abs(twice - own).max() > 1e-3
    space = tuning.space(DEEP, {})
    for curve in ("STANCE_Elbow.y", "SWING_Elbow.y"):
        assert space["x0"][space["names"].index(f"{curve}[0]")] == pytest.approx(cfg.knots[curve][0])


def test_deep_set_problem_checks(tmp_path):
    with pytest.raises(UserError, match=r"problem.value_set: must be one of 'deep_liquid', 'deep_heavy_liquid', got 'heavy'"):
        tuning.space({**DEEP, "value_set": "heavy"}, {})
    with pytest.raises(UserError, match="every level must be at least 0.8 m .* got 0.5"):
        tuning.space({**DEEP, "scenarios": [[0.7, 1.0], [0.7, 0.5]]}, {})
    with pytest.raises(UserError, match=r"problem.manual_swing_scenarios: with value_set, every level must be at least 0.8 m .* got 0.6"):
        tuning.space({**DEEP, "manual_swing_scenarios": [[0.7, 1.0], [0.7, 0.6]]}, {})
    (tmp_path / "no_sets.toml").write_text(default_without_liquid_sets())
    with pytest.raises(UserError, match=r"problem.value_set: the controller has no \[deep_liquid\] set"):
        tuning.space({**DEEP, "controller": str(tmp_path / "no_sets.toml")}, {})


DEEP_HEAVY = {**DEEP, "scenarios": [[0.6, 1.0, 1100.0, 4.0], [0.5, 0.9, 1200.0, 1.9]], "value_set": "deep_heavy_liquid"}


def test_deep_heavy_set_folded_walks_as_the_sets(model):
    """value_set "deep_heavy_liquid": the heavy and deep-heavy sets folded walk as the default does in a deep
    heavy liquid (0.6 m/s in 1 m of rho 1100 mu 4, 1.5 s: the same to rounding); the tuned vector starts at the set's own values."""
    ctrl = load_controller(model)
    folded = tuning.fold_value_sets(ctrl, "deep_heavy_liquid")
    walk = dict(duration=1.5, fps=2.0, commands=CommandSchedule.make(speed=0.6),
                liquid=LiquidSchedule.make(level=1.0, density=1100.0, viscosity=4.0))  # fmt: skip
    rows = dict(knot_values=folded.knot_value[None], params=folded.params[None])
    own = run_walks(model, ctrl, **walk).frames["q"][-1, 0]
    same = run_walks(model, folded, **walk, **rows).frames["q"][-1, 0]
    twice = run_walks(model, ctrl, **walk, **rows).frames["q"][-1, 0]  # the sets on top of their own values
    deep = tuning.fold_value_sets(ctrl)  # the deep set folded: the heavy and deep-heavy sets still act, by their weights
    deep_only = run_walks(model, deep, **walk, knot_values=deep.knot_value[None], params=deep.params[None]).frames["q"][-1, 0]
    assert np.abs(same - own).max() < 1e-9 and np.abs(deep_only - own).max() < 1e-9
    assert np.abs(twice - own).max() > 1e-3
    params, knots = tuning.set_values(DEEP_HEAVY, tuning.space(DEEP_HEAVY, {})["x0"])
    cfg = ctrl.config.deep_heavy_liquid
    assert cfg.params and cfg.knots
    for name, v in cfg.params.items():
        assert params[name] == pytest.approx(v, abs=1e-12)
    for curve, v in cfg.knots.items():
        assert knots[curve] == pytest.approx(v, abs=1e-12)


def test_deep_heavy_set_problem_checks(tmp_path):
    with pytest.raises(UserError, match=r"every liquid's drag factor .* at least 2 .* got 1000:1"):
        tuning.space({**DEEP_HEAVY, "scenarios": [[0.6, 1.0, 1100.0, 4.0], [0.6, 1.0]]}, {})
    with pytest.raises(UserError, match=r"problem.manual_swing_scenarios: with value_set 'deep_heavy_liquid', every liquid's drag"):
        tuning.space({**DEEP_HEAVY, "manual_swing_scenarios": [[0.6, 1.0]]}, {})
    with pytest.raises(UserError, match="every level must be at least 0.8 m .* got 0.5"):
        tuning.space({**DEEP_HEAVY, "scenarios": [[0.6, 0.5, 1100.0, 4.0]]}, {})
    (tmp_path / "deep_only.toml").write_text(default_without_liquid_sets() + default_liquid_sets(deep_heavy=False))
    with pytest.raises(UserError, match=r"problem.value_set: the controller has no \[deep_heavy_liquid\] set"):
        tuning.space({**DEEP_HEAVY, "controller": str(tmp_path / "deep_only.toml")}, {})
    with pytest.raises(UserError, match=r"with value_set 'deep_heavy_liquid', every speed must be at most 0.75 m/s .* got 0.8"):
        tuning.space({**DEEP_HEAVY, "scenarios": [[0.8, 1.0, 1100.0, 4.0]]}, {})
    assert tuning.space({**DEEP_HEAVY, "scenarios": [[0.75, 1.0, 1000.0, 2.0]]}, {})  # factor 2, 0.75 m/s: full weight


def test_manual_swing_scenarios_add_their_falls(monkeypatch):
    """manual_swing_scenarios: a second batch in the sweeps' swing mode (10 s from a 2 s warm-up) whose falls
    add the fall term (100 (1 + time left / 10 s)) and count as falls; nothing else of theirs counts."""
    calls = []

    def fake_run_walks(model, ctrl, *, duration, commands, liquid, knot_values, params, **options):
        calls.append(dict(duration=duration, speeds=[c.speed[0][1] for c in commands], **options))
        n = len(commands)
        manual = options.get("manual_swing", False)
        fell = np.array([manual and i % 2 == 1 for i in range(n)])
        m = dict(fell=fell, failed=np.zeros(n, bool), fall_time=np.where(fell, 4.0, -1.0), speed_error=np.full(n, 0.5 if manual else 0.0),
                 max_stance_slip=np.full(n, 0.001), unstable_steps=np.zeros(n), delta=np.zeros(n))  # fmt: skip
        return type("R", (), {"metrics": m})()

    monkeypatch.setattr(tuning, "run_walks", fake_run_walks)
    problem = {"scenarios": [[0.5, 0.0]], "duration": 3.0, "window": 1.0, "manual_swing_scenarios": [[0.3, 1.0], [0.7, 1.0]]}
    x = np.repeat(tuning.space(problem, {})["x0"][None], 2, 0)
    out = tuning.evaluate(problem, [{}, {}], x)
    assert [c["duration"] for c in calls] == [3.0, 10.0]
    assert calls[0].get("manual_swing") is None and calls[1]["manual_swing"] is True and calls[1]["warmup"] == 2.0
    assert calls[1]["speeds"] == [0.3, 0.7, 0.3, 0.7]
    assert [r["fitness"] for r in out] == pytest.approx([100.0 * (1.0 + 6.0 / 10.0)] * 2)
    assert [r["falls"] for r in out] == [1.0, 1.0]


def test_shipped_tuning_sweeps_check():
    """Every configs/sweeps/tune_*.toml passes the objective's checks; tune_deep.toml and tune_deep_heavy.toml
    tune their sets from their values."""
    files = sorted((Path(__file__).parents[1] / "configs" / "sweeps").glob("tune_*.toml"))
    assert {f.stem for f in files} >= {"tune_default", "tune_heavy", "tune_deep", "tune_deep_heavy"}
    for f in files:
        problem = load_sweep(f).problem
        space = tuning.space(problem, {})
        _, ctrl, _ = tuning.tuned_controller(problem)
        knots, params = ctrl.decode([], np.zeros((1, 0)))
        start = [params[0, PARAM_NAMES.index(n)] if n in PARAM_NAMES
                 else knots[0, ctrl.curve_names.index(n.split("[")[0]), int(n[:-1].split("[")[1])] for n in space["names"]]  # fmt: skip
        assert space["x0"] == pytest.approx(start), f.name  # the controller's own values, inside the bounds
    deep = tuning.space(load_sweep(files[[f.stem for f in files].index("tune_deep")]).problem, {})
    assert deep["names"][-2:] == ["STANCE_Elbow.y[0]", "SWING_Elbow.y[0]"]


@pytest.mark.parametrize("change, message", [
    ({"scenarios": []}, r"problem.scenarios: needs at least one \[speed, level\] row"),
    ({"scenarios": [[0.5]]}, r"problem.scenarios\[0\]: must be \[speed, level\] or \[speed, level, density, viscosity\] numbers, got \[0.5\]"),
    ({"scenarios": [[0.5, 0.0], [0.5, 0.5, 1000.0]]}, r"problem.scenarios\[1\]: must be"),
    ({"scenarios": [[0.5, "deep"]]}, r"problem.scenarios\[0\]: must be"),
    ({"scenarios": [[0.5, 9.0]]}, r"problem.scenarios\[0\]: 9 m is outside 0 to 5 m"),
    ({"manual_swing_scenarios": [[0.5, 1.0, 2e4, 1.0]]}, r"problem.manual_swing_scenarios\[0\]: 20000 kg/m\^3 is outside"),
    ({"manual_swing_scenarios": {"speed": 0.5}}, r"problem.manual_swing_scenarios: must be a list"),
    ({"duration": 0}, r"problem.duration: must be a positive number of seconds, got 0"),
    ({"window": "8"}, r"problem.window: must be a positive number of seconds, got '8'"),
    ({"window": 4.0}, r"problem.window: must be at most problem.duration \(3 s\), got 4"),
])  # fmt: skip
def test_problem_checks(change, message):
    """Bad scenarios, durations and windows are one-line errors from space(), before any walk."""
    with pytest.raises(UserError, match=message):
        tuning.space({"scenarios": [[0.5, 0.0]], "duration": 3.0, "window": 1.0, **change}, {})
