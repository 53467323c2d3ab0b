"""The heavy-liquid set of a controller (warpwalk/controller.py HeavyLiquidConfig): the liquid's drag factor,
the set's weight and the scalars and curves it shifts, against numpy; its config errors; water untouched."""

import math

import numpy as np
import pytest
import warp as wp

from support import controller_probe as P
from support.controller_files import default_without_heavy_set
from test_combine import catmull_rom_ref
from warpwalk.controller import PARAM_NAMES
from warpwalk.controller_arrays import load_controller
from warpwalk.errors import UserError
from warpwalk.runtime import DEVICE

SET = """
[heavy_liquid]
drag_factor = [1.5, 3.0]
params = { step_time = 0.6, "liquid.narrowing_drag" = 0.2 }
knots = { "STANCE_Knee.x" = [0.4, 0.1], "swing.height" = [0.06, 0.25, 0.05] }
"""


def write(tmp_path, text: str, name: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def with_set(tmp_path, table: str = SET):
    """A controller file: the default's base with ``table`` as its heavy-liquid set."""
    return write(tmp_path, default_without_heavy_set() + table, "heavy.toml")


def cylinder_cd(re):
    """F. M. White's cylinder correlation, Lamb's Oseen solution below Re 1 (numpy reference)."""
    re = min(max(re, 1e-9), 2e5)
    return 8 * math.pi / (re * (0.5 - 0.5772156649015329 - math.log(re / 8))) if re < 1 else 1 + 10 * re ** (-2 / 3)


def expected_factor(level, rho, visc, cd, reynolds):
    """Drag on a 0.1 m cylinder at 0.5 m/s relative to the seed's water (1000 kg/m^3, C_d 1)."""
    return rho * cd * cylinder_cd(rho * 0.5 * 0.1 / visc) / 1000 if reynolds else rho * visc * cd / 1000


def test_the_set_shifts_scalars_and_curves_by_its_weight(model, tmp_path):
    ctrl = load_controller(model, with_set(tmp_path))
    base = load_controller(model, write(tmp_path, default_without_heavy_set(), "base.toml"))
    rng = np.random.default_rng(3)
    n = 48
    liquids = np.stack([rng.choice([0.0, 0.3, 1.0], n), rng.uniform(850, 1350, n), rng.uniform(0.5, 4.5, n),
                        rng.uniform(0.8, 1.2, n)], 1)  # fmt: skip
    reynolds = rng.integers(0, 2, n)
    liquids[reynolds == 1, 2] = rng.uniform(5e-4, 2.0, (reynolds == 1).sum())  # eta [Pa s]: Re across both correlations
    liquids[:4] = [[0.5, 1000.0, 1.0, 1.0], [0.5, 1500.0, 1.0, 1.0], [0.5, 1000.0, 3.0, 1.0], [0.5, 1125.0, 2.0, 1.0]]
    reynolds[:4] = 0  # water, the set's two ends (factors 1.5 and 3) and its middle (2.25)
    phase = rng.uniform(0, 1, n)
    for name, k in (("step_time", 0.6), ("liquid.narrowing_drag", 0.2), ("ipm.sagittal_factor", None)):
        for curve, knots in (("STANCE_Knee.x", [0.4, 0.1]), ("swing.height", [0.06, 0.25, 0.05]), ("root.x", None)):
            out = [wp.zeros(n, dtype=wp.float64, device=DEVICE) for _ in range(4)]
            c, j = ctrl.curve_names.index(curve), PARAM_NAMES.index(name)
            args = [ctrl.arrays, wp.array(liquids, dtype=wp.vec4d, device=DEVICE),
                    wp.array(reynolds.astype(np.int32), dtype=int, device=DEVICE), j, c,
                    wp.array(phase, dtype=wp.float64, device=DEVICE), *out]  # fmt: skip
            wp.launch(P.probe_heavy_liquid, dim=n, inputs=args, device=DEVICE)
            factor, weight, value, curve_value = (o.numpy() for o in out)
            f_ref = np.array([expected_factor(*row, r) for row, r in zip(liquids, reynolds)])
            np.testing.assert_allclose(factor, f_ref, rtol=1e-12)
            w_ref = np.where(liquids[:, 0] > 0, np.clip((f_ref - 1.5) / 1.5, 0, 1), 0.0)
            np.testing.assert_allclose(weight, w_ref, rtol=1e-12, atol=1e-15)
            p0 = base.params[j]
            np.testing.assert_allclose(value, p0 + w_ref * ((k if k is not None else p0) - p0), rtol=1e-12)
            kp, kv = base.knot_phase[c, : base.knot_count[c]], base.knot_value[c, : base.knot_count[c]]
            target = np.asarray(knots) if knots is not None else kv
            ref = [catmull_rom_ref(kp, kv + wi * (target - kv), x) for wi, x in zip(w_ref, phase)]
            np.testing.assert_allclose(curve_value, ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(weight[:4], [0.0, 0.0, 1.0, 0.5], rtol=1e-12)
    assert 0 < w_ref.mean() < 1 and ((w_ref > 0) & (w_ref < 1)).any()  # the cases cover the blend


@pytest.mark.parametrize("table, message", [
    ("[heavy_liquid]\ndrag_factor = [2.0, 1.5]\n", "drag_factor: must be [low, high] with 0 <= low < high"),
    ("[heavy_liquid]\ndrag_factor = [1.0]\n", "drag_factor: must have 2 entries"),
    ("[heavy_liquid]\ndrag_factor = [1, 2]\nparams = { step_tim = 0.5 }\n", "params.step_tim: unknown controller scalar"),
    ("[heavy_liquid]\ndrag_factor = [1, 2]\nknots = { \"root.x\" = [0.1, 0.2] }\n", "heavy_liquid.knots curve 'root.x' needs 1 knot values"),
    ("[heavy_liquid]\ndrag_factor = [1, 2]\nknots = { \"root.q\" = [0.1] }\n", "heavy_liquid.knots: unknown curve 'root.q'"),
])  # fmt: skip
def test_bad_sets_are_one_line_errors(model, tmp_path, table, message):
    with pytest.raises(UserError) as e:
        load_controller(model, with_set(tmp_path, "\n" + table))
    assert message in str(e.value) and "\n" not in str(e.value)


def test_without_a_set_nothing_moves(model, tmp_path):
    ctrl = load_controller(model, write(tmp_path, default_without_heavy_set(), "base.toml"))
    assert not ctrl.arrays.heavy_params.numpy().any() and not ctrl.arrays.heavy_knot_value.numpy().any()
    assert ctrl.arrays.heavy_factor_low == ctrl.arrays.heavy_factor_high == 0.0
