"""A capsule's cylinder drag by exact ring integrals and a Gauss-Legendre rule (kernels/cylinder_drag.py)
against closed forms, numerical integration over the ring and surface elements much finer than the model's."""

import numpy as np
import pytest
import warp as wp

from support.drag_sums import shape_wrench
from warpwalk.character import ShapeConfig
from warpwalk.kernels.codes import SHAPE_CAPSULE
from warpwalk.kernels.cylinder_drag import arcmoments, wet_facing_arc_moments
from warpwalk.surface import shape_elements

wp.set_module_options({"enable_backward": False})

vec3 = wp.vec3d


@wp.kernel
def _arc_kernel(c: wp.array(dtype=vec3), out: wp.array(dtype=arcmoments)):
    i = wp.tid()
    out[i] = wet_facing_arc_moments(c[i][0], c[i][1], c[i][2])


def cylinder_wrench(p1, p2, radius, vc, omega, up, depth, drag_model=0, re_scale=0.0):
    """(torque about the body origin, force) of the ring quadrature for rows of motions (n, 3) each."""
    return shape_wrench(SHAPE_CAPSULE, p1, p2, radius, vc, omega, up, depth, drag_model, re_scale)


def element_wrench(el, vc, omega, up, depth):
    """(moment about the body origin, force) of sum A frac max(0, n.v) v over patches ``el`` (immersed
    fraction of each patch's vertical extent below ``depth`` along ``up``, as kernels/drag.py)."""
    v = vc + np.cross(omega, el.pos)
    height = el.pos @ up
    extent = el.half_size * np.sqrt(np.maximum(0.0, 1.0 - (el.normal @ up) ** 2))
    frac = np.clip((depth - height) / np.maximum(2.0 * extent, 1e-300) + 0.5, 0.0, 1.0)
    frac = np.where(height - el.half_size >= depth, 0.0, np.where(height + el.half_size <= depth, 1.0, frac))
    f = (el.area * frac * np.maximum(0.0, np.einsum("ij,ij->i", el.normal, v)))[:, None] * v
    return np.cross(el.pos, f).sum(0), f.sum(0)


def cylinder_patches(p1, p2, radius, size):
    """The lateral patches of the capsule p1-p2 (shape_elements puts them first)."""
    shape = ShapeConfig(type="capsule", p1=tuple(p1), p2=tuple(p2), radius=radius)
    el = shape_elements(shape, size)
    length = np.linalg.norm(np.subtract(p2, p1))
    n = int(np.ceil(length / size)) * max(3, int(np.ceil(2 * np.pi * radius / size)))
    el.pos, el.normal, el.area, el.half_size = el.pos[:n], el.normal[:n], el.area[:n], el.half_size[:n]
    return el


def test_wet_arc_moments_match_numerical_integration():
    rng = np.random.default_rng(0)
    phi = rng.uniform(-np.pi, np.pi, 200)
    rho = rng.uniform(-1.2, 1.2, 200)
    rho[:4] = [-1.0, 1.0, 0.0, 0.999999]
    c = np.stack([np.cos(phi), np.sin(phi), rho], axis=1)
    out = wp.zeros(len(c), dtype=arcmoments, device="cpu")
    wp.launch(_arc_kernel, len(c), [wp.array(c, dtype=vec3, device="cpu"), out], device="cpu")
    got = out.numpy()
    n = 400000
    t = -0.5 * np.pi + (np.arange(n) + 0.5) * np.pi / n
    cos, sin = np.cos(t), np.sin(t)
    basis = np.stack([cos, cos * cos, cos * sin, cos**3, cos * cos * sin, cos * sin * sin])
    for k in range(len(c)):
        wet = np.cos(t - phi[k]) <= rho[k]
        ref = (basis * wet).sum(1) * np.pi / n
        np.testing.assert_allclose(got[k], ref, atol=2e-5)  # midpoint rule across the arc's two edges


