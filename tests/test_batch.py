"""Batching: candidates are independent, deterministic, and a failing one is contained."""

import numpy as np

import warpwalk as ww
from support.bodies import hold_gains
from warpwalk.poses import standing_pose


def _batch(model, n, rng):
    q = np.tile(standing_pose(model, clearance=0.02), (n, 1))
    tau = rng.normal(size=(n, model.nv)) * 5.0
    return q, tau


def test_nan_candidate_is_frozen_and_others_unaffected(model):
    rng = np.random.default_rng(0)
    q, tau = _batch(model, 8, rng)
    kp, kd = hold_gains(model)
    clean = ww.simulate(model, q, steps=600, tau=tau, q_target=q[0], kp=kp, kd=kd, record_every=100)
    bad_tau = tau.copy()
    bad_tau[3, 10] = np.nan
    bad = ww.simulate(model, q, steps=600, tau=bad_tau, q_target=q[0], kp=kp, kd=kd, record_every=100)
    assert bad.failed.tolist() == [i == 3 for i in range(8)]
    assert not clean.failed.any()
    others = [i for i in range(8) if i != 3]
    # bitwise identical trajectories for every other candidate
    assert np.array_equal(bad.frames_q[:, others], clean.frames_q[:, others])
    assert np.array_equal(bad.frames_qd[:, others], clean.frames_qd[:, others])
    # the failed one is frozen at its last finite state (here: the initial one) and stays finite
    assert np.isfinite(bad.q[3]).all() and np.array_equal(bad.q[3], q[3])
    assert bad.time[3] == 0.0 and clean.time[3] > 0


def test_candidate_independent_of_batch_size_and_threads(model):
    rng = np.random.default_rng(1)
    q, tau = _batch(model, 64, rng)
    kp, kd = hold_gains(model)
    big = ww.simulate(model, q, steps=400, tau=tau, q_target=q[0], kp=kp, kd=kd)
    one = ww.simulate(model, q[:1], steps=400, tau=tau[:1], q_target=q[0], kp=kp, kd=kd, threads=1)
    assert np.array_equal(big.q[0], one.q[0]) and np.array_equal(big.qd[0], one.qd[0])
    # a candidate in the second thread's slice, alone
    k = 50
    alone = ww.simulate(model, q[k : k + 1], steps=400, tau=tau[k : k + 1], q_target=q[0], kp=kp, kd=kd)
    assert np.array_equal(big.q[k], alone.q[0])


def test_repeated_runs_identical(model):
    rng = np.random.default_rng(2)
    q, tau = _batch(model, 16, rng)
    a = ww.simulate(model, q, steps=300, tau=tau)
    b = ww.simulate(model, q, steps=300, tau=tau)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)


def test_torques_are_clamped_to_actuator_limits(model):
    # a huge torque on the left knee acts like its 200 N m limit
    q = standing_pose(model, clearance=0.5)
    knee = model.dof_names.index("lKnee")
    tau_big, tau_lim = np.zeros(model.nv), np.zeros(model.nv)
    tau_big[knee], tau_lim[knee] = 1e6, 200.0
    tau_big[0] = 1e3  # the free root is unactuated: ignored
    a = ww.simulate(model, q, steps=50, tau=tau_big)
    b = ww.simulate(model, q, steps=50, tau=tau_lim)
    assert np.array_equal(a.q, b.q)
