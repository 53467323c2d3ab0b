"""The SPEC 7 objective: parameter decoding, each term on hand-computed numbers, the penalties, and
the kernel's metric accumulation against a numpy re-computation from one step's data."""

import math

import numpy as np
import pytest

import warpwalk as ww
from support.quaternions import rotvec
from support.walk_stepper import WalkStepper
from warpwalk import objective as O
from warpwalk import walk as W
from warpwalk.controller_arrays import load_controller
from warpwalk.dynamics import quat_rotate
from warpwalk.liquid import LiquidSchedule


@pytest.fixture(scope="module")
def ctrl(model):
    return load_controller(model)


def test_decode_round_trip(ctrl):
    space = O.space({"duration": 6.0, "warmup": 2.0}, {})
    names, x0 = space["names"], space["x0"]
    assert len(names) == len(set(names)) == len(x0) and all("[" in n for n in names)
    knots, params = ctrl.decode(names, x0)
    np.testing.assert_array_equal(knots[0], ctrl.knot_value)  # x0 = the file's knots (within the bounds)
    rng = np.random.default_rng(0)
    x = rng.uniform(space["lower"], space["upper"], (3, len(names)))
    knots, _ = ctrl.decode(names, x)
    for j, name in enumerate(names):  # every entry lands in its curve's knot
        curve, k = name[:-1].split("[")
        np.testing.assert_array_equal(knots[:, ctrl.curve_names.index(curve), int(k)], x[:, j])


def metrics(**kw):
    base = dict(energy=[260.0], accel=[320.0], drag=[80.0], mean_delta=[0.0], speed_error=[0.0],
                unstable_steps=[0], fell=[False])  # fmt: skip
    return {k: np.array(v) for k, v in {**base, **kw}.items()}


NORMS = {"norm_energy": 130.0, "norm_accel": 160.0, "norm_drag": 40.0}


def test_problem_settings_are_checked():
    with pytest.raises(ww.UserError, match=r"problem.duration: a walk of 2 s ends within its warm-up \(2 s\)"):
        O.replay_settings({"duration": 2.0, "warmup": 2.0})
    with pytest.raises(ww.UserError, match=r"problem.duration: must be a number >= 0, got 'abc'"):
        O.replay_settings({"duration": "abc", "warmup": 1.0})
    with pytest.raises(ww.UserError, match=r"problem.warmup: missing"):
        O.replay_settings({"duration": 6.0})
    with pytest.raises(ww.UserError, match=r"problem.density: must be a number >= 0, got -1"):
        O.replay_settings({"duration": 6.0, "warmup": 2.0, "density": -1})


def test_a_walk_within_its_warm_up_measures_no_speed(model, ctrl):
    # a 1 s walk with the controller's 2 s warm-up: no window, so no speed and no speed error
    # (0 would read as a perfect walk)
    m = ww.run_walks(model, ctrl, duration=1.0).metrics
    assert np.isnan(m["mean_speed"][0]) and np.isnan(m["speed_error"][0]) and m["speed_window"][0] == 0.0


@pytest.mark.parametrize("duration, warmup", [(20.0, 10.0), (6.0, 2.0), (3.3, 1.1)])
def test_the_window_counts_every_step_after_the_warm_up_once(model, ctrl, duration, warmup):
    """The metrics window holds exactly (duration - warmup) / dt steps, whether the accumulated time
    lands just above the warm-up (10 s: it used to count one step more) or just below it (2 s)."""
    m = ww.run_walks(model, ctrl, duration=duration, warmup=warmup, commands=W.CommandSchedule.make(speed=0.7)).metrics
    steps = m["window_time"][0] / model.timestep
    assert steps == pytest.approx(round((duration - warmup) / model.timestep), abs=1e-6)


def test_objective_terms_by_hand():
    # window 2 s: every term is 1 per second of its norm: f_energ = 260 / (130 x 2) = 1, etc.
    t = O.objective_terms(metrics(), (3.0, 6.0, 1.0), NORMS, 2.0)
    assert (t["f_energ"][0], t["f_acc"][0], t["f_drag"][0]) == (1.0, 1.0, 1.0)
    assert t["fitness"][0] == 3.0 + 6.0 + 1.0
    t = O.objective_terms(metrics(energy=[520.0], drag=[40.0]), (2.0, 8.0, 1.0), NORMS, 2.0)
    assert t["fitness"][0] == pytest.approx(2 * 2.0 + 8 * 1.0 + 1 * 0.5)


