"""Reynolds-number drag, added mass and balls in the liquid (SPEC 5b) against closed forms; the seed's
liquid model unchanged bit for bit against recorded values (tests/data/seed_liquid_main.npz: recorded
before the Reynolds model landed, re-recorded when the capsules' cylinders went from surface elements
to rings, 2026-12-25; record: ``python tests/test_reynolds_liquid.py``)."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import warp as wp

import warpwalk as ww
from support.balls import one_ball
from support.bodies import single_body, sphere_model
from support.cli import run_cli
from warpwalk.balls import BallThrows
from warpwalk.character import ShapeConfig
from warpwalk.kernels import step as K
from warpwalk.kernels.codes import Correlation
from warpwalk.kernels.drag import cylinder_drag_coefficient, drag_coefficient, sphere_drag_coefficient
from warpwalk.launch import launch
from warpwalk.liquid import LiquidSchedule, liquid_arrays
from warpwalk.model import build_model
from warpwalk.poses import standing_pose
from warpwalk.state import State, make_data, make_joint_control

DATA = Path(__file__).parent / "data"
G = 9.81
GLYCEROL = dict(density=1260.0, viscosity=1.41)  # kg/m^3, Pa s
f64 = wp.float64


def white_sphere(re):
    """White, Viscous Fluid Flow: C_d = 24/Re + 6/(1 + sqrt(Re)) + 0.4."""
    return 24.0 / re + 6.0 / (1.0 + np.sqrt(re)) + 0.4


def white_cylinder(re):
    """White's 1 + 10 Re^(-2/3) from Re = 1; Lamb's 8 pi / (Re (0.5 - gamma - ln(Re/8))) below."""
    lamb = 8.0 * np.pi / (re * (0.5 - np.euler_gamma - np.log(re / 8.0)))
    return np.where(re < 1.0, lamb, 1.0 + 10.0 * re ** (-2.0 / 3.0))


def _capsule(radius, length, density, position=(0.0, 5.0, 0.0)):
    """A capsule along the body's x axis, uniform density."""
    vol = math.pi * radius**2 * (length + 4.0 / 3.0 * radius)
    mass = density * vol
    shape = ShapeConfig(type="capsule", p1=(-length / 2, 0.0, 0.0), p2=(length / 2, 0.0, 0.0), radius=radius)
    return single_body(shape, mass, [0.1, 0.1, 0.1], position=position), mass, vol


def seed_liquid_outputs(model, ref) -> dict[str, np.ndarray]:
    """Liquid forces of ``ref``'s random states of the Bip in six seed liquids, and 400 steps of a PD-held
    character in two liquids (one a level ramp): liquid, contacts, ABA, integration."""
    out = ww.liquid_wrench(model, ref["q"], ref["qd"], ref["level"], ref["density"], ref["viscosity"])
    q0 = standing_pose(model)
    liquids = [LiquidSchedule.make(level=0.5), LiquidSchedule.make(level=((0.0, 0.3), (0.1, 0.9)), density=1200.0, viscosity=2.0)]
    res = ww.simulate(model, np.tile(q0, (2, 1)), steps=400, kp=200.0, kd=20.0, q_target=q0, liquid=liquids)
    names = ("drag_force", "drag_torque", "buoyancy_force", "buoyancy_torque")
    return {**dict(zip(names, out)), "sim_q": res.q, "sim_qd": res.qd}


def test_seed_model_unchanged_bit_for_bit():
    model = ww.load_character()
    ref = np.load(DATA / "seed_liquid_main.npz")
    for name, x in seed_liquid_outputs(model, ref).items():
        assert np.array_equal(x, ref[name]), name
    assert np.abs(ref["drag_force"]).max() > 100.0  # the states really are in the liquid


@pytest.mark.parametrize("re", [1e-3, 0.05, 0.5, 1.0, 3.0, 10.0, 100.0, 1e3, 1e4, 1e5, 2e5])
def test_drag_coefficients_follow_the_correlations(re):
    assert float(sphere_drag_coefficient(f64(re))) == pytest.approx(white_sphere(re), rel=1e-13)
    assert float(cylinder_drag_coefficient(f64(re))) == pytest.approx(float(white_cylinder(re)), rel=1e-13)
    assert float(drag_coefficient(int(Correlation.SPHERE), f64(re))) == float(sphere_drag_coefficient(f64(re)))


