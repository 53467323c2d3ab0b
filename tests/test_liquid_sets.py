"""The heavy-, deep- and deep-heavy-liquid sets of a controller (warpwalk/controller.py HeavyLiquidConfig,
DeepLiquidConfig, DeepHeavyLiquidConfig): the liquid's drag factor, the sets' weights (by drag factor, by level,
by the heavy set's weight x level x desired speed) and the scalars and curves they shift,
against numpy; their config errors; without them nothing moves."""

import math

import numpy as np
import pytest
import warp as wp

from support import controller_probe as P
from support.controller_files import default_without_liquid_sets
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
DEEP = """
[deep_liquid]
level = [0.4, 0.9]
params = { step_time = 0.55, "virtual_force.max_sagittal" = 90.0 }
knots = { "STANCE_Knee.x" = [0.3, 0.2], "STANCE_Elbow.y" = [1.5] }
"""


def write(tmp_path, text: str, name: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def with_set(tmp_path, table: str = SET):
    """A controller file: the default's base with ``table`` as its liquid sets."""
    return write(tmp_path, default_without_liquid_sets() + table, "sets.toml")


def cylinder_cd(re):
    """F. M. White's cylinder correlation, Lamb's Oseen solution below Re 1 (numpy reference)."""
    re = min(max(re, 1e-9), 2e5)
    return 8 * math.pi / (re * (0.5 - 0.5772156649015329 - math.log(re / 8))) if re < 1 else 1 + 10 * re ** (-2 / 3)


def expected_factor(level, rho, visc, cd, reynolds):
    """Drag on a 0.1 m cylinder at 0.5 m/s relative to the seed's water (1000 kg/m^3, C_d 1)."""
    return rho * cd * cylinder_cd(rho * 0.5 * 0.1 / visc) / 1000 if reynolds else rho * visc * cd / 1000


def probe(ctrl, liquids, reynolds, name, curve, phase, speed=None):
    """probe_liquid_sets of scalar ``name`` and curve ``curve`` at desired sagittal speeds ``speed`` (default 0):
    (factor, heavy weight, deep weight, deep-heavy weight, value, curve value), each (n,)."""
    n = len(liquids)
    speed = np.zeros(n) if speed is None else speed
    out = [wp.zeros(n, dtype=wp.float64, device=DEVICE) for _ in range(6)]
    args = [ctrl.arrays, wp.array(liquids, dtype=wp.vec4d, device=DEVICE),
            wp.array(reynolds.astype(np.int32), dtype=int, device=DEVICE), PARAM_NAMES.index(name),
            ctrl.curve_names.index(curve), wp.array(phase, dtype=wp.float64, device=DEVICE),
            wp.array(speed, dtype=wp.float64, device=DEVICE), *out]  # fmt: skip
    wp.launch(P.probe_liquid_sets, dim=n, inputs=args, device=DEVICE)
    return tuple(o.numpy() for o in out)


def shifted(base, name, curve, phase, sets):
    """numpy: scalar ``name`` and curve ``curve`` at ``phase`` with each (weights (n,), scalar value or None,
    knot values or None) of ``sets`` adding weight x (set value - base value)."""
    j, c = PARAM_NAMES.index(name), base.curve_names.index(curve)
    p0 = base.params[j]
    kp, kv = base.knot_phase[c, : base.knot_count[c]], base.knot_value[c, : base.knot_count[c]]
    value, knots = np.full(len(phase), p0), np.repeat(kv[None], len(phase), 0)
    for w, k, target in sets:
        value = value + w * ((k if k is not None else p0) - p0)
        knots = knots + w[:, None] * ((np.asarray(target) if target is not None else kv) - kv)
    return value, np.array([catmull_rom_ref(kp, kn, x) for kn, x in zip(knots, phase)])


def random_liquids(rng, n, levels):
    """n liquids (level, density, viscosity, C_d) at ``levels`` and drag models (0 seed, 1 Reynolds)."""
    liquids = np.stack([rng.choice(levels, n), rng.uniform(850, 1350, n), rng.uniform(0.5, 4.5, n),
                        rng.uniform(0.8, 1.2, n)], 1)  # fmt: skip
    reynolds = rng.integers(0, 2, n)
    liquids[reynolds == 1, 2] = rng.uniform(5e-4, 2.0, (reynolds == 1).sum())  # eta [Pa s]: Re across both correlations
    return liquids, reynolds


def test_the_heavy_set_shifts_scalars_and_curves_by_its_weight(model, tmp_path):
    ctrl = load_controller(model, with_set(tmp_path))
    base = load_controller(model, write(tmp_path, default_without_liquid_sets(), "base.toml"))
    rng = np.random.default_rng(3)
    n = 48
    liquids, reynolds = random_liquids(rng, n, [0.0, 0.3, 1.0])
    liquids[:4] = [[0.5, 1000.0, 1.0, 1.0], [0.5, 1500.0, 1.0, 1.0], [0.5, 1000.0, 3.0, 1.0], [0.5, 1125.0, 2.0, 1.0]]
    reynolds[:4] = 0  # water, the set's two ends (factors 1.5 and 3) and its middle (2.25)
    phase = rng.uniform(0, 1, n)
    for name, k in (("step_time", 0.6), ("liquid.narrowing_drag", 0.2), ("ipm.sagittal_factor", None)):
        for curve, knots in (("STANCE_Knee.x", [0.4, 0.1]), ("swing.height", [0.06, 0.25, 0.05]), ("root.x", None)):
            factor, weight, deep, _, value, curve_value = probe(ctrl, liquids, reynolds, name, curve, phase)
            f_ref = np.array([expected_factor(*row, r) for row, r in zip(liquids, reynolds)])
            np.testing.assert_allclose(factor, f_ref, rtol=1e-12)
            w_ref = np.where(liquids[:, 0] > 0, np.clip((f_ref - 1.5) / 1.5, 0, 1), 0.0)
            np.testing.assert_allclose(weight, w_ref, rtol=1e-12, atol=1e-15)
            assert not deep.any()  # no deep-liquid set
            v_ref, c_ref = shifted(base, name, curve, phase, [(w_ref, k, knots)])
            np.testing.assert_allclose(value, v_ref, rtol=1e-12)
            np.testing.assert_allclose(curve_value, c_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(weight[:4], [0.0, 0.0, 1.0, 0.5], rtol=1e-12)
    assert 0 < w_ref.mean() < 1 and ((w_ref > 0) & (w_ref < 1)).any()  # the cases cover the blend


def test_the_deep_set_shifts_by_the_level_and_adds_to_the_heavy_set(model, tmp_path):
    """The deep set's weight is the level's place in [0.4, 0.9] m (0 on land: level or density 0), whatever
    the liquid's drag; its offsets add to the heavy set's, also on the scalar and curve both sets give."""
    ctrl = load_controller(model, with_set(tmp_path, DEEP + SET))
    base = load_controller(model, write(tmp_path, default_without_liquid_sets(), "base.toml"))
    rng = np.random.default_rng(5)
    n = 64
    liquids, reynolds = random_liquids(rng, n, [0.0, 0.2, 0.4, 0.65, 0.9, 1.2])
    liquids[:, 0] += np.where(rng.uniform(size=n) < 0.5, rng.uniform(-0.05, 0.05, n), 0.0)
    liquids[:3] = [[0.65, 1000.0, 1.0, 1.0], [1.0, 0.0, 1.0, 1.0], [0.9, 2000.0, 2.0, 1.0]]
    reynolds[:3] = 0  # the middle of the levels in water, land (density 0) at 1 m, both sets at 1
    phase = rng.uniform(0, 1, n)
    for name, kh, kd in (("step_time", 0.6, 0.55), ("virtual_force.max_sagittal", None, 90.0),
                         ("liquid.narrowing_drag", 0.2, None)):  # fmt: skip
        for curve, th, td in (("STANCE_Knee.x", [0.4, 0.1], [0.3, 0.2]), ("STANCE_Elbow.y", None, [1.5]),
                              ("root.x", None, None)):  # fmt: skip
            _, weight, deep, _, value, curve_value = probe(ctrl, liquids, reynolds, name, curve, phase)
            d_ref = np.where((liquids[:, 0] > 0) & (liquids[:, 1] > 0), np.clip((liquids[:, 0] - 0.4) / 0.5, 0, 1), 0.0)
            f_ref = np.array([expected_factor(*row, r) for row, r in zip(liquids, reynolds)])
            w_ref = np.where(liquids[:, 0] > 0, np.clip((f_ref - 1.5) / 1.5, 0, 1), 0.0)
            np.testing.assert_allclose(deep, d_ref, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(weight, w_ref, rtol=1e-12, atol=1e-15)
            v_ref, c_ref = shifted(base, name, curve, phase, [(w_ref, kh, th), (d_ref, kd, td)])
            np.testing.assert_allclose(value, v_ref, rtol=1e-12)
            np.testing.assert_allclose(curve_value, c_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(deep[:3], [0.5, 0.0, 1.0], rtol=1e-12)
    assert w_ref[2] == 1.0 and ((d_ref > 0) & (d_ref < 1) & (w_ref > 0)).any()  # both sets at once, partly


DEEP_HEAVY = """
[deep_heavy_liquid]
level = [0.5, 0.75]
speed = [0.6, 0.9]
params = { step_time = 0.5, "ipm.sagittal_factor" = 0.9 }
knots = { "STANCE_Knee.x" = [0.25, 0.35], "root.x" = [-0.1] }
"""


def test_the_deep_heavy_set_shifts_by_the_product_of_the_weights(model, tmp_path):
    """The deep-heavy set's weight is the heavy set's times the level's place in its own [0.5, 0.75] m times
    1 - the desired speed's place in [0.6, 0.9] m/s; its values replace the heavy set's (offsets from the base
    with the heavy set's), and the deep set's offsets add on top (numpy): where the weights are 1 a scalar it
    gives and the deep set does not has its value."""
    ctrl = load_controller(model, with_set(tmp_path, DEEP + SET + DEEP_HEAVY))
    base = load_controller(model, write(tmp_path, default_without_liquid_sets(), "base.toml"))
    rng = np.random.default_rng(7)
    n = 64
    liquids, reynolds = random_liquids(rng, n, [0.0, 0.3, 0.65, 0.9, 1.2])
    liquids[:4] = [[1.0, 2000.0, 2.0, 1.0], [0.65, 1125.0, 2.0, 1.0], [1.0, 1000.0, 1.0, 1.0], [0.8, 2000.0, 2.0, 1.0]]
    reynolds[:4] = 0  # every weight 1; heavy 0.5, deep 0.5, its level 0.6; the deep set alone (water); deep 0.8, the rest 1
    phase = rng.uniform(0, 1, n)
    speed = rng.uniform(0.3, 1.1, n)
    speed[:4] = [0.5, 0.5, 0.5, 0.75]  # the last: speed weight 0.5, the others 1
    for name, kh, kd, kdh in (("step_time", 0.6, 0.55, 0.5), ("ipm.sagittal_factor", None, None, 0.9),
                              ("virtual_force.max_sagittal", None, 90.0, None)):  # fmt: skip
        for curve, th, td, tdh in (("STANCE_Knee.x", [0.4, 0.1], [0.3, 0.2], [0.25, 0.35]), ("root.x", None, None, [-0.1]),
                                   ("STANCE_Elbow.y", None, [1.5], None)):  # fmt: skip
            _, weight, deep, deep_heavy, value, curve_value = probe(ctrl, liquids, reynolds, name, curve, phase, speed)
            level = np.where((liquids[:, 0] > 0) & (liquids[:, 1] > 0), np.clip((liquids[:, 0] - 0.5) / 0.25, 0, 1), 0.0)
            np.testing.assert_allclose(deep_heavy, weight * level * np.clip((0.9 - speed) / 0.3, 0, 1), rtol=1e-12, atol=1e-15)
            j, c = PARAM_NAMES.index(name), base.curve_names.index(curve)
            p0, kv = base.params[j], base.knot_value[c, : base.knot_count[c]]
            both_p = kh if kh is not None else p0  # the base with the heavy set's offsets
            both_k = np.asarray(th) if th is not None else kv
            v_ref, c_ref = shifted(base, name, curve, phase, [
                (weight, kh, th), (deep, kd, td),
                (deep_heavy, None if kdh is None else kdh - both_p + p0, None if tdh is None else np.asarray(tdh) - both_k + kv),
            ])  # fmt: skip
            np.testing.assert_allclose(value, v_ref, rtol=1e-12)
            np.testing.assert_allclose(curve_value, c_ref, rtol=1e-12, atol=1e-15)
            if kdh is not None:  # where every weight is 1: the set's value, and the deep set's offset on top
                assert value[0] == pytest.approx(kdh + (kd - p0 if kd is not None else 0.0), rel=1e-12)
    np.testing.assert_allclose([weight[0], deep[0], deep_heavy[0], weight[1], deep[1], deep_heavy[1], weight[2], deep_heavy[2],
                                deep[3], deep_heavy[3]], [1, 1, 1, 0.5, 0.5, 0.3, 0, 0, 0.8, 0.5], atol=1e-12)  # fmt: skip
    assert ((deep_heavy > 0) & (deep_heavy < 1)).sum() > 5 and ((weight * level > 0) & (speed >= 0.9)).any()  # blends, fades


@pytest.mark.parametrize("table, message", [
    ("[heavy_liquid]\ndrag_factor = [2.0, 1.5]\n", "drag_factor: must be [low, high] with 0 <= low < high"),
    ("[heavy_liquid]\ndrag_factor = [1.0]\n", "drag_factor: must have 2 entries"),
    ("[heavy_liquid]\ndrag_factor = [1, 2]\nparams = { step_tim = 0.5 }\n", "params.step_tim: unknown controller scalar"),
    ("[heavy_liquid]\ndrag_factor = [1, 2]\nknots = { \"root.x\" = [0.1, 0.2] }\n", "heavy_liquid.knots curve 'root.x' needs 1 knot values"),
    ("[heavy_liquid]\ndrag_factor = [1, 2]\nknots = { \"root.q\" = [0.1] }\n", "heavy_liquid.knots: unknown curve 'root.q'"),
    ("[deep_liquid]\nlevel = [-0.1, 0.5]\n", "level: must be [low, high] with 0 <= low < high"),
    ("[deep_liquid]\nlevel = [0.8, 0.8]\n", "level: must be [low, high] with 0 <= low < high"),
    ("[deep_liquid]\nlevel = [0.5, 0.8]\nparams = { \"ipm.x\" = 1 }\n", "params.ipm.x: unknown controller scalar"),
    ("[deep_liquid]\nlevel = [0.5, 0.8]\nknots = { \"SWING_Elbow.y\" = [0.1, 0.2] }\n", "deep_liquid.knots curve 'SWING_Elbow.y' needs 1 knot values"),
    ("[deep_liquid]\nlevel = [0.5, 0.8]\nlevels = [0.5, 0.8]\n", "levels"),
    ("[deep_heavy_liquid]\nlevel = [0.5, 0.8]\nspeed = [0.7, 0.9]\n", "deep_heavy_liquid: needs both a [heavy_liquid] and a [deep_liquid] set"),
    (DEEP + "[deep_heavy_liquid]\nlevel = [0.5, 0.8]\nspeed = [0.7, 0.9]\n", "deep_heavy_liquid: needs both"),
    (DEEP + SET + "[deep_heavy_liquid]\nlevel = [0.5, 0.8]\nspeed = [0.7, 0.9]\nparams = { step = 0.5 }\n", "params.step: unknown controller scalar"),
    (DEEP + SET + "[deep_heavy_liquid]\nlevel = [0.5, 0.8]\nspeed = [0.7, 0.9]\nknots = { \"root.x\" = [0.1, 0.2] }\n", "deep_heavy_liquid.knots curve 'root.x' needs 1 knot values"),
    (DEEP + SET + "[deep_heavy_liquid]\nlevel = [0.9, 0.8]\nspeed = [0.7, 0.9]\n", "level: must be [low, high] with 0 <= low < high"),
    (DEEP + SET + "[deep_heavy_liquid]\nlevel = [0.5, 0.8]\nspeed = [0.9, 0.9]\n", "speed: must be [low, high] with 0 <= low < high"),
    (DEEP + SET + "[deep_heavy_liquid]\nlevel = [0.5, 0.8]\n", "speed"),
    (DEEP + SET + "[deep_heavy_liquid]\nspeed = [0.7, 0.9]\n", "level"),
])  # fmt: skip
def test_bad_sets_are_one_line_errors(model, tmp_path, table, message):
    with pytest.raises(UserError) as e:
        load_controller(model, with_set(tmp_path, "\n" + table))
    assert message in str(e.value) and "\n" not in str(e.value)


def test_without_sets_nothing_moves(model, tmp_path):
    ctrl = load_controller(model, write(tmp_path, default_without_liquid_sets(), "base.toml"))
    a = ctrl.arrays
    for key in ("heavy", "deep", "deep_heavy"):
        assert not getattr(a, f"{key}_params").numpy().any() and not getattr(a, f"{key}_knot_value").numpy().any()
    assert a.heavy_factor_low == a.heavy_factor_high == a.deep_level_low == a.deep_level_high == 0.0
    assert a.deep_heavy_level_low == a.deep_heavy_level_high == a.deep_heavy_speed_low == a.deep_heavy_speed_high == 0.0
