"""Conservation laws of the free-floating character (no contact: it floats 50 m up).

Semi-implicit Euler is first order: in a closed system momentum and energy
are not exactly conserved per step, but their drift over a fixed time must be
small and halve (within noise) when dt halves.
"""

import numpy as np
import pytest

import warpwalk as ww
from conftest import random_states, variant
from warpwalk.character import LimitConfig

DTS = (5e-4, 2.5e-4)
NO_LIMITS = LimitConfig(stiffness=0.0, damping=0.0)  # limit springs are conservative, but their dampers are not


def _rotations(quat):
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def momenta(model, q, qd):
    """Total linear momentum [kg m/s] and angular momentum about the world origin [kg m^2/s]."""
    fk = ww.forward_kinematics(model, q, qd)
    m = model.body_mass.numpy()
    R = _rotations(fk["quat"])
    Iw = R @ (model.body_inertia.numpy()[None, :, :, None] * np.swapaxes(R, -1, -2))
    spin = (Iw @ fk["omega"][..., None])[..., 0]
    lin = m[None, :, None] * fk["vel"]
    return lin.sum(1), (spin + np.cross(fk["pos"], lin)).sum(1)


def energy(model, q, qd):
    """Kinetic (1/2 qd^T M qd) plus gravitational potential energy [J]."""
    M = ww.mass_matrix(model, q)
    fk = ww.forward_kinematics(model, q)
    pe = -(model.body_mass.numpy()[None] * (fk["pos"] @ np.asarray(model.config.gravity))).sum(1)
    return 0.5 * np.einsum("ni,nij,nj->n", qd, M, qd) + pe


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
        P, L = momenta(m, r.frames_q[:, 0], r.frames_qd[:, 0])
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