def test_drag_coefficients_at_hand_computed_points():
    # values worked out by hand from the published formulas
    assert float(sphere_drag_coefficient(f64(1.0))) == pytest.approx(27.4, rel=1e-14)  # 24 + 3 + 0.4
    assert float(sphere_drag_coefficient(f64(100.0))) == pytest.approx(0.24 + 6.0 / 11.0 + 0.4, rel=1e-14)
    assert float(cylinder_drag_coefficient(f64(8.0))) == pytest.approx(3.5, rel=1e-14)  # 1 + 10 / 4
    assert float(cylinder_drag_coefficient(f64(1000.0))) == pytest.approx(1.1, rel=1e-14)
    # Lamb at Re = 8/e^3: ln(Re/8) = -3, C_d = pi e^3 / (3.5 - gamma)
    lamb = math.pi * math.e**3 / (3.5 - np.euler_gamma)
    assert float(cylinder_drag_coefficient(f64(8.0 / math.e**3))) == pytest.approx(lamb, rel=1e-13)
    # outside [1e-9, 2e5] the correlations are held at their ends
    assert float(drag_coefficient(int(Correlation.CYLINDER), f64(1e7))) == float(cylinder_drag_coefficient(f64(2e5)))


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (0.0, 0.6, 0.8)])
def test_stokes_drag_on_a_slow_sphere(direction):
    # Re = rho v D / eta = 0.02: F = 3 pi eta D v (the element sum of 1/2 rho v^2 A_n 24/Re is exactly that)
    r, eta, rho, v = 0.1, 10.0, 1000.0, 1e-3
    m = sphere_model(r, 1000.0, position=(0.0, 5.0, 0.0))
    qd = np.zeros(6)
    qd[:3] = v * np.asarray(direction)
    df, dt, _, _ = ww.liquid_wrench(m, m.q_rest, qd, 10.0, rho, eta, drag_model="reynolds")
    assert rho * v * 2 * r / eta == pytest.approx(0.02)
    stokes = 3 * np.pi * eta * 2 * r * v
    np.testing.assert_allclose(df[0, 0], -stokes * np.asarray(direction), rtol=0.02, atol=0.02 * stokes)
    assert np.abs(dt[0, 0]).max() < 0.01 * stokes * r  # the patches are symmetric to within that


@pytest.mark.parametrize("liquid", [dict(density=1000.0, viscosity=1.0e-3), GLYCEROL, dict(density=1330.0, viscosity=20.0)])
@pytest.mark.parametrize("speed", [0.05, 0.5, 2.0])
def test_capsule_cross_flow_drag(liquid, speed):
    # a capsule (cylinder correlation on all of it, D = 2r) across the flow, fully immersed: its elements
    # project to 2 r L (cylinder) + pi r^2 (caps), F = 1/2 rho v^2 (2 r L + pi r^2) C_d(rho v 2r / eta)
    r, length = 0.05, 0.4
    m, _, _ = _capsule(r, length, 1000.0)
    qd = np.zeros(6)
    qd[2] = speed
    df, _, _, _ = ww.liquid_wrench(m, m.q_rest, qd, 10.0, liquid["density"], liquid["viscosity"], drag_model="reynolds")
    re = liquid["density"] * speed * 2 * r / liquid["viscosity"]
    expected = 0.5 * liquid["density"] * speed**2 * (2 * r * length + np.pi * r * r) * white_cylinder(re)
    assert -df[0, 0, 2] == pytest.approx(expected, rel=0.01)
    assert np.abs(df[0, 0, :2]).max() < 1e-9 * expected


def test_reynolds_drag_in_water_is_the_seeds_at_high_re(model):
    # at Re ~ 1e4-1e5 the limbs' cylinder C_d is within a few % of the seed's C_d = 1 in water
    rng = np.random.default_rng(3)
    q = np.tile(standing_pose(model), (4, 1))
    qd = rng.normal(size=(4, model.nv)) * 0.2
    qd[:, 2] += 1.0
    seed = ww.liquid_wrench(model, q, qd, 0.5, 1000.0, 1.0)[0].sum(1)
    rey = ww.liquid_wrench(model, q, qd, 0.5, 1000.0, 1.0e-3, drag_model="reynolds")[0].sum(1)
    ratio = np.linalg.norm(rey, axis=1) / np.linalg.norm(seed, axis=1)
    assert ((ratio > 0.9) & (ratio < 1.1)).all()
    olive = ww.liquid_wrench(model, q, qd, 0.5, 913.0, 0.084, drag_model="reynolds")[0].sum(1)
    assert (np.linalg.norm(olive, axis=1) < 1.5 * np.linalg.norm(rey, axis=1)).all()  # not the seed's 84x


