"""Ground contact: penalty normal force and anchored-spring Coulomb friction."""

import dataclasses

import numpy as np
import pytest

import warpwalk as ww
from support.bodies import hold_gains, single_body
from warpwalk.character import ShapeConfig
from warpwalk.poses import standing_pose
from warpwalk.character import load_character_config
from warpwalk.model import box_contact_points, build_model
from warpwalk.poses import contact_points_world


def box_on_slope(mu: float, slope_deg: float) -> ww.Model:
    """A 5 kg box (0.2 x 0.1 x 0.2 m) on the ground; the slope is made by tilting gravity about z."""
    th = np.radians(slope_deg)
    box = ShapeConfig(type="box", corner_min=(-0.1, -0.05, -0.1), corner_max=(0.1, 0.05, 0.1))
    return single_body(box, 5.0, (0.02, 0.03, 0.02), friction=mu, gravity=(9.81 * np.sin(th), -9.81 * np.cos(th), 0.0),
                       position=(0.0, 0.05, 0.0))  # fmt: skip


def test_box_points_cover_edges():
    pts = np.array(box_contact_points((-0.1, -0.05, -0.1), (0.1, 0.05, 0.1), 0.05))
    assert len(np.unique(pts.round(12), axis=0)) == len(pts)  # no duplicates
    # 8 corners + 3 interior points on each of the 8 edges 0.2 m long; the 4 edges 0.1 m long get 1
    assert len(pts) == 8 + 8 * 3 + 4 * 1
    # every point lies on an edge (two coordinates at a bound)
    on_bound = np.isclose(np.abs(pts), [0.1, 0.05, 0.1]).sum(1)
    assert (on_bound >= 2).all()


def test_box_sticks_on_slope_within_friction_cone():
    # tan(20 deg) = 0.36 < mu = 0.8: static friction holds the box
    m = box_on_slope(0.8, 20.0)
    q0 = m.q_rest.copy()
    q0[1] = 0.05 - 1.4e-5  # at rest, at about the static penetration (46 N over 16 sole points)
    r = ww.simulate(m, q0, steps=4000, record_every=400)
    x = r.frames_q[:, 0, 0]
    assert np.abs(x[2:] - x[2]).max() < 1e-6  # after settling, it does not creep
    assert abs(x[-1]) < 1e-3


@pytest.mark.parametrize("mu", [0.2, 0.3])
def test_box_slides_with_coulomb_acceleration(mu):
    # a = g (sin(theta) - mu cos(theta)) once sliding
    m = box_on_slope(mu, 20.0)
    q0 = m.q_rest.copy()
    q0[1] = 0.05 - 1.4e-5
    r = ww.simulate(m, q0, steps=4000, record_every=200)
    t, x = r.frames_time[4:], r.frames_q[4:, 0, 0]
    a = 2 * np.polyfit(t, x, 2)[0]
    expected = 9.81 * (np.sin(np.radians(20)) - mu * np.cos(np.radians(20)))
    assert a == pytest.approx(expected, rel=0.05)


def test_dropped_character_rests_without_sliding(model):
    # dropped from 5 cm with a joint-space PD hold: it lands, settles, and its feet stay put
    q0 = standing_pose(model, clearance=0.05)
    kp, kd = hold_gains(model)
    settle, hold = 4000, 20000  # 2 s to settle, then 10 s
    r = ww.simulate(model, q0, steps=settle + hold, q_target=q0, kp=kp, kd=kd, record_every=settle)
    assert not r.failed.any()
    pelvis_y = r.frames_q[:, 0, 1]
    assert 0.9 < pelvis_y[-1] < q0[1]  # standing, lower than released
    feet = np.isin(model.contact_body.numpy(), [model.body_index(b) for b in ("lFoot", "rFoot", "lToes", "rToes")])
    p_settled = contact_points_world(model, r.frames_q[1])[0][feet]
    p_end = contact_points_world(model, r.frames_q[-1])[0][feet]
    on_ground = p_settled[:, 1] < 1e-3
    assert on_ground.sum() >= 8
    slide = np.linalg.norm((p_end - p_settled)[on_ground][:, [0, 2]], axis=1)
    assert slide.max() < 1e-3


def test_contact_never_pulls(model):
    # a foot point moving up out of the ground gets no downward (pulling) force: released just
    # below the ground with upward velocity, the character only ever gets pushed up
    q0 = standing_pose(model, clearance=-0.004)
    qd0 = np.zeros(model.nv)
    qd0[1] = 3.0  # 3 m/s upward: the damper alone would pull if not clamped
    r = ww.simulate(model, q0, qd0, steps=40, record_every=1)
    vy = r.frames_qd[:, 0, 1]
    # upward velocity only decreases by gravity (<= g dt per step) or increases by contact
    assert (np.diff(vy) >= -9.81 * model.timestep - 1e-9).all()


def test_contact_parameters_from_config(model):
    cfg = load_character_config()
    stiffer = build_model(dataclasses.replace(cfg, contact=dataclasses.replace(cfg.contact, normal_stiffness=4e5)))
    q = standing_pose(model)
    sink = [
        ww.simulate(m, q, steps=2000, q_target=q, kp=hold_gains(m)[0], kd=hold_gains(m)[1]).q[0, 1]
        for m in (model, stiffer)
    ]
    # twice the stiffness, about half the static penetration: the stiffer ground holds it higher
    assert sink[1] > sink[0]
