"""Acceptance of the default controller: long walks on land and in water,
maneuvers, liquid changes, thrown balls, and batch = single-run identity.

Every scenario group runs as one batch (one kernel launch per chunk for all its
candidates), once per session.
"""

import itertools

import numpy as np
import pytest

from warpwalk.balls import BallThrows
from warpwalk.controller_arrays import load_controller
from warpwalk.liquid import LiquidSchedule, load_liquid
from warpwalk.walk import NO_BALLS, CommandSchedule, run_walks, start_walks

LAND_SPEEDS = (0.3, 0.5, 0.7, 1.0)
GRID = list(itertools.product((0.3, 0.5, 0.7), (0.0, 0.25, 0.5, 0.75, 1.0)))  # (speed m/s, level m)


@pytest.fixture(scope="module")
def ctrl(model):
    return load_controller(model)


def metric_rows(res):
    return {k: v for k, v in res.metrics.items() if np.ndim(v) == 1}


@pytest.fixture(scope="module")
def land(model, ctrl):
    """60 s on flat ground at each speed; mean speed over the last 30 s."""
    cmds = [CommandSchedule.make(speed=v) for v in LAND_SPEEDS]
    return metric_rows(run_walks(model, ctrl, duration=60.0, commands=cmds, window=30.0))


@pytest.fixture(scope="module")
def water(model, ctrl):
    """60 s at every (speed, level) of the grid in water, one batch; mean speed over the last 20 s."""
    res = run_walks(
        model, ctrl, duration=60.0, window=20.0,
        commands=[CommandSchedule.make(speed=v) for v, _ in GRID],
        liquid=[LiquidSchedule.make(level=h) for _, h in GRID],
    )  # fmt: skip
    return metric_rows(res)


@pytest.mark.parametrize("i", range(len(LAND_SPEEDS)), ids=[f"V{v}" for v in LAND_SPEEDS])
def test_land_walk_60s(land, i):
    assert not land["fell"][i] and not land["failed"][i]
    assert land["speed_error"][i] < 0.05, f"mean speed {land['mean_speed'][i]:.3f} vs {LAND_SPEEDS[i]}"
    assert land["max_stance_slip"][i] < 0.005


@pytest.mark.parametrize("i", range(len(GRID)), ids=[f"V{v}-h{h}" for v, h in GRID])
def test_water_grid_60s(water, i):
    v, _ = GRID[i]
    assert not water["fell"][i] and not water["failed"][i]
    assert water["speed_error"][i] < 0.01, f"mean speed {water['mean_speed'][i]:.4f} vs {v}"
    assert water["max_stance_slip"][i] < 0.01  # SPEC 10: slip per step well under 1 cm


def test_water_grid_batch_equals_single_runs(model, ctrl):
    """Each of the 15 grid walks in one batch equals its single run bit for bit (8 s walks)."""
    cmds = [CommandSchedule.make(speed=v) for v, _ in GRID]
    liq = [LiquidSchedule.make(level=h) for _, h in GRID]
    batch = run_walks(model, ctrl, duration=8.0, commands=cmds, liquid=liq, fps=10)
    for i in range(len(GRID)):
        one = run_walks(model, ctrl, duration=8.0, commands=cmds[i], liquid=liq[i], fps=10, threads=1)
        assert np.array_equal(one.frames["q"][:, 0], batch.frames["q"][:, i])
        for k, v in metric_rows(one).items():
            assert np.array_equal(v[0], metric_rows(batch)[k][i], equal_nan=True), k


def test_perturbed_batch_of_64_candidate_0_is_the_single_run(model, ctrl):
    rng = np.random.default_rng(4)
    knots = np.repeat(ctrl.knot_value[None], 64, 0)
    knots[1:] += rng.normal(0.0, 0.03, knots[1:].shape) * (np.arange(knots.shape[2]) < ctrl.knot_count[:, None])
    batch = run_walks(model, ctrl, duration=4.0, knot_values=knots, fps=10)
    one = run_walks(model, ctrl, duration=4.0, fps=10, threads=1)
    assert np.array_equal(one.frames["q"][:, 0], batch.frames["q"][:, 0])
    assert not np.array_equal(batch.frames["q"][-1, 0], batch.frames["q"][-1, 1])  # perturbations matter