def _terminal_speed(rho_b, rho, eta, r):
    """Bisection of |rho_b - rho| V g = 1/2 rho v^2 pi r^2 C_d(rho v 2r / eta) (sphere correlation)."""
    vol = 4.0 / 3.0 * np.pi * r**3
    lo, hi = 1e-9, 100.0
    for _ in range(200):
        v = 0.5 * (lo + hi)
        drag = 0.5 * rho * v * v * np.pi * r * r * white_sphere(rho * v * 2 * r / eta)
        lo, hi = (v, hi) if drag < abs(rho_b - rho) * vol * G else (lo, v)
    return v


@pytest.mark.parametrize("rho_b", [2000.0, 150.0])
def test_sphere_released_in_glycerol(rho_b):
    # a(0) = g (rho_b - rho) / (rho_b + rho / 2) (added mass 1/2 rho V, implicit in ABA: a sphere 8x lighter
    # than the liquid is stable at dt 5e-4), then the terminal speed of the C_d(Re) balance
    r = 0.1
    m = sphere_model(r, rho_b, position=(0.0, 40.0, 0.0))
    liquid = LiquidSchedule.make("reynolds", level=100.0, **GLYCEROL)
    rho = GLYCEROL["density"]
    dt = m.timestep
    first = ww.simulate(m, m.q_rest, steps=1, liquid=liquid)
    a0 = G * (rho_b - rho) / (rho_b + rho / 2)
    assert first.qd[0, 1] / dt == pytest.approx(-a0, rel=1e-9)
    res = ww.simulate(m, m.q_rest, steps=8000, liquid=liquid, record_every=1000)
    v_t = _terminal_speed(rho_b, rho, GLYCEROL["viscosity"], r)
    assert -res.frames_qd[-1, 0, 1] == pytest.approx(np.sign(rho_b - rho) * v_t, rel=0.02)
    assert abs(res.frames_qd[-1, 0, 1] - res.frames_qd[-2, 0, 1]) < 0.002 * v_t
    dry = ww.simulate(m, m.q_rest, steps=1, liquid=LiquidSchedule.make("reynolds", added_mass=False, level=100.0, **GLYCEROL))
    assert dry.qd[0, 1] / dt == pytest.approx(-G * (rho_b - rho) / rho_b, rel=1e-9)  # without added mass


@pytest.mark.parametrize("tilt_deg", [0.0, 90.0, 30.0])
def test_capsule_added_mass(tilt_deg):
    # released at rest, fully immersed, net weight (m - rho V) g: across the axis the liquid adds
    # rho pi r^2 L + 1/2 rho (4/3 pi r^3), along it 1/2 rho (4/3 pi r^3); at a tilt a = (m 1 + M_a)^-1 F
    r, length, rho, rho_b = 0.05, 0.4, 1000.0, 1500.0
    m, mass, vol = _capsule(r, length, rho_b)
    q = m.q_rest.copy()
    a = math.radians(tilt_deg)
    q[3:7] = [math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]  # about z: the axis from x towards y
    res = ww.simulate(m, q, steps=1, liquid=LiquidSchedule.make("reynolds", level=10.0, density=rho, viscosity=1e-3))
    axis = np.array([math.cos(a), math.sin(a), 0.0])
    caps = 0.5 * rho * 4.0 / 3.0 * math.pi * r**3
    m_a = caps * np.eye(3) + rho * math.pi * r * r * length * (np.eye(3) - np.outer(axis, axis))
    expected = np.linalg.solve(mass * np.eye(3) + m_a, [0.0, -(mass - rho * vol) * G, 0.0])
    np.testing.assert_allclose(res.qd[0, :3] / m.timestep, expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.qd[0, 3:], 0.0, atol=1e-9)  # no turning: the added mass sits at the CoM


def _skew(c):
    return np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])