def test_penalties():
    w = (3.0, 6.0, 1.0)
    f = lambda **kw: O.objective_terms(metrics(**kw), w, NORMS, 2.0)["fitness"][0]  # noqa: E731
    assert f(mean_delta=[0.09]) == pytest.approx(10.0 * 1.1)  # (1 + 0.1 |Delta| / 0.09)
    assert f(mean_delta=[-0.045]) == pytest.approx(10.0 * 1.05)
    assert f(mean_delta=[0.5]) == pytest.approx(10.0 * 1.1)  # |Delta| is bounded by 0.09
    assert f(speed_error=[0.0099]) == pytest.approx(10.0)
    assert f(speed_error=[0.0101]) == pytest.approx(10.0 + 1e10)
    assert f(unstable_steps=[1]) == pytest.approx(10.0 + 1e15)
    assert f(fell=[True], speed_error=[1.0]) == pytest.approx(10.0 + 1e10 + 1e15)
    assert f(failed=[True]) == np.inf  # the sweep's failed simulation
    assert f(speed_error=[np.nan]) == pytest.approx(10.0 + 1e10)  # no speed measured
    # fell within the warm-up: no window, so no terms, no Delta and no speed: both penalties, not a failure
    # (NaN here had read as a failed simulation: 1,086 of paper.toml's 32,000 evaluations)
    early = f(fell=[True], speed_error=[np.nan], mean_delta=[np.nan], energy=[0.0], accel=[0.0], drag=[0.0])
    assert early == 1e10 + 1e15 and O.outcome(early) == "balance penalty"


def test_fitness_without_penalties_and_outcomes():
    w = (3.0, 6.0, 1.0)
    for kw, penalties, outcome in (({}, 0.0, "no penalty"), ({"speed_error": [0.02]}, 1e10, "speed penalty"),
                                   ({"fell": [True], "speed_error": [1.0]}, 1e10 + 1e15, "balance penalty"),
                                   ({"unstable_steps": [2], "mean_delta": [0.09]}, 1e15, "balance penalty")):  # fmt: skip
        t = O.objective_terms(metrics(**kw), w, NORMS, 2.0)
        assert t["fitness"][0] == t["f_weighted"][0] + penalties
        assert t["f_weighted"][0] == pytest.approx(10.0 * t["delta_factor"][0])  # the hand-computed terms
        assert O.outcome(float(t["fitness"][0])) == outcome
    assert [O.outcome(f) for f in (None, math.inf, math.nan, 1e10 - 1.0)] == ["failed"] * 3 + ["no penalty"]


def test_parameter_units(ctrl):
    units = {n: O.parameter_unit(n) for n in O.parameter_names(ctrl)}
    assert {u for n, u in units.items() if n.startswith("swing.")} == {"m"}
    assert {u for n, u in units.items() if not n.startswith("swing.")} == {"rad"}
    assert O.parameter_unit("x0") is None and O.parameter_unit("neck.x[0]") is None


def test_a_walk_that_goes_non_finite_is_a_failed_simulation(model, ctrl):
    # one knot NaN: the walk fails in its warm-up with all-zero metrics, which must not score 0; a stance
    # knee bent far back falls within the warm-up: a fall (both penalties), not a failed simulation
    names = O.parameter_names(ctrl)
    x0 = O.space({"duration": 3.0, "warmup": 2.0}, {})["x0"]
    bent = np.where(np.array(names) == "STANCE_Knee.x[0]", -1.5, x0)
    knots, params = ctrl.decode(names, np.stack([x0, np.where(np.arange(x0.size) == 0, np.nan, x0), bent]))
    m = ww.run_walks(model, ctrl, duration=3.0, knot_values=knots, params=params).metrics
    assert list(m["failed"]) == [False, True, False] and m["fell"][2] and m["sim_seconds"][2] < 2.0
    fitness = O.objective_terms(m, (3.0, 6.0, 1.0), O.NORMS, 1.0)["fitness"]
    assert np.isfinite(fitness[0]) and fitness[1] == np.inf  # a finite walk scores, penalties and all
    assert O.outcome(float(fitness[2])) == "balance penalty" and fitness[2] == 1e10 + 1e15


def test_penalty_notes():
    cell = {"speed": 0.5}
    assert O.penalty_notes(cell, {"f_speed": 0.0, "f_balance": 0.0, "mean_speed": 0.5}) == []
    assert O.penalty_notes(cell, {"f_speed": 1e10, "f_balance": 0.0, "mean_speed": 0.52}) == [
        "speed penalty: mean speed 0.520 m/s, 4.0 % off (> 1 %)"]
    assert O.penalty_notes(cell, {"f_speed": 0.0, "f_balance": 1e15, "fell": 0.0, "unstable_steps": 2.0}) == [
        "balance penalty: 2 unstable steps"]
    assert O.penalty_notes(cell, {"f_balance": 1e15, "fell": 1.0}) == ["balance penalty: fell"]
    assert O.penalty_notes(cell, {"f_balance": 1e15, "fell": 0.0, "failed": 1.0}) == [
        "balance penalty: failed (non-finite state)"]
    assert O.penalty_notes(cell, {"distance": 1.0}) == []  # another objective's metrics
    for nothing in (None, math.nan):  # a best walk that fell within its warm-up (a sweep's summary line)
        assert O.penalty_notes(cell, {"f_speed": 1e10, "f_balance": 1e15, "fell": 1.0, "mean_speed": nothing}) == [
            "speed penalty: no mean speed (the walk ended within its warm-up)", "balance penalty: fell"]  # fmt: skip


def _one_walk_step(model, ctrl, cmds, liquid, q0, qd0):
    """One step of the walking kernel from (q0, qd0) with the warm-up off: (metrics, data)."""
    walker = WalkStepper(model, ctrl, cmds, liquid, q0, qd0)
    walker.step()
    return walker.metrics, walker.data