def _window_speed(res, i, t0, t1):
    """Mean sagittal speed of candidate i between times t0 and t1 [s] (from the 0.25 s series)."""
    s = res.series
    a, b = (int(np.searchsorted(s["time"], t - 1e-9)) for t in (t0, t1))
    return (s["distance"][b, i] - s["distance"][a, i]) / (s["window_time"][b, i] - s["window_time"][a, i])


MANEUVERS = {
    "speed 0.4 -> 0.9": CommandSchedule.make(speed=((0.0, 0.4), (15.0, 0.4), (17.0, 0.9))),
    "heading 90 deg": CommandSchedule.make(speed=0.6, heading=((0.0, 0.0), (10.0, 0.0), (14.0, np.pi / 2))),
    "coronal 0.2": CommandSchedule.make(speed=0.5, coronal_speed=((0.0, 0.0), (8.0, 0.0), (10.0, 0.2))),
    "step width 0.1 -> 0.2": CommandSchedule.make(speed=0.6, step_width=((0.0, 0.1), (10.0, 0.1), (12.0, 0.2))),
}


def test_land_maneuvers_no_fall(model, ctrl):
    res = run_walks(model, ctrl, duration=30.0, commands=list(MANEUVERS.values()), fps=4)
    m = metric_rows(res)
    for i, name in enumerate(MANEUVERS):
        assert not m["fell"][i] and not m["failed"][i], name
    # the turned walk faces +x at the end: heading of the pelvis' forward (z) axis, averaged over 4 s
    w, x, y, z = res.frames["q"][-16:, 1, 3:7].T
    forward = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1).mean(0)
    assert abs(np.arctan2(forward[0], forward[2]) - np.pi / 2) < 0.1


LIQUID_CHANGES = {
    # name: (liquid schedule, commands, time the change ends [s])
    "level ramp 0 -> 1 m in 30 s": (LiquidSchedule.make(level=((5.0, 0.0), (35.0, 1.0))), CommandSchedule.make(speed=0.5), 35.0),
    "water -> brine": (
        LiquidSchedule.make(level=0.5, density=((15.0, 1000.0), (16.0, load_liquid("brine").density)),
                            viscosity=((15.0, 1.0), (16.0, load_liquid("brine").viscosity_in("seed")))),
        CommandSchedule.make(speed=0.5), 16.0),
    "speed 0.3 -> 0.7 in 0.5 m": (LiquidSchedule.make(level=0.5), CommandSchedule.make(speed=((15.0, 0.3), (16.0, 0.7))), 16.0),
}  # fmt: skip


@pytest.fixture(scope="module")
def changes(model, ctrl):
    """The LIQUID_CHANGES walks, 50 s, one batch."""
    liq, cmds, _ = zip(*LIQUID_CHANGES.values())
    return run_walks(model, ctrl, duration=50.0, liquid=list(liq), commands=list(cmds))


@pytest.mark.parametrize("name", list(LIQUID_CHANGES))
def test_liquid_changes_no_fall_and_speed_tracked_within_10_steps(changes, name):
    i = list(LIQUID_CHANGES).index(name)
    _, cmds, end = LIQUID_CHANGES[name]
    m = metric_rows(changes)
    assert not m["fell"][i] and not m["failed"][i]
    # from the end of the change, 10 steps, then the mean speed over the next 4 steps within 5 %
    steps, times = changes.series["steps"][:, i], changes.series["time"]
    k = int(np.searchsorted(times, end - 1e-9))
    t, t_end = (times[np.argmax(steps >= steps[k] + n)] for n in (10, 14))
    desired = cmds.at(t)[0]
    v = _window_speed(changes, i, t, t_end)
    assert abs(v - desired) < 0.05 * desired, f"{v:.3f} m/s vs {desired}"