def test_added_mass_off_the_centre_of_mass_turns_the_body():
    # a capsule (axis x) whose centre c sits 5 cm along and 10 cm above the CoM, released at rest fully immersed:
    # buoyancy at c turns it about z. Reference (numpy, about the CoM): (I_body + I_a) [alpha; a] = [c x F_b; F],
    # I_a = [[J - [c]M[c], [c]M], [-M[c], M]], M = caps 1 + rho pi r^2 L (1 - x x^T), J = rho pi r^2 L L^2/12 (1 - x x^T)
    r, length, rho, mass = 0.05, 0.4, 1000.0, 2.0
    c = np.array([0.05, 0.1, 0.0])
    shape = ShapeConfig(type="capsule", p1=tuple(c - [length / 2, 0, 0]), p2=tuple(c + [length / 2, 0, 0]), radius=r)
    inertia = np.array([0.01, 0.02, 0.03])
    m = single_body(shape, mass, inertia, position=(0.0, 5.0, 0.0))
    res = ww.simulate(m, m.q_rest, steps=1, liquid=LiquidSchedule.make("reynolds", level=10.0, density=rho, viscosity=1e-3))
    vol = np.pi * r * r * (length + 4.0 / 3.0 * r)
    across = np.eye(3) - np.outer([1.0, 0, 0], [1.0, 0, 0])
    m_across = rho * np.pi * r * r * length
    big_m = 0.5 * rho * 4.0 / 3.0 * np.pi * r**3 * np.eye(3) + m_across * across
    big_j = m_across * length**2 / 12.0 * across
    cx = _skew(c)
    added = np.block([[big_j - cx @ big_m @ cx, cx @ big_m], [-big_m @ cx, big_m]])
    body = np.block([[np.diag(inertia), np.zeros((3, 3))], [np.zeros((3, 3)), mass * np.eye(3)]])
    buoyancy = np.array([0.0, rho * vol * G, 0.0])
    wrench = np.r_[np.cross(c, buoyancy), buoyancy - [0.0, mass * G, 0.0]]
    expected = np.linalg.solve(body + added, wrench)  # (alpha, a of the CoM)
    np.testing.assert_allclose(res.qd[0, 3:] / m.timestep, expected[:3], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res.qd[0, :3] / m.timestep, expected[3:], rtol=1e-9, atol=1e-9)
    assert abs(expected[2]) > 1.0  # it really turns


def test_ball_sinking_in_glycerol():
    # a 30 kg ball (r 0.12 m, 4145 kg/m^3) released at rest 3 m beside the character, deep in glycerol
    model = ww.load_character()
    ball = BallThrows(count=1, mass=30.0)
    rho, eta, r = GLYCEROL["density"], GLYCEROL["viscosity"], ball.radius
    rho_b = ball.mass / (4.0 / 3.0 * np.pi * r**3)
    q0 = standing_pose(model)
    state = State(model, q0)
    data = make_data(model, 1)
    liquid = liquid_arrays([LiquidSchedule.make("reynolds", level=60.0, **GLYCEROL)])
    args = [model.arrays, liquid, one_ball((3.0, 40.0, 0.0), (0.0, 0.0, 0.0), ball), make_joint_control(model, 1), state.arrays, data]
    vel = []
    for steps in (1, 5999, 2000):  # 0.5 ms, 3 s, 4 s
        launch(K.simulate_joint_control, 1, [*args, steps])
        vel.append(state.arrays.ball_vel.numpy()[0, 0].copy())
    assert vel[0][1] / model.timestep == pytest.approx(-G * (rho_b - rho) / (rho_b + rho / 2), rel=1e-9)
    v_t = _terminal_speed(rho_b, rho, eta, r)
    assert -vel[2][1] == pytest.approx(v_t, rel=1e-3)
    assert abs(vel[2][1] - vel[1][1]) < 1e-3 * v_t
    assert np.abs(vel[2][[0, 2]]).max() < 1e-12


def test_walk_cli_names_the_drag_model(tmp_path):
    usd = tmp_path / "oil.usda"
    r = run_cli("walk", "--duration", "3", "--level", "0.5", "--liquid", "olive_oil", "--usd", str(usd), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["drag_model"], s["added_mass"], s["viscosity"], s["density"]) == ("reynolds", True, 0.084, 913.0)
    assert not s["fell"] and s["drag"] > 0
    from pxr import Usd

    stage = Usd.Stage.Open(str(usd))
    meta = stage.GetRootLayer().customLayerData
    assert (meta["drag_model"], meta["viscosity"]) == ("reynolds", 0.084)
    # the seed's model on the same preset takes its viscosity as the ratio to water's; no preset: the seed's water
    s = json.loads(run_cli("walk", "--duration", "3", "--liquid", "olive_oil", "--drag-model", "seed", "--json").stdout)
    assert (s["drag_model"], s["added_mass"], s["viscosity"]) == ("seed", False, pytest.approx(84.0))
    s = json.loads(run_cli("walk", "--duration", "3", "--level", "0.5", "--json").stdout)
    assert (s["drag_model"], s["density"], s["viscosity"]) == ("seed", 1000.0, 1.0)
    r = run_cli("walk", "--duration", "3", "--drag-model", "stokes")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == "warpwalk: error: --drag-model: unknown drag model 'stokes' (choose from seed, reynolds)"


