"""Batching: candidates are independent, deterministic, and a failing one is contained; a batch's set-up
works from the distinct values of its per-candidate lists."""

import numpy as np
import pytest

import warpwalk as ww
from support.bodies import hold_gains
from support.cli import no_simulation
from warpwalk import poses
from warpwalk.balls import BallThrows
from warpwalk.liquid import NO_LIQUID
from warpwalk.poses import standing_pose
from warpwalk.schedule import distinct, values_at
from warpwalk.walk import CommandSchedule, start_walks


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


def test_standing_pose_is_computed_once_per_model(monkeypatch):
    """The bisection runs once per model object (and clearance); every caller gets its own array."""
    model = ww.load_character()
    first = standing_pose(model)
    first[:] = 0.0
    monkeypatch.setattr(poses, "forward_kinematics", no_simulation)
    again = standing_pose(model)
    assert again.any() and np.array_equal(again, standing_pose(model))
    with pytest.raises(AssertionError):
        standing_pose(ww.load_character())  # another model object: computed anew


def test_schedule_values_per_candidate_from_the_distinct_schedules():
    a, b = CommandSchedule.make(speed=0.3), CommandSchedule.make(speed=((0.0, 0.1), (2.0, 0.5)))
    schedules = [a, b, CommandSchedule.make(speed=0.3)]
    unique, index = distinct(schedules)
    assert unique == [a, b] and index.tolist() == [0, 1, 0]
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    expected = np.array([schedules[i % 3].at(t[i]) for i in range(5)])
    assert np.array_equal(values_at(schedules, t, 5), expected)


def test_ball_rows_pair_each_candidates_throws_and_speed(model):
    """Candidate i throws throws[i % 3]'s balls, led by commands[i % 2]'s speed at the first throw."""
    commands = [CommandSchedule.make(speed=0.4), CommandSchedule.make(speed=((0.0, 0.2), (5.0, 0.9)))]
    throws = [BallThrows(count=1, first=1.0), BallThrows(count=2, first=3.0, speed=4.0), BallThrows(count=1)]
    buf = start_walks(model, ww.load_controller(model), commands, [NO_LIQUID], throws)
    rows = buf.balls.ball_launch_velocity.shape[0]
    for i in range(buf.n):
        t = throws[i % 3]
        _, _, vel = t.launches(commands[i % 2].at(t.first)[0])
        assert np.array_equal(buf.balls.ball_launch_velocity.numpy()[i % rows, : t.count], vel)
