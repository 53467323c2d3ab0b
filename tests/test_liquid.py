"""Liquid drag and buoyancy against closed forms, Monte Carlo and numerical integration."""

import dataclasses
import math

import numpy as np
import pytest
import warp as wp

import warpwalk as ww
from support.bodies import single_body, sphere_model
from warpwalk.character import LiquidModelConfig, ShapeConfig, load_character_config
from warpwalk.errors import UserError
from warpwalk.kernels.buoyancy import capsule_buoyancy_moments, sphere_cap_centroid_drop, sphere_cap_volume
from warpwalk.liquid import LiquidSchedule, load_liquid
from warpwalk.schedule import check_knots, parse_schedule
from warpwalk.model import build_model
from warpwalk.poses import standing_pose
from warpwalk.surface import box_voxels, shape_area, shape_elements

RHO, G = 1000.0, 9.81
f64 = wp.float64


def _cap_reference(r, d, n=200000):
    """Cap volume and centroid drop by midpoint integration of disk areas over height."""
    z = -r + (np.arange(n) + 0.5) * d / n  # heights from the sphere centre
    area = np.pi * (r * r - z * z)
    vol = area.sum() * d / n
    return vol, -(area * z).sum() * d / n / vol


@pytest.mark.parametrize("d", np.linspace(0.005, 0.2, 20))
def test_sphere_cap_volume_and_centroid(d):
    r = 0.1
    vol, drop = _cap_reference(r, d)
    assert float(sphere_cap_volume(f64(r), f64(d))) == pytest.approx(vol, rel=1e-6)
    assert float(sphere_cap_centroid_drop(f64(r), f64(d))) == pytest.approx(drop, rel=1e-5, abs=1e-9)


def test_sphere_buoyancy_through_api():
    # liquid_wrench on one sphere, for 20 levels: rho g V_cap, and no torque about the CoM
    m = sphere_model(0.1, 500.0, position=(0.0, 1.0, 0.0))
    levels = np.linspace(0.9, 1.1, 20)
    q = np.tile(m.q_rest, (20, 1))
    _, _, bf, bt = ww.liquid_wrench(m, q, np.zeros((20, 6)), levels, RHO, 1.0)
    depth = np.clip(levels - 0.9, 0, 0.2)
    np.testing.assert_allclose(bf[:, 0, 1], RHO * G * np.pi * depth**2 * (0.3 - depth) / 3, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bt, 0.0, atol=1e-12)


def _capsule_monte_carlo(p1, p2, r, level, rng, n=2_000_000):
    lo, hi = np.minimum(p1, p2) - r, np.maximum(p1, p2) + r
    x = rng.uniform(lo, hi, (n, 3))
    seg = p2 - p1
    t = np.clip(((x - p1) @ seg) / (seg @ seg), 0, 1)
    inside = (np.linalg.norm(x - (p1 + t[:, None] * seg), axis=1) < r) & (x[:, 1] < level)
    return np.prod(hi - lo) * inside.mean(), x[inside].mean(0)


@pytest.mark.parametrize("tilt_deg", [0, 45, 90])
@pytest.mark.parametrize("level", [0.03, 0.15])
def test_capsule_buoyancy_vs_monte_carlo(tilt_deg, level):
    # 8 slabs (the default): volume within 1 %, centre of buoyancy within 3 mm; 32 slabs: 0.3 %, 1 mm
    a = np.radians(tilt_deg)
    p1 = np.zeros(3)
    p2 = 0.3 * np.array([np.sin(a), np.cos(a), 0.0])
    vol, centre = _capsule_monte_carlo(p1, p2, 0.05, level, np.random.default_rng(tilt_deg))
    for slices, vtol, ctol in ((8, 0.01, 3e-3), (32, 0.003, 1e-3)):
        m = np.array(capsule_buoyancy_moments(wp.vec3d(*p1), wp.vec3d(*p2), f64(0.05), f64(level), slices))
        assert m[0] == pytest.approx(vol, rel=vtol)
        assert np.abs(m[1:] / m[0] - centre).max() < ctol