def test_cross_flow_drag_is_the_projected_area():
    # uniform flow across the axis, wholly wet: F = |v| v 2 r L (the seed's drag without -1/2 rho C_d mu)
    p1, p2, r = np.array([0.0, 0.1, 0.0]), np.array([0.0, -0.3, 0.02]), 0.05
    axis = (p2 - p1) / np.linalg.norm(p2 - p1)
    rng = np.random.default_rng(1)
    v = rng.normal(size=(20, 3))
    v -= (v @ axis)[:, None] * axis
    t, f = cylinder_wrench(p1, p2, r, v, np.zeros((20, 3)), np.array([0.0, 1.0, 0.0]), 10.0)
    length = np.linalg.norm(p2 - p1)
    expected = np.linalg.norm(v, axis=1)[:, None] * v * 2 * r * length
    np.testing.assert_allclose(f, expected, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(t, np.cross(0.5 * (p1 + p2), expected), rtol=1e-12, atol=1e-14)


def test_flow_along_the_axis_has_no_lateral_drag():
    p1, p2 = np.zeros(3), np.array([0.3, 0.4, 0.0])
    t, f = cylinder_wrench(p1, p2, 0.05, np.array([[0.6, 0.8, 0.0]]), np.zeros((1, 3)), np.array([0.0, 1.0, 0.0]), 1.0)
    assert np.abs(f).max() < 1e-15 and np.abs(t).max() < 1e-15


def test_spinning_cylinder_torque():
    # spinning at w about y through p1 = 0, the axis along x: a point p = s x - r cos(t) z + r sin(t) y of the
    # facing half moves at v = -w (r cos(t) x + s z) with n.v = w s cos(t), so (the rule is exact on the
    # polynomials in s of this single piece) T_y = r w^2 (2/3 r^2 L^2 + L^4 / 2),
    # F = -(r^2 w^2 pi L^2 / 4, 0, 2/3 r w^2 L^3): the sums of max(0, n.v) v dA, before -1/2 rho C_d mu
    r, length, w = 0.04, 0.5, 3.0
    t, f = cylinder_wrench(np.zeros(3), np.array([length, 0.0, 0.0]), r, np.zeros((1, 3)),
                           np.array([[0.0, w, 0.0]]), np.array([0.0, 1.0, 0.0]), 10.0)  # fmt: skip
    assert t[0, 1] == pytest.approx(r * w**2 * (2 / 3 * r**2 * length**2 + length**4 / 2), rel=1e-12)
    assert np.abs(t[0, [0, 2]]).max() < 1e-12 * abs(t[0, 1])
    expected = -np.array([r**2 * w**2 * np.pi * length**2 / 4, 0.0, 2 / 3 * r * w**2 * length**3])
    np.testing.assert_allclose(f[0], expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("wet", [True, False])
def test_converges_to_fine_elements(wet):
    # random gait-like motions of a shank-like cylinder, wholly wet or with the level across it at a
    # random tilt; reference: patches 16 times finer than the model's 0.03 m; errors relative to the same
    # motion's drag wholly wet (force |F|, moment |T| + |F| L)
    p1, p2, r = np.array([0.0, 0.05, 0.0]), np.array([0.0, -0.35, 0.01]), 0.05
    fine = cylinder_patches(p1, p2, r, 0.03 / 16)
    rng = np.random.default_rng(2 if wet else 3)
    n = 60
    vc = rng.normal(size=(n, 3)) * 0.6
    omega = rng.normal(size=(n, 3)) * 2.5
    errs = []
    length = np.linalg.norm(p2 - p1)
    for k in range(n):
        up = rng.normal(size=3)
        up /= np.linalg.norm(up)
        depth = 10.0 if wet else float(up @ (p1 + rng.uniform(0.1, 0.9) * (p2 - p1)))
        t, f = cylinder_wrench(p1, p2, r, vc[k : k + 1], omega[k : k + 1], up, depth)
        t_ref, f_ref = element_wrench(fine, vc[k], omega[k], up, depth)
        t_full, f_full = element_wrench(fine, vc[k], omega[k], up, 10.0)
        scale_f = np.linalg.norm(f_full)
        errs.append((np.linalg.norm(f[0] - f_ref) / scale_f,
                     np.linalg.norm(t[0] - t_ref) / (np.linalg.norm(t_full) + scale_f * length)))  # fmt: skip
    errs = np.max(errs, axis=0)
    assert errs.max() < (0.002 if wet else 0.005), errs


def test_continuous_in_level():
    # the level swept across a tilted cylinder in small steps: no jumps where rings start or stop crossing
    p1, p2, r = np.zeros(3), np.array([0.1, -0.4, 0.05]), 0.05
    depth = np.linspace(-0.5, 0.1, 3001)
    n = len(depth)
    up = np.array([0.0, 1.0, 0.0])
    _, f = cylinder_wrench(p1, p2, r, np.tile([0.3, 0.1, 0.8], (n, 1)), np.tile([1.0, 0.5, -2.0], (n, 1)), up, depth)
    mag = np.linalg.norm(f, axis=1)
    assert mag[0] == 0.0 and mag[-1] > 0.0
    assert np.abs(np.diff(f, axis=0)).max() < 0.005 * mag.max()


@pytest.mark.parametrize("level", [0.5, 1.0])
def test_the_bip_drag_agrees_with_the_elements(model, monkeypatch, level):
    # the same states with each capsule's cylinder as the model's surface elements (the drag before the
    # rings) and each sphere as elements 8 times finer (the toes' spheres had 6 patches, up to 17 % off): every
    # body's drag force within the elements' error (measured 0.5 % of its largest drag over the batch at
    # most; bound 1.5 %), the totals within 0.6 % (measured 0.3 %)
    import warpwalk as ww
    import warpwalk.model as model_module
    from warpwalk.poses import standing_pose

    monkeypatch.setattr(model_module, "drag_elements", lambda s, size: shape_elements(s, size / 8 if s.type == "sphere" else size))
    elements = model_module.load_character()
    elements.arrays.body_shape_count = wp.zeros_like(elements.arrays.body_shape_count)
    rng = np.random.default_rng(4)
    q = np.tile(standing_pose(model), (32, 1))
    q[:, 7:] += rng.normal(size=(32, model.nq - 7)) * 0.2
    qd = rng.normal(size=(32, model.nv)) * 0.5
    qd[:, 2] += 0.8
    rings, _, _, _ = ww.liquid_wrench(model, q, qd, level, 1000.0, 1.0)
    patches, _, _, _ = ww.liquid_wrench(elements, q, qd, level, 1000.0, 1.0)
    scale = np.linalg.norm(patches, axis=2).max(0)  # each body's largest drag over the batch
    assert (np.linalg.norm(rings - patches, axis=2) <= 0.015 * scale + 1e-9).all()
    total_r, total_p = rings.sum(1), patches.sum(1)
    assert (np.linalg.norm(total_r - total_p, axis=1) < 0.006 * np.linalg.norm(total_p, axis=1)).all()
    assert not np.array_equal(rings, patches)  # the rings did replace the cylinders' elements
