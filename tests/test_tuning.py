"""The robustness-tuning objective that chose the default controller's constants (warpwalk/tuning.py)."""

import numpy as np
import pytest

from warpwalk import tuning
from warpwalk.errors import UserError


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