def test_box_voxels_converge_to_prism_volume():
    # a box tilted 30 deg about z, half immersed: voxel volume error shrinks with the voxel size
    box = ShapeConfig(type="box", corner_min=(-0.1, -0.05, -0.15), corner_max=(0.1, 0.05, 0.15))
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    # exact immersed volume below y = 0.02 of the rotated box: integrate the cross-section numerically
    u = np.linspace(-0.1, 0.1, 2001)[:-1] + 0.1 / 2000
    v = np.linspace(-0.05, 0.05, 1001)[:-1] + 0.05 / 1000
    uu, vv = np.meshgrid(u, v)
    exact = ((rot[1, 0] * uu + rot[1, 1] * vv) < 0.02).mean() * 0.2 * 0.1 * 0.3
    errors = []
    for size in (0.02, 0.01, 0.005, 0.0025):
        centres, dv = box_voxels(box, size)
        wet = (centres @ rot.T)[:, 1] < 0.02
        errors.append(abs(wet.sum() * dv - exact) / exact)
    assert errors[-1] < 0.01
    assert errors[-1] < errors[0] / 4


def test_surface_elements_tile_the_shapes():
    shapes = [
        ShapeConfig(type="sphere", center=(0.0, 0.1, 0.0), radius=0.11),
        ShapeConfig(type="capsule", p1=(0.0, 0.12, 0.0), p2=(0.0, -0.26, 0.0), radius=0.05),
        ShapeConfig(type="box", corner_min=(-0.025, -0.033, -0.09), corner_max=(0.025, 0.005, 0.055)),
    ]
    for s in shapes:
        for size in (0.05, 0.02):
            el = shape_elements(s, size)
            assert el.area.sum() == pytest.approx(shape_area(s), rel=1e-12)
            np.testing.assert_allclose(np.linalg.norm(el.normal, axis=1), 1.0, atol=1e-12)
            # closed surface: the area-weighted normals cancel
            assert np.abs((el.area[:, None] * el.normal).sum(0)).max() < 1e-3 * el.area.sum()
            assert (el.half_size <= 0.5 * size * 1.0001).all()


