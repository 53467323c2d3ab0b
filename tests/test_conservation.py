"""Conservation laws of the free-floating character (no contact: it floats 50 m up).

Semi-implicit Euler is first order: in a closed system momentum and energy
are not exactly conserved per step, but their drift over a fixed time must be
small and halve (within noise) when dt halves.
"""

import numpy as np
import pytest

import warpwalk as ww
from support.bodies import random_states, variant
from warpwalk.character import LimitConfig
from warpwalk.dynamics import momentum, quat_rotate

DTS = (5e-4, 2.5e-4)
NO_LIMITS = LimitConfig(stiffness=0.0, damping=0.0)  # limit springs are conservative, but their dampers are not


def energy(model, q, qd):
    """Kinetic (1/2 qd^T M qd) plus gravitational potential energy [J]."""
    M = ww.mass_matrix(model, q)
    fk = ww.forward_kinematics(model, q)
    pe = -(model.body_mass.numpy()[None] * (fk["pos"] @ np.asarray(model.config.gravity))).sum(1)
    return 0.5 * np.einsum("ni,nij,nj->n", qd, M, qd) + pe


def test_momentum_is_the_root_rows_of_M_qd(model):
    # the free root's rows of the generalized momentum M qd: P (world axes) and L about the root
    # origin (root axes); and L moves with the reference point as L_a = L_o - a x P
    q, qd, _ = random_states(model, 20, np.random.default_rng(5))
    h = np.einsum("nij,nj->ni", ww.mass_matrix(model, q), qd)
    P, L = momentum(model, q, qd, point=q[:, 0:3])
    np.testing.assert_allclose(P, h[:, 0:3], rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(quat_rotate(q[:, 3:7] * [1, -1, -1, -1], L), h[:, 3:6], rtol=1e-12, atol=1e-10)
    _, L0 = momentum(model, q, qd)
    np.testing.assert_allclose(L, L0 - np.cross(q[:, 0:3], P), rtol=1e-12, atol=1e-10)


def _drifts(run):
    return [run(dt) for dt in DTS]


def test_momentum_conserved_under_internal_torques():
    # zero gravity, no contact; internal torques: random constant torques plus PD springs
    # toward a random pose. d/dt P = 0 and d/dt L = 0 in exact dynamics.
    rng = np.random.default_rng(0)
    q0 = np.array(variant().q_rest)
    q0[1] = 50.0
    qd0 = rng.normal(size=q0.size - 7) * 0.5
    tau = rng.normal(size=qd0.size) * 0.5
    target = random_states(variant(), 1, rng)[0][0]

    def run(dt):
        m = variant(gravity=(0.0, 0.0, 0.0), timestep=dt, joint_limits=NO_LIMITS)
        steps = int(round(2.0 / dt))
        r = ww.simulate(m, q0, qd0, steps=steps, tau=tau, q_target=target, kp=2.0, kd=0.0, record_every=steps // 20)
        P, L = momentum(m, r.frames_q[:, 0], r.frames_qd[:, 0])
        assert np.abs(r.frames_qd).max() > 1.0  # the joints really moved
        return np.abs(P - P[0]).max() / np.abs(P[0]).max(), np.abs(L - L[0]).max() / np.abs(L[0]).max()

    (p1, l1), (p2, l2) = _drifts(run)
    assert p1 < 0.05 and l1 < 0.05
    assert p2 < 0.6 * p1 and l2 < 0.6 * l1  # first order in dt


def test_energy_drift_first_order():
    # gravity, no torques, no contact (free fall from 50 m with joints swinging)
    rng = np.random.default_rng(1)
    q0 = np.array(variant().q_rest)
    q0[1] = 50.0
    qd0 = rng.normal(size=q0.size - 7) * 0.5

    def run(dt):
        m = variant(timestep=dt, joint_limits=NO_LIMITS)
        steps = int(round(2.0 / dt))
        r = ww.simulate(m, q0, qd0, steps=steps, record_every=steps // 40)
        E = energy(m, r.frames_q[:, 0], r.frames_qd[:, 0])
        ke_fall = 0.5 * m.total_mass * (9.81 * 2.0) ** 2
        return np.abs(E - E[0]).max() / ke_fall

    e1, e2 = _drifts(run)
    assert e1 < 1e-3
    assert e2 == pytest.approx(e1 / 2, rel=0.25)