WALKING_PRESETS = ("water", "sea_water", "brine", "olive_oil", "maple_syrup", "glycerol", "honey")


def _preset_walks(names):
    """30 s walks at 0.5 m/s in 0.5 m of each preset (its own drag model), one batch."""
    model = ww.load_character()
    liquids = []
    for p in map(ww.load_liquid, names):
        liquids.append(LiquidSchedule.make(p.drag_model, level=0.5, density=p.density, viscosity=p.viscosity))
    cmds = [ww.CommandSchedule.make(speed=0.5)] * len(names)
    return ww.run_walks(model, ww.load_controller(model), duration=30.0, commands=cmds, liquid=liquids).metrics


def test_every_walking_preset_walks_at_half_a_metre():
    m = _preset_walks(WALKING_PRESETS)
    assert not m["fell"].any() and not m["failed"].any()
    assert (m["speed_error"] < 0.02).all(), dict(zip(WALKING_PRESETS, m["speed_error"]))


def _on_surface(shape, p):
    """Whether the points p (n, 3) lie on the shape's surface (body frame)."""
    if shape.type == "sphere":
        return np.abs(np.linalg.norm(p - shape.center, axis=1) - shape.radius) < 1e-9
    if shape.type == "capsule":
        a, b = np.asarray(shape.p1), np.asarray(shape.p2)
        t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        return np.abs(np.linalg.norm(p - (a + t[:, None] * (b - a)), axis=1) - shape.radius) < 1e-9
    lo, hi = np.asarray(shape.corner_min), np.asarray(shape.corner_max)
    inside = ((p >= lo - 1e-12) & (p <= hi + 1e-12)).all(1)
    return inside & (np.isclose(p, lo, atol=1e-12) | np.isclose(p, hi, atol=1e-12)).any(1)


def test_element_groups_stay_on_one_shape():
    # a body with a sphere, a capsule and a box: no culling group straddles two shapes, the sphere has none
    # (its drag is taken ring by ring: tests/test_sphere_drag.py), and each group's Re length is its
    # shape's (capsule: its diameter; box: its smallest edge; both with the cylinder's correlation)
    shapes = (
        ShapeConfig(type="sphere", center=(0.0, 0.2, 0.0), radius=0.07),
        ShapeConfig(type="capsule", p1=(0.0, 0.0, 0.0), p2=(0.0, -0.23, 0.0), radius=0.04),
        ShapeConfig(type="box", corner_min=(-0.03, -0.35, -0.05), corner_max=(0.03, -0.3, 0.1)),
    )
    m = single_body(shapes[0], 5.0, (0.1, 0.1, 0.1))
    m = build_model(dataclasses.replace(m.config, body=(dataclasses.replace(m.config.body[0], shapes=shapes),)))
    start, count, length = m.group_elem_start.numpy(), m.group_elem_count.numpy(), m.group_length.numpy()
    pos = m.elements.numpy()["pos"]
    expected = [None, 0.08, 0.05]
    seen = set()
    for g in range(len(start)):
        p = pos[start[g] : start[g] + count[g]]
        owners = [k for k, sh in enumerate(shapes) if _on_surface(sh, p).all()]
        assert len(owners) == 1, g
        k = owners[0]
        seen.add(k)
        assert length[g] == pytest.approx(expected[k])
    assert seen == {1, 2} and count.sum() == len(pos) and (count <= 8).all()


if __name__ == "__main__":  # re-record the seed liquid's outputs for the same states
    ref = dict(np.load(DATA / "seed_liquid_main.npz"))
    ref.update(seed_liquid_outputs(ww.load_character(), ref))
    np.savez_compressed(DATA / "seed_liquid_main.npz", **ref)
    print("wrote", DATA / "seed_liquid_main.npz")