def _box_model(lo, hi, mass=10.0):
    box = ShapeConfig(type="box", corner_min=lo, corner_max=hi)
    return single_body(box, mass, (0.1, 0.1, 0.1), position=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("tilt_deg", [0.0, 45.0])
def test_box_drag_equals_shadow_area(tilt_deg):
    # F = 1/2 rho v^2 C_d mu * (area projected on the plane normal to v), opposite to v
    m = _box_model((-0.1, -0.05, -0.15), (0.1, 0.05, 0.15))
    q = m.q_rest.copy()
    q[3:7] = [np.cos(np.radians(tilt_deg) / 2), 0.0, np.sin(np.radians(tilt_deg) / 2), 0.0]  # about y
    qd = np.zeros(6)
    qd[2] = 1.5  # along z: face 0.2 x 0.1 m, side faces 0.1 x 0.3 m
    df, dt, _, _ = ww.liquid_wrench(m, q, qd, level=5.0, density=RHO, viscosity=2.0, drag_coefficient=1.1)
    a = np.radians(tilt_deg)
    shadow = 0.2 * 0.1 * np.cos(a) + 0.1 * 0.3 * np.sin(a)
    np.testing.assert_allclose(df[0, 0], [0.0, 0.0, -0.5 * RHO * 1.5**2 * 1.1 * 2.0 * shadow], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(dt[0, 0], 0.0, atol=1e-9)


def test_rotating_rod_drag_torque():
    # rod of square section d, length L, spinning at w about one end: T = 1/2 rho w^2 C_d mu d L^4 / 4
    d, length, w = 0.04, 1.0, 2.0
    m = _box_model((-length / 2, -d / 2, -d / 2), (length / 2, d / 2, d / 2))
    qd = np.zeros(6)
    qd[4] = w  # about y (body frame = world at rest)
    qd[2] = -w * length / 2  # CoM velocity w y x (L/2 x)
    df, dt, _, _ = ww.liquid_wrench(m, m.q_rest, qd, level=5.0, density=RHO, viscosity=1.0)
    torque_pivot = dt[0, 0] + np.cross([length / 2, 0.0, 0.0], df[0, 0])
    expected = 0.5 * RHO * w**2 * d * length**4 / 4
    assert torque_pivot[1] == pytest.approx(-expected, rel=2e-3)  # opposes the rotation
    assert np.abs(torque_pivot[[0, 2]]).max() < 1e-9 * expected


def test_floating_sphere_rests_at_archimedes_depth():
    # density 700: floats with 70 % of its volume below the surface
    r, rho_b, level = 0.1, 700.0, 1.0
    m = sphere_model(r, rho_b, position=(0.0, level + 0.03, 0.0))
    res = ww.simulate(m, m.q_rest, steps=40000, liquid=LiquidSchedule.make(level=level), record_every=100)
    y = res.frames_q[-50:, 0, 1].mean()  # last 2.5 s
    depths = np.linspace(0, 2 * r, 200001)
    frac = np.pi * depths**2 * (3 * r - depths) / 3 / (4 / 3 * np.pi * r**3)
    d_eq = depths[np.argmin(np.abs(frac - rho_b / RHO))]
    assert y == pytest.approx(level - d_eq + r, abs=1e-3)


def test_sinking_sphere_terminal_velocity():
    # (m - rho V) g = 1/2 rho v^2 C_d mu pi r^2
    r, rho_b = 0.1, 2000.0
    m = sphere_model(r, rho_b, position=(0.0, 50.0, 0.0))
    res = ww.simulate(m, m.q_rest, steps=16000, liquid=LiquidSchedule.make(level=100.0), record_every=2000)
    vol = 4 / 3 * np.pi * r**3
    v_term = math.sqrt(2 * (rho_b - RHO) * vol * G / (RHO * 1.0 * 1.0 * np.pi * r * r))
    assert -res.frames_qd[-1, 0, 1] == pytest.approx(v_term, rel=0.02)
    assert abs(res.frames_qd[-1, 0, 1] - res.frames_qd[-2, 0, 1]) < 0.005 * v_term  # it is terminal


def test_level_ramp_moves_a_floating_sphere():
    # the schedule is interpolated in the kernel: a floating sphere rises with a level ramp
    r = 0.1
    m = sphere_model(r, 500.0, position=(0.0, 0.5, 0.0))
    ramp = LiquidSchedule.make(level=((0.0, 0.5), (8.0, 1.5)))
    res = ww.simulate(m, m.q_rest, steps=24000, liquid=ramp, record_every=2000)
    t, y = res.frames_time, res.frames_q[:, 0, 1]
    level = ramp.at(t)[:, 0]
    assert np.abs((y - level)[2:]).max() < 0.03  # floats at the (moving) surface, half immersed
    assert y[-1] > 1.45


def _character_forces(model, level, density=RHO, viscosity=1.0):
    rng = np.random.default_rng(0)
    q = np.tile(standing_pose(model), (8, 1))
    qd = rng.normal(size=(8, model.nv)) * 0.3
    qd[:, 2] += 1.0  # walking forward at about 1 m/s with swinging joints
    df, _, bf, _ = ww.liquid_wrench(model, q, qd, level, density, viscosity)
    return df.sum(1), bf.sum(1)


@pytest.mark.parametrize("level", [0.25, 0.5])
def test_character_forces_converge(model, level):
    # doubling every resolution (elements, capsule slabs, voxels) changes totals by < 1 %
    lq = model.config.liquid
    fine_cfg = LiquidModelConfig(lq.element_size / 2, lq.capsule_slices * 2, lq.voxel_size / 2)
    fine = build_model(dataclasses.replace(load_character_config(), liquid=fine_cfg))
    (d0, b0), (d1, b1) = _character_forces(model, level), _character_forces(fine, level)
    assert (np.linalg.norm(d0 - d1, axis=1) < 0.01 * np.linalg.norm(d1, axis=1)).all()
    assert (np.abs(b0[:, 1] - b1[:, 1]) < 0.01 * b1[:, 1]).all()
    assert (b0[:, [0, 2]] == 0).all() and (b0[:, 1] > 0).all()


def test_forces_scale_linearly_and_vanish_in_air(model):
    d, b = _character_forces(model, 0.5)
    d2, b2 = _character_forces(model, 0.5, density=2 * RHO)
    d3, b3 = _character_forces(model, 0.5, viscosity=3.0)
    np.testing.assert_allclose(d2, 2 * d, rtol=1e-12)
    np.testing.assert_allclose(b2, 2 * b, rtol=1e-12)
    np.testing.assert_allclose(d3, 3 * d, rtol=1e-12)
    np.testing.assert_allclose(b3, b, rtol=1e-12)
    d0, b0 = _character_forces(model, 0.0)
    assert (d0 == 0).all() and (b0 == 0).all()


def test_forces_continuous_in_level(model):
    levels = np.arange(0.0, 1.2, 0.002)
    n = len(levels)
    q = np.tile(standing_pose(model), (n, 1))
    qd = np.zeros((n, model.nv))
    qd[:, 2] = 1.0
    df, _, bf, _ = ww.liquid_wrench(model, q, qd, levels, RHO, 1.0)
    drag, buoy = np.linalg.norm(df.sum(1), axis=1), bf.sum(1)[:, 1]
    # d(buoyancy)/d(level) <= rho g (largest horizontal section, < 0.1 m^2); box voxels step by <= 1 N
    assert np.abs(np.diff(buoy)).max() < RHO * G * 0.1 * 0.002 + 1.0
    assert np.abs(np.diff(drag)).max() < 0.02 * drag.max()
    assert buoy[-1] > buoy[n // 2] > buoy[5] > 0


def test_schedules_validate():
    assert parse_schedule("0.5", "level") == ((0.0, 0.5),)
    assert parse_schedule("0:0.2,30:0.8", "level") == ((0.0, 0.2), (30.0, 0.8))
    for bad in ("0:0.5,0:0.7", "10:0.5,5:0.7", "nan", "0:-1", "x", "0:0.2,30"):
        with pytest.raises(UserError) as e:
            parse_schedule(bad, "level")
        assert "\n" not in str(e.value)
    with pytest.raises(UserError):
        check_knots(((0.0, float("inf")),), "density")
    s = LiquidSchedule.make(level=((0.0, 0.2), (10.0, 0.8)), density=1025.0)
    np.testing.assert_allclose(s.at([0.0, 5.0, 20.0])[:, 0], [0.2, 0.5, 0.8])
    assert s.changes() and not LiquidSchedule.make(level=0.5).changes()


def test_presets():
    # the real liquids use the Reynolds model, viscosity in Pa s; in the seed's units water's ratio is ~1
    water, sea = load_liquid("water"), load_liquid("sea_water")
    assert (water.density, water.viscosity, water.drag_model) == (998.2, 1.002e-3, "reynolds")
    assert water.viscosity_in("seed") == pytest.approx(1.0, abs=0.01)
    assert sea.density > water.density and sea.viscosity > water.viscosity
    for name in ("brine", "olive_oil", "maple_syrup", "glycerol", "honey"):
        assert load_liquid(name).viscosity > water.viscosity and load_liquid(name).drag_model == "reynolds"
    with pytest.raises(UserError, match="unknown liquid"):
        load_liquid("lava")
