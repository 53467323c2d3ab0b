"""A sphere's drag by closed forms and rings about the flow (kernels/sphere_drag.py) against closed forms
and a fine numerical integration over the sphere's surface."""

import numpy as np
import pytest

from support.drag_sums import shape_wrench
from warpwalk.kernels.codes import DRAG_REYNOLDS, SHAPE_SPHERE
CENTRE = np.array([0.03, -0.05, 0.02])  # body frame [m]
RADIUS = 0.12


def sphere_wrench(vc, omega, up, depth, drag_model=0, re_scale=0.0):
    """(torque about the body origin, force) of sphere_drag_sums for rows of motions (n, 3) each."""
    return shape_wrench(SHAPE_SPHERE, CENTRE, CENTRE, RADIUS, vc, omega, up, depth, drag_model, re_scale)


def integrated_wrench(vc, omega, up, depth, n=500):
    """(moment about the body origin, force) of the integral of max(0, n.v) v dA over the sphere's surface
    below ``depth`` along ``up``: midpoint rule on an n x 2n latitude-longitude grid about an axis that is
    neither the flow nor the vertical, each point wet or dry (the reference)."""
    axis = np.array([0.36, 0.48, 0.8])
    u = np.cross(axis, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    theta = (np.arange(n) + 0.5) * np.pi / n
    phi = (np.arange(2 * n) + 0.5) * np.pi / n
    t, p = np.meshgrid(theta, phi, indexing="ij")
    nrm = (np.cos(t)[..., None] * axis + (np.sin(t) * np.cos(p))[..., None] * u + (np.sin(t) * np.sin(p))[..., None] * w)
    nrm = nrm.reshape(-1, 3)
    area = (RADIUS**2 * np.sin(t) * (np.pi / n) ** 2).reshape(-1)
    r = CENTRE + RADIUS * nrm
    v = vc + np.cross(omega, r)
    a = area * np.maximum(0.0, np.einsum("ij,ij->i", nrm, v)) * (r @ up < depth)
    f = a[:, None] * v
    return np.cross(r, f).sum(0), f.sum(0)


def test_wholly_wet_closed_form():
    # a wholly wet sphere, V its centre's velocity: n.v = n.V everywhere, so over the facing half
    # (the seed's drag without -1/2 rho C_d mu) F = pi R^2 |V| V + (2 pi / 3) R^3 omega x V, and about the
    # centre T = R^2 integral of a (omega - n (n.omega)) = pi R^4 |V| (3/4 omega - 1/4 V^ (V^.omega))
    rng = np.random.default_rng(0)
    vc, omega = rng.normal(size=(20, 3)), rng.normal(size=3)
    t, f = sphere_wrench(vc, omega, np.array([0.0, 1.0, 0.0]), 10.0)
    v = vc + np.cross(omega, CENTRE)
    speed = np.linalg.norm(v, axis=1)[:, None]
    expected = np.pi * RADIUS**2 * speed * v + 2 * np.pi / 3 * RADIUS**3 * np.cross(omega, v)
    torque = np.pi * RADIUS**4 * speed * (0.75 * omega - 0.25 * (v / speed) * ((v / speed) @ omega)[:, None])
    np.testing.assert_allclose(f, expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(t, np.cross(CENTRE, expected) + torque, rtol=1e-11, atol=1e-15)


def test_spinning_about_the_centre_has_no_drag():
    omega = np.array([0.5, -2.0, 3.0])
    t, f = sphere_wrench(-np.cross(omega, CENTRE), omega, np.array([0.0, 1.0, 0.0]), float(CENTRE[1]))
    assert np.abs(f).max() < 1e-15 and np.abs(t).max() < 1e-15


def test_dry_and_still_spheres_have_no_drag():
    up = np.array([0.0, 1.0, 0.0])
    t, f = sphere_wrench(np.array([[0.3, 0.2, 0.1]]), np.zeros(3), up, CENTRE[1] - RADIUS)
    assert not f.any() and not t.any()


@pytest.mark.parametrize("wet", [True, False])
def test_converges_to_the_integral(wet):
    # random motions, the level anywhere across the sphere at a random tilt: within 0.15 % of the same
    # motion's wholly wet drag (force |F|, moment |T| + |F| R; measured 0.07 %)
    rng = np.random.default_rng(1 if wet else 2)
    errs = []
    for _ in range(24):
        vc, omega = rng.normal(size=3) * 0.6, rng.normal(size=3) * 2.5
        up = rng.normal(size=3)
        up /= np.linalg.norm(up)
        depth = 10.0 if wet else float(up @ CENTRE + rng.uniform(-1.0, 1.0) * RADIUS)
        t, f = sphere_wrench(vc, omega, up, depth)
        t_ref, f_ref = integrated_wrench(vc, omega, up, depth)
        t_full, f_full = integrated_wrench(vc, omega, up, 10.0)
        scale = np.linalg.norm(f_full)
        errs.append((np.linalg.norm(f[0] - f_ref) / scale,
                     np.linalg.norm(t[0] - t_ref) / (np.linalg.norm(t_full) + scale * RADIUS)))  # fmt: skip
    assert np.max(errs) < (2e-5 if wet else 1.5e-3), np.max(errs, axis=0)  # wet: the reference's own error


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_vertical_flow(direction):
    # flow along the vertical (the rings about it are horizontal, each wholly wet or dry), the level a
    # third of the radius above the centre: moving up, the facing rings below the level are wet, so
    # F = |V| V R^2 2 pi (the integral of c over c in [0, 1/3]) = |V| V pi R^2 / 9; moving down, all of them
    up = np.array([0.0, 1.0, 0.0])
    v = np.array([0.0, 0.7 * direction, 0.0])
    t, f = sphere_wrench(v, np.zeros(3), up, float(CENTRE[1] + RADIUS / 3))
    share = 1.0 / 9.0 if direction > 0 else 1.0
    np.testing.assert_allclose(f[0], share * np.pi * RADIUS**2 * 0.7 * v, rtol=1e-12)


def test_continuous_in_level():
    # the level swept through the sphere in small steps: no jumps where the rings start or stop crossing
    depth = np.linspace(CENTRE[1] - 1.2 * RADIUS, CENTRE[1] + 1.2 * RADIUS, 2001)
    n = len(depth)
    up = np.array([0.0, 1.0, 0.0])
    _, f = sphere_wrench(np.tile([0.3, 0.4, 0.8], (n, 1)), np.array([1.0, 0.5, -2.0]), up, depth)
    mag = np.linalg.norm(f, axis=1)
    assert mag[0] == 0.0 and mag[-1] > 0.0
    assert np.abs(np.diff(f, axis=0)).max() < 0.005 * mag.max()


def test_reynolds_drag_carries_the_spheres_coefficient():
    # DRAG_REYNOLDS: the same sums times White's sphere C_d(Re), Re = (rho / eta) |V| 2 R
    rng = np.random.default_rng(3)
    vc, omega, up = rng.normal(size=(6, 3)) * 0.2, rng.normal(size=3), np.array([0.0, 1.0, 0.0])
    depth = float(CENTRE[1] + 0.4 * RADIUS)
    scale = 1000.0 / 1.0e-3
    t0, f0 = sphere_wrench(vc, omega, up, depth)
    t1, f1 = sphere_wrench(vc, omega, up, depth, DRAG_REYNOLDS, scale)
    re = np.minimum(scale * 2 * RADIUS * np.linalg.norm(vc + np.cross(omega, CENTRE), axis=1), 2e5)
    cd = 24 / re + 6 / (1 + np.sqrt(re)) + 0.4
    np.testing.assert_allclose(f1, cd[:, None] * f0, rtol=1e-12)
    np.testing.assert_allclose(t1, cd[:, None] * t0, rtol=1e-12)
