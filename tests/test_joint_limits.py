"""Soft joint limits (kernels/joints.py): the ball joint's swing-twist limit torque is minus the
gradient of the limit springs' energy, its damping acts on the angles' rates, and hinge limits push
back by k * violation; checked against a numpy swing-twist decomposition and finite differences."""

import numpy as np
import pytest
import warp as wp

from support.quaternions import qmul, quat_exp, rotvec
from warpwalk.kernels.joints import JOINT_BALL, JOINT_HINGE, joint_limit_forces
from warpwalk.runtime import DEVICE

wp.set_module_options({"enable_backward": False})

K, D = 300.0, 0.0
LOWER, UPPER = np.array([-0.6, -0.4, -0.25]), np.array([0.7, 0.5, 0.3])  # swing1, swing2, twist [rad]
SWING, TWIST = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])


@wp.kernel
def limit_torques(
    jtype: int, q: wp.array2d(dtype=wp.float64), qd: wp.array2d(dtype=wp.float64), axis0: wp.vec3d,
    axis1: wp.vec3d, lower: wp.array(dtype=wp.float64), upper: wp.array(dtype=wp.float64),
    stiffness: wp.float64, damping: wp.float64, tau: wp.array2d(dtype=wp.float64),
):  # fmt: skip
    cid = wp.tid()
    joint_limit_forces(cid, jtype, q, qd, 0, 0, axis0, axis1, lower, upper, stiffness, damping, tau)


def kernel_torques(jtype, q, qd, damping=D, lower=LOWER, upper=UPPER):
    n = q.shape[0]
    tau = wp.zeros((n, qd.shape[1]), dtype=wp.float64, device=DEVICE)
    f64 = lambda a: wp.array(np.ascontiguousarray(a, float), dtype=wp.float64, device=DEVICE)  # noqa: E731
    wp.launch(limit_torques, dim=n, device=DEVICE, inputs=[
        jtype, f64(q), f64(qd), wp.vec3d(*SWING), wp.vec3d(*TWIST), f64(lower), f64(upper), K, damping, tau])  # fmt: skip
    return tau.numpy()


def angles(r):
    """(swing1, swing2, twist) of r = swing * twist, twist about TWIST, swing components along SWING
    and SWING x TWIST."""
    twist = np.concatenate([[r[0]], (r[1:] @ TWIST) * TWIST])
    twist /= np.linalg.norm(twist)
    swing = qmul(r, twist * [1, -1, -1, -1])
    s, t = rotvec(swing), rotvec(twist)
    return np.array([s @ SWING, s @ np.cross(SWING, TWIST), t @ TWIST])


def energy(r):
    """Limit springs' energy [J]: 0.5 k violation^2 per angle."""
    a = angles(r)
    return 0.5 * K * ((np.minimum(a - LOWER, 0) ** 2) + (np.maximum(a - UPPER, 0) ** 2)).sum()


def random_violations(n, rng):
    """Ball rotations with at least one angle past its limit (child-frame rotation vectors up to 1.5 rad)."""
    out = []
    while len(out) < n:
        r = quat_exp(rng.uniform(-1.5, 1.5, 3))
        if energy(r) > 1.0:
            out.append(r)
    return np.array(out)


def test_ball_limit_torque_is_minus_the_energy_gradient():
    rng = np.random.default_rng(0)
    q = random_violations(40, rng)
    tau = kernel_torques(JOINT_BALL, q, np.zeros((len(q), 3)))
    h = 1e-6
    for r, t in zip(q, tau):
        # qd of a ball joint is the child-frame angular velocity: perturb r -> r quat_exp(h e_k)
        grad = [(energy(qmul(r, quat_exp(h * e))) - energy(qmul(r, quat_exp(-h * e)))) / (2 * h) for e in np.eye(3)]
        np.testing.assert_allclose(t, -np.array(grad), rtol=1e-5, atol=1e-4 * K)
    assert np.abs(tau).max() > 10.0  # the limits really pushed


def soft(x, rate, lo, hi, d):
    """One-sided soft limit torque [N m] of one angle: spring and damper while violated, never pulling out."""
    if x < lo:
        return max(K * (lo - x) - d * rate, 0.0)
    if x > hi:
        return min(K * (hi - x) - d * rate, 0.0)
    return 0.0


def test_ball_limit_damping_acts_on_the_angles_rates():
    rng = np.random.default_rng(1)
    q = random_violations(20, rng)
    qd = rng.normal(size=(len(q), 3))
    tau = kernel_torques(JOINT_BALL, q, qd, damping=5.0)
    h = 1e-6
    for r, w, t in zip(q, qd, tau):
        jac = np.stack([(angles(qmul(r, quat_exp(h * e))) - angles(qmul(r, quat_exp(-h * e)))) / (2 * h) for e in np.eye(3)], 1)
        rate = (angles(qmul(r, quat_exp(h * w))) - angles(qmul(r, quat_exp(-h * w)))) / (2 * h)  # d angles / dt
        np.testing.assert_allclose(jac @ w, rate, atol=1e-6)
        f = [soft(a, v, lo, hi, 5.0) for a, v, lo, hi in zip(angles(r), rate, LOWER, UPPER)]
        np.testing.assert_allclose(t, jac.T @ f, rtol=1e-5, atol=1e-4 * K)


def test_ball_within_limits_has_no_torque():
    q = np.array([quat_exp(np.array([0.2, -0.1, 0.15])), [1.0, 0, 0, 0]])
    assert not kernel_torques(JOINT_BALL, q, np.ones((2, 3))).any()


@pytest.mark.parametrize("angle, expected", [(0.8, K * (0.7 - 0.8)), (-0.7, K * 0.1), (0.3, 0.0)])
def test_hinge_limit(angle, expected):
    tau = kernel_torques(JOINT_HINGE, np.array([[angle]]), np.zeros((1, 1)), lower=LOWER[:1], upper=UPPER[:1])
    assert tau[0, 0] == pytest.approx(expected, abs=1e-9)