def test_desired_acceleration_counts_every_joint_target(model, ctrl):
    """f_acc's desired part over three control steps from a standing start (no stance swap): the
    second difference of every joint's target, the swing hip and knee IK targets included."""
    walker = WalkStepper(model, ctrl, [W.CommandSchedule.make(speed=0.7)], LiquidSchedule.make(level=0.0))
    cd, met, data = walker.cdata, walker.metrics, walker.data
    targets, accel = [], []
    for _ in range(3):
        walker.step()
        root = cd.role_target.numpy()[0, 0]  # the pelvis target (role 0)
        targets.append(np.concatenate([[root], cd.body_target.numpy()[0, 1:]]))
        accel.append((met.accel.numpy()[0], 0.75 * np.abs(data.qdd.numpy()[0, 6:]).sum() * model.timestep))
    assert (walker.cs.steps.numpy()[0], walker.cs.stance.numpy()[0]) == (0, 0)
    x = rotvec(np.array(targets)[..., [3, 0, 1, 2]])  # Warp (x, y, z, w) -> (w, x, y, z)
    dt = model.timestep
    desired = 0.25 * np.abs((x[2] - 2 * x[1] + x[0]) / dt**2).sum() * dt
    thigh, shank = (model.body_index(n) for n in ("rUpperLeg", "rLowerLeg"))  # swing leg at left stance
    assert np.abs(x[2, [thigh, shank]] - 2 * x[1, [thigh, shank]] + x[0, [thigh, shank]]).sum() > 0  # the IK moves
    assert accel[2][0] - accel[1][0] == pytest.approx(desired + accel[2][1], rel=1e-9)


def test_metrics_accumulate_what_the_step_computed(model, ctrl):
    """One controlled step in 0.6 m of water (limbs swinging, a knee beyond its limit) with the warm-up
    off: energy = sum |actuator tau| dt (the same step with the joint limits removed, where tau is
    the actuators' alone: the limit's passive torque is not effort), accel = 0.75 sum |qdd| dt (no
    desired part in the first control steps), drag = sum over joints of the moment of the
    subtree's drag about the joint, recomputed with liquid_wrench."""
    cmds = [W.CommandSchedule.make(speed=0.7)]
    liquid = LiquidSchedule.make(level=0.6)
    q0, qd0 = W.initial_state(model, ctrl, cmds, 1)
    qd0[0, 6:] += np.random.default_rng(1).normal(0.0, 1.5, model.nv - 6)  # limbs swinging through the water
    knee = model.body_index("lLowerLeg")
    dof, qi = model.body_qd_start.numpy()[knee], model.body_q_start.numpy()[knee]
    q0[0, qi] = model.dof_limit_upper.numpy()[dof] + 0.2  # 0.2 rad beyond the limit
    met, data = _one_walk_step(model, ctrl, cmds, liquid, q0, qd0)
    # numpy() is a view on the CPU: keep copies
    lower, upper = model.dof_limit_lower.numpy().copy(), model.dof_limit_upper.numpy().copy()
    try:
        model.dof_limit_lower.fill_(-1e9), model.dof_limit_upper.fill_(1e9)
        met_free, data_free = _one_walk_step(model, ctrl, cmds, liquid, q0, qd0)
    finally:
        model.dof_limit_lower.assign(lower), model.dof_limit_upper.assign(upper)
    dt = model.timestep
    tau, qdd = data.tau.numpy()[0, 6:], data.qdd.numpy()[0, 6:]
    assert abs(tau[dof - 6] - data_free.tau.numpy()[0, dof]) > 10.0  # the limit pushes back
    assert met.energy.numpy()[0] == pytest.approx(np.abs(data_free.tau.numpy()[0, 6:]).sum() * dt, rel=1e-12)
    assert met.energy.numpy()[0] == pytest.approx(met_free.energy.numpy()[0], rel=1e-12)
    assert met.accel.numpy()[0] == pytest.approx(0.75 * np.abs(qdd).sum() * dt, rel=1e-12)

    force, torque, _, _ = ww.liquid_wrench(model, q0, qd0, 0.6, 1000.0, 1.0)  # per body, about its CoM
    fk = ww.forward_kinematics(model, q0)
    pos, quat = fk["pos"][0], fk["quat"][0]
    parent, anchor = model.body_parent.numpy(), model.body_anchor_parent.numpy()

    children = {i: [j for j in range(model.nb) if parent[j] == i] for i in range(model.nb)}

    def subtree(i):
        return [i] + [k for c in children[i] for k in subtree(c)]

    expected = 0.0
    for i in range(1, model.nb):
        a = pos[parent[i]] + quat_rotate(quat[parent[i]], anchor[i])  # joint position, world
        m = sum(torque[0, k] + np.cross(pos[k] - a, force[0, k]) for k in subtree(i))
        expected += np.linalg.norm(m)
    assert expected > 1.0  # the legs move through the water
    assert met.drag.numpy()[0] == pytest.approx(expected * dt, rel=1e-9)