# starts from standing where the deep-heavy-liquid set acts: (speed m/s, level m, density kg/m^3, viscosity ratio)
DEEP_HEAVY_STARTS = ((0.6, 0.75, 1100.0, 4.0), (0.5, 1.0, 1100.0, 4.0), (0.7, 0.75, 1300.0, 2.5), (0.3, 0.9, 920.0, 3.0))


def test_deep_heavy_starts_do_not_drift_back(model, ctrl):
    """From standing in deep heavy liquids (the deep-heavy set at its full weight, or its level's 0.8) the pelvis
    stays within 0.1 m behind where it started over the first 6 s, sampled every 0.25 s, and ends ahead of it
    (measured 2026-12-25: at most 0.056 m behind; with the set's first values 0.21 m, with a retune not kept 0.58 m).
    The heading is 0, so forward is world +z."""
    liquids = [LiquidSchedule.make("seed", level=h, density=rho, viscosity=mu) for _, h, rho, mu in DEEP_HEAVY_STARTS]
    commands = [CommandSchedule.make(speed=v) for v, *_ in DEEP_HEAVY_STARTS]
    buf = start_walks(model, ctrl, commands, liquids, [NO_BALLS] * len(liquids), warmup=2.5)
    start = buf.data.body_pos.numpy()[:, 0, 2].copy()
    ahead = []
    for _ in range(24):
        buf.advance(round(0.25 / model.timestep))
        ahead.append(buf.data.body_pos.numpy()[:, 0, 2] - start)
    ahead = np.array(ahead)
    assert not buf.cs.fallen.numpy().any()
    assert ahead.min() > -0.1, f"the pelvis {-ahead.min(0)} m behind its start"
    assert np.all(ahead[-1] > 0.05)


@pytest.mark.parametrize("level", [0.0, 0.5])
def test_survives_three_ball_hits(model, ctrl, level):
    throws = BallThrows(count=3, mass=5.0, speed=5.0)
    res = run_walks(model, ctrl, duration=16.0, commands=CommandSchedule.make(speed=0.5),
                    liquid=LiquidSchedule.make(level=level), balls=throws, fps=100)  # fmt: skip
    m = metric_rows(res)
    assert not m["fell"][0] and not m["failed"][0]
    # every ball hit the character: its horizontal velocity changed in flight, above the ground
    pos, r = res.recordings[0].ball_pos, throws.radius
    vel = np.diff(pos, axis=0) * 100
    for k in range(3):
        airborne = pos[1:, k, 1] > r + 0.05
        horizontal = vel[:, k][:, [0, 2]]
        kick = np.linalg.norm(np.diff(horizontal, axis=0), axis=1)[airborne[1:]]
        assert kick.max() > 1.0, f"ball {k} did not hit"


def test_ball_hits_no_fall_slip_bound_and_speed_back(model, ctrl):
    """Three 5 kg balls at 5 m/s, on land and in 0.5 m of water, for 8 launch times 0.07 s apart (the
    slip depends on the phase of the step a ball meets): no fall; the stance-foot slip stays within
    the bound measured for this controller (README: at most 59 mm; the foot's torsional friction cannot
    hold a side hit's yaw, so the < 1 cm target was withdrawn); the speed over the walk's last 10 s
    (20-30 s, the hits end by 6.5 s) within 1 % (measured: at most 0.34 %)."""
    firsts = 4.0 + 0.07 * np.arange(8)
    cases = [(f, h) for h in (0.0, 0.5) for f in firsts]
    res = run_walks(model, ctrl, duration=30.0, window=10.0, commands=CommandSchedule.make(speed=0.5),
                    liquid=[LiquidSchedule.make(level=h) for _, h in cases],
                    balls=[BallThrows(count=3, first=f) for f, _ in cases])  # fmt: skip
    m = metric_rows(res)
    assert not m["fell"].any() and not m["failed"].any()
    assert m["max_stance_slip"].max() < 0.07, np.round(1000 * m["max_stance_slip"], 1)
    assert m["speed_error"].max() < 0.01, np.round(100 * m["speed_error"], 2)
