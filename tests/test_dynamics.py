"""ABA, RNEA and CRBA checked against each other and against MuJoCo on the exported MJCF."""

import numpy as np
import pytest

import warpwalk as ww
from support.bodies import random_states

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo oracle needs the 'test' extra")


def test_aba_inverts_rnea(model):
    # inverse_dynamics(q, qd, forward_dynamics(q, qd, tau)) == tau
    q, qd, tau = random_states(model, 50, np.random.default_rng(0))
    qdd = ww.forward_dynamics(model, q, qd, tau)
    np.testing.assert_allclose(ww.inverse_dynamics(model, q, qd, qdd), tau, rtol=0, atol=1e-9)


def test_aba_equals_mass_matrix_solve(model):
    # qdd = M^-1 (tau - C), C = RNEA(q, qd, 0), M from CRBA
    q, qd, tau = random_states(model, 50, np.random.default_rng(1))
    M = ww.mass_matrix(model, q)
    c = ww.inverse_dynamics(model, q, qd, np.zeros_like(qd))
    expected = np.linalg.solve(M, (tau - c)[..., None])[..., 0]
    np.testing.assert_allclose(ww.forward_dynamics(model, q, qd, tau), expected, rtol=1e-9, atol=1e-9)


def test_mass_matrix_symmetric_positive_definite(model):
    q, _, _ = random_states(model, 20, np.random.default_rng(2))
    M = ww.mass_matrix(model, q)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=1e-12)
    assert (np.linalg.eigvalsh(M) > 0).all()
    # the free root's translational block is the total mass
    np.testing.assert_allclose(M[:, 0:3, 0:3], np.broadcast_to(np.eye(3) * model.total_mass, (20, 3, 3)), atol=1e-9)


@pytest.fixture(scope="module")
def mj(model):
    from warpwalk.mjcf import mjcf_string

    m = mujoco.MjModel.from_xml_string(mjcf_string(model))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
    return m


def test_mjcf_layout_matches(model, mj):
    assert (mj.nq, mj.nv, mj.nbody - 1) == (model.nq, model.nv, model.nb)
    assert [mj.body(i + 1).name for i in range(model.nb)] == model.body_names
    # each body's first joint starts at warpwalk's qpos/qvel offsets
    for i in range(model.nb):
        j = mj.body_jntadr[i + 1]
        assert mj.jnt_qposadr[j] == model.body_q_start.numpy()[i]
        assert mj.jnt_dofadr[j] == model.body_qd_start.numpy()[i]
    assert abs(mj.body_mass.sum() - model.total_mass) < 1e-9


def test_qacc_matches_mujoco(model, mj):
    # mj_forward qacc with qfrc_applied = tau on 100 random states, 1e-6 relative
    q, qd, tau = random_states(model, 100, np.random.default_rng(3))
    qdd = ww.forward_dynamics(model, q, qd, tau)
    d = mujoco.MjData(mj)
    for n in range(len(q)):
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q[n], qd[n], tau[n]
        mujoco.mj_forward(mj, d)
        scale = max(1.0, np.abs(d.qacc).max())
        assert np.abs(d.qacc - qdd[n]).max() / scale < 1e-6, n


def test_rne_and_mass_matrix_match_mujoco(model, mj):
    q, qd, _ = random_states(model, 30, np.random.default_rng(4))
    qdd = np.random.default_rng(5).normal(size=qd.shape)
    tau = ww.inverse_dynamics(model, q, qd, qdd)
    M = ww.mass_matrix(model, q)
    d = mujoco.MjData(mj)
    full = np.zeros((model.nv, model.nv))
    for n in range(len(q)):
        d.qpos[:], d.qvel[:] = q[n], qd[n]
        mujoco.mj_forward(mj, d)
        d.qacc[:] = qdd[n]  # after mj_forward, which overwrites qacc
        res = np.zeros(model.nv)
        mujoco.mj_rne(mj, d, 1, res)
        np.testing.assert_allclose(tau[n], res, rtol=1e-8, atol=1e-8 * max(1, np.abs(res).max()))
        mujoco.mj_fullM(mj, d, full)
        np.testing.assert_allclose(M[n], full, rtol=1e-9, atol=1e-10)


def test_forward_kinematics_matches_mujoco(model, mj):
    q, qd, _ = random_states(model, 10, np.random.default_rng(6))
    fk = ww.forward_kinematics(model, q, qd)
    d = mujoco.MjData(mj)
    for n in range(len(q)):
        d.qpos[:], d.qvel[:] = q[n], qd[n]
        mujoco.mj_forward(mj, d)
        np.testing.assert_allclose(fk["pos"][n], d.xipos[1:], atol=1e-12)
        # xquat sign is arbitrary: compare rotation matrices
        for b in range(model.nb):
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, fk["quat"][n, b])
            np.testing.assert_allclose(R.reshape(3, 3), d.ximat[b + 1].reshape(3, 3), atol=1e-12)
            v = np.zeros(6)
            mujoco.mj_objectVelocity(mj, d, mujoco.mjtObj.mjOBJ_BODY, b + 1, v, 0)
            # MuJoCo: velocity at the body frame origin (= CoM here), world axes, (w, v)
            np.testing.assert_allclose(fk["omega"][n, b], v[:3], atol=1e-10)
            np.testing.assert_allclose(fk["vel"][n, b], v[3:], atol=1e-10)
