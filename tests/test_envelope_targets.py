"""The envelope target (warpwalk.envelope.meets_target) on a coarse grid where the README's map says the
default controller walks: 60 s from standing, speed over the last 20 s, a batch per grid.

The full target (>= 95 % of the default envelope grid, no fall anywhere) is not met: README, "What the
default controller reaches" (no fall on its grid, but 100 of the 120 cells). These cells keep the part
that holds from regressing, and so does the default grid's no fall.
"""

import pytest

from warpwalk.controller_arrays import load_controller
from warpwalk.envelope import run_envelope
from warpwalk.commands.envelope import ENVELOPE_DEFAULTS, parse_liquids

# (speeds [m/s], levels [m], liquids RHO:MU in the seed's drag model)
GRIDS = [
    ((0.3,), (0.0, 0.5, 1.0), "1000:1,1200:1.9,1100:4,1300:2.5"),  # slow: every liquid and level
    ((0.5, 0.7), (0.25, 0.5, 1.0), "1000:1"),  # water at every level
    ((0.5,), (0.25,), "920:3,1100:4"),  # heavier liquids at a shallow level
    ((1.0,), (0.0, 0.5), "1000:1"),  # fast on land and to the hips in water
    ((0.7,), (0.5,), "1200:1.9,920:3"),  # heavier liquids to the hips
    ((0.7,), (0.75,), "1200:1.9,920:3"),  # ... and beyond
    ((0.5,), (1.0,), "1200:1.9,920:3"),  # to the chest in heavier liquids, the forearms carried out of them
    ((0.7,), (1.0,), "1025:1.08"),  # ... and in sea water
    ((0.5, 0.7), (0.5,), "1100:4,1300:2.5"),
    ((0.5,), (0.75,), "1100:4,1300:2.5"),  # the heaviest liquids above the knees
    ((1.0,), (0.25,), "1200:1.9,920:3,1300:2.5"),  # fast in the heavier liquids at a shallow level
]


@pytest.fixture(scope="module")
def cells(model):
    ctrl = load_controller(model)
    out = []
    for speeds, levels, liquids in GRIDS:
        out += run_envelope(model, ctrl, speeds=speeds, levels=levels, liquids=parse_liquids(liquids))
    return out


def test_coarse_envelope_meets_the_target(cells):
    assert len(cells) == 38
    missed = [f"{c.liquid} {c.speed} m/s {c.level} m: " + ("fell" if c.fell else f"{c.speed_error:.2%}, {c.max_stance_slip_m * 1000:.1f} mm")
              for c in cells if not c.meets_target]  # fmt: skip
    assert not missed, missed
    assert all(c.torque_demand < 1.0 and c.saturated_fraction < 0.2 for c in cells)  # walks within the torque limits


def test_no_fall_anywhere_on_the_default_grid(model):
    """Every cell of `warpwalk envelope`'s default grid, and 1 m/s from 0.5 m in five liquids where the
    heavy-liquid set is only partly blended in (drag factors 1.3-1.8), 135 walks in two batches: none falls."""
    ctrl = load_controller(model)
    cells = run_envelope(model, ctrl, speeds=[float(x) for x in ENVELOPE_DEFAULTS["speeds"].split(",")],
                         levels=[float(x) for x in ENVELOPE_DEFAULTS["levels"].split(",")],
                         liquids=parse_liquids(ENVELOPE_DEFAULTS["liquids"]))  # fmt: skip
    cells += run_envelope(model, ctrl, speeds=(1.0,), levels=(0.5, 0.75, 1.0),
                          liquids=parse_liquids("1000:1.3,1300:1.2,1000:1.6,1150:1.5,900:2"))  # fmt: skip
    assert len(cells) == 135
    assert [f"{c.liquid} {c.speed} m/s {c.level} m" for c in cells if c.fell or c.failed] == []
    # Coulomb friction bounds the mean drag a walk carries: friction_use (measured) stays below 1
    assert max(c.friction_use for c in cells) < 1.0
    assert [c.friction_use for c in cells if c.level == 0.0] == [0.0] * 24
