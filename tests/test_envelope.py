"""``warpwalk envelope`` and ``warpwalk.envelope``: the grid and its liquids (from standing and by a switch
from water), the records against run_walks, the target rule on hand-made records, strict JSON, the heat
maps and one-line errors. Whether the default controller meets the target is not asserted here."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from warpwalk import load_controller
from warpwalk.envelope import (IPM_BOUND_TOLERANCE, OUT_OF_REACH, SWITCH_RAMP, Cell, beyond_gait, envelope_grid, envelope_walks, friction_demand,
                               friction_use, gait_friction_demand, meets_target, out_of_reach, placement_spent, run_envelope)  # fmt: skip
from warpwalk.commands import cli
from warpwalk.commands.envelope import ENVELOPE_DEFAULTS, format_envelope, parse_liquids
from warpwalk.envelope_plot import plot_envelope
from warpwalk.liquid import LiquidSchedule, liquid_wrench, load_liquid
from warpwalk.poses import standing_pose
from warpwalk.walk import NO_BALLS, CommandSchedule, run_walks, start_walks

SHORT = dict(duration=3.0, window=1.0)  # s: the shortest walks that measure a speed after the 2 s warm-up


def run_main(capsys, *argv) -> tuple[int, str, str]:
    """``warpwalk ARGV`` in this process: (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def strict_json(text: str):
    """json.loads that refuses NaN and Infinity."""

    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_help_states_the_default_grid():
    """`warpwalk envelope --help` gives the grid it walks by default (ENVELOPE_DEFAULTS), the seed-model pairs."""
    text = " ".join(cli.build_parser()._subparsers._group_actions[0].choices["envelope"].format_help().split())
    for key in ("speeds", "levels", "liquids"):
        assert f"(default {ENVELOPE_DEFAULTS[key]}" in text


def test_liquids_parse_presets_and_density_viscosity_pairs():
    water, brine, heavy = parse_liquids("water,brine,1100:4")
    assert water == load_liquid("water") and brine == load_liquid("brine")
    assert (heavy.name, heavy.density, heavy.viscosity, heavy.drag_coefficient) == ("1100:4", 1100.0, 4.0, 1.0)


def test_grid_order_and_each_cells_walk():
    speeds, levels = [0.3, 0.7], [0.0, 0.5, 1.0]
    liquids = parse_liquids("water,920:3")
    grid = envelope_grid(speeds, levels, liquids)
    assert [(v, h, liq.name) for v, h, liq in grid] == [
        (v, h, name) for name in ("water", "920:3") for v in speeds for h in levels]  # fmt: skip
    commands, schedules = envelope_walks(grid)
    for (v, h, liq), c, s in zip(grid, commands, schedules, strict=True):
        assert c.at(0.0)[0] == v and not c.changes() and not s.changes()
        assert s.at(0.0).tolist() == [h, liq.density, liq.viscosity, 1.0] and s.drag_model == liq.drag_model


def test_switch_at_starts_in_water_and_changes_over_the_ramp():
    switch = 2.0
    _, (schedule,) = envelope_walks(envelope_grid([0.5], [0.75], parse_liquids("1300:2.5")), switch)
    t = [0.0, switch, switch + 0.5 * SWITCH_RAMP, switch + SWITCH_RAMP, 50.0]
    assert schedule.at(t)[:, 1:3].tolist() == [[1000, 1], [1000, 1], [1150, 1.75], [1300, 2.5], [1300, 2.5]]
    assert schedule.at(t)[:, 0].tolist() == [0.75] * 5


def test_switched_walk_feels_water_until_the_switch_then_its_liquid(model):
    """The walk of a switched cell is the water walk's, bit for bit, until the switch; the buoyancy the
    kernels apply (summed over bodies) is liquid_wrench's for the recorded pose with water's density
    before the switch and the liquid's after the ramp."""
    switch, level = 2.0, 0.75
    liquid = parse_liquids("1300:2.5")
    grid = envelope_grid([0.3], [level], liquid)
    commands, (switched,) = envelope_walks(grid, switch)
    _, (water,) = envelope_walks(envelope_grid([0.3], [level], parse_liquids("1000:1")))  # the seed's water
    res = run_walks(model, load_controller(model), duration=4.0, fps=4.0, commands=commands * 2,
                    liquid=[switched, water])  # fmt: skip
    s, f = res.series, res.frames
    assert np.array_equal(f["time"], s["time"])  # one frame per sample
    before, after = s["time"] <= switch, s["time"] > switch
    assert np.array_equal(s["distance"][before, 0], s["distance"][before, 1])
    for key in ("distance", "buoyancy", "drag_force"):  # liquid forces [N]: equal to rounding (the schedules'
        np.testing.assert_allclose(s[key][before, 0], s[key][before, 1], rtol=1e-12, atol=1e-9)  # knots differ)
        assert np.all(np.abs(s[key][after, 0] - s[key][after, 1]) > 1e-6), key
    ramped = s["time"] >= switch + SWITCH_RAMP + 0.25  # the buoyancy of a sample is that of the step before it
    for rho, rows in ((1000.0, before & (s["time"] > 0)), (liquid[0].density, ramped)):
        q, qd = f["q"][rows, 0], f["qd"][rows, 0]
        expected = liquid_wrench(model, q, qd, level, rho, 1.0)[2][..., 1].sum(1)
        np.testing.assert_allclose(s["buoyancy"][rows, 0], expected, rtol=5e-3)
    assert ramped.sum() >= 2 and (before & (s["time"] > 0)).sum() >= 7


def test_cells_are_the_walks_of_their_grid_points(model):
    """Each record holds the metrics of its own walk: a batch built by hand in the reverse order gives them."""
    ctrl = load_controller(model)
    speeds, levels, liquids = [0.4, 0.8], [0.0, 0.6], parse_liquids("water,1100:4")
    cells = run_envelope(model, ctrl, speeds=speeds, levels=levels, liquids=liquids, **SHORT)
    points = [(v, h, liq) for liq in liquids for v in speeds for h in levels][::-1]
    res = run_walks(model, ctrl, **SHORT, commands=[CommandSchedule.make(speed=v) for v, _, _ in points],
                    liquid=[LiquidSchedule.make(liq.drag_model, level=h, density=liq.density, viscosity=liq.viscosity)
                            for _, h, liq in points])  # fmt: skip
    m = res.metrics
    assert len(cells) == 8
    for c, i in zip(cells, range(7, -1, -1)):
        assert (c.speed, c.level, c.liquid) == (points[i][0], points[i][1], points[i][2].name)
        assert (c.density, c.viscosity, c.switch_at) == (points[i][2].density, points[i][2].viscosity_in("seed"), None)
        assert c.drag_model == points[i][2].drag_model
        assert c.mean_speed == m["mean_speed"][i] and c.speed_error == m["speed_error"][i]
        assert c.max_stance_slip_m == m["max_stance_slip"][i] and c.steps == m["steps"][i]
        assert (c.fell, c.failed, c.unstable_steps) == (m["fell"][i], m["failed"][i], m["unstable_steps"][i])
        assert (c.torque_demand, c.saturated_fraction) == (m["mean_torque_demand"][i], m["saturated_fraction"][i])
        assert c.fall_time == (m["fall_time"][i] if m["fell"][i] else None)
        assert c.friction_demand == friction_demand(model, [points[i]])[0]
        use = friction_use(m["mean_drag_force"][i], m["mean_ground_force"][i], float(model.contact_mu.numpy().min()))
        assert c.friction_use == use and c.gait_friction_demand == gait_friction_demand(use, c.speed, c.mean_speed)
        assert c.ipm_offset == m["delta"][i] and c.ipm_offset_at_bound == (abs(m["delta"][i]) >= ctrl.config.learning.delta_max - IPM_BOUND_TOLERANCE)
        assert c.meets_target == meets_target(**dataclasses.asdict(c))
    assert {c.friction_use for c in cells if c.level == 0.0} == {0.0}  # land: no drag
    assert all(c.friction_use > 0 for c in cells if c.level > 0.0)


def _heading_forward(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Forward (z) component of world vectors v (N, 3) in the heading frame of quaternions rot (N, 4: x, y, z, w):
    the rotation's twist about y by an angle psi takes z to (sin psi, 0, cos psi), so forward = v_x sin psi + v_z cos psi."""
    y, w = rot[:, 1], rot[:, 3]
    n = np.hypot(y, w)
    psi = 2.0 * np.arctan2(y / n, w / n)  # heading angle about +y
    return v[:, 2] * np.cos(psi) + v[:, 0] * np.sin(psi)


def test_gait_forces_are_the_window_integrals_of_drag_and_ground_force(model):
    """metrics.drag_force / ground_force against numpy sums over the bodies' drag (forward in the heading
    frame) and the contact points' normal forces, step by step after the warm-up."""
    ctrl = load_controller(model)
    liquids = [LiquidSchedule.make("seed", level=h, density=rho, viscosity=mu) for h, rho, mu in ((0.75, 1100.0, 4.0), (0.5, 1000.0, 1.0))]
    warmup, steps, dt = 2.5, 900, model.timestep
    buf = start_walks(model, ctrl, [CommandSchedule.make(speed=0.6)], liquids, [NO_BALLS], warmup=warmup)
    buf.advance(round(warmup / dt))
    drag = ground = 0.0
    for _ in range(steps):
        buf.advance(1)
        d = buf.data
        drag = drag + _heading_forward(d.body_rot.numpy()[:, 0], d.body_drag.numpy()[:, :, 3:].sum(1)) * dt
        ground = ground + d.contact_normal_force.numpy().sum(1) * dt
    assert not buf.cs.fallen.numpy().any()
    np.testing.assert_allclose(buf.metrics.window_time.numpy(), steps * dt, rtol=1e-12)
    np.testing.assert_allclose(buf.metrics.drag_force.numpy(), drag, rtol=1e-9)
    np.testing.assert_allclose(buf.metrics.ground_force.numpy(), ground, rtol=1e-9)
    assert np.all(drag < 0)  # against the motion: the sign convention (+ forward)


def test_mean_ground_force_on_land_is_the_weight(model):
    """Vertical momentum over a steady land walk's window: the mean normal force is m g (the COM's vertical
    speed changes by a few cm/s at most over 6 s)."""
    res = run_walks(model, load_controller(model), duration=10.0, window=6.0, commands=CommandSchedule.make(speed=0.5),
                    liquid=LiquidSchedule.make("seed", level=0.0))  # fmt: skip
    m = res.metrics
    assert not m["fell"][0] and m["mean_drag_force"][0] == 0.0
    assert m["mean_ground_force"][0] == pytest.approx(model.total_mass * 9.81, rel=2e-3)


@pytest.mark.parametrize(
    "drag, ground, mu, expected",
    [(-40.0, 500.0, 0.8, 0.1), (0.0, 500.0, 0.8, 0.0), (12.0, 500.0, 0.8, 0.0),  # a push from behind uses none
     (-40.0, 0.0, 0.8, math.inf), (0.0, 0.0, 0.8, 0.0), (math.nan, 500.0, 0.8, math.nan), (-40.0, math.nan, 0.8, math.nan)],
)
def test_friction_use_on_hand_made_means(drag, ground, mu, expected):
    got = friction_use(drag, ground, mu)
    assert (math.isnan(got) and math.isnan(expected)) or got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "use, speed, mean_speed, expected",
    [(0.3, 0.7, 0.35, 1.2), (0.3, 0.7, 0.7, 0.3), (0.3, 0.7, 0.8, 0.3),  # faster than desired: as walked
     (0.0, 0.7, 0.0, 0.0), (0.3, 0.7, 0.0, math.inf), (0.3, 0.7, -0.1, math.inf), (0.3, 0.7, math.nan, math.nan),
     (math.nan, 0.7, 0.5, math.nan)],
)
def test_gait_friction_demand_scales_the_use_by_the_squared_speed_ratio(use, speed, mean_speed, expected):
    got = gait_friction_demand(use, speed, mean_speed)
    assert (math.isnan(got) and math.isnan(expected)) or got == pytest.approx(expected, rel=1e-12)


def test_gait_drag_scales_as_the_squared_speed_in_the_seeds_model(model):
    """What gait_friction_demand assumes: a walk's motion time-scaled by k has k^2 times its drag (seed's
    model) and the same buoyancy. Checked on recorded poses of a walk with their velocities scaled."""
    res = run_walks(model, load_controller(model), duration=3.0, window=1.0, fps=10.0,
                    commands=CommandSchedule.make(speed=0.5), liquid=LiquidSchedule.make("seed", level=0.75))  # fmt: skip
    q, qd = res.frames["q"][5:, 0], res.frames["qd"][5:, 0]
    d1, _, b1, _ = liquid_wrench(model, q, qd, 0.75, 1100.0, 4.0)
    d2, _, b2, _ = liquid_wrench(model, q, 1.7 * qd, 0.75, 1100.0, 4.0)
    np.testing.assert_allclose(d2, 1.7**2 * d1, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b2, b1, rtol=1e-12)


LIQUID = dict(level=0.5, density=1200.0, viscosity=1.9, fell=False, failed=False)


@pytest.mark.parametrize(
    "record, meets",
    [
        (dict(LIQUID, speed_error=0.019, max_stance_slip_m=0.0099), True),
        (dict(LIQUID, speed_error=0.021, max_stance_slip_m=0.002), False),  # 2 % in liquid
        (dict(LIQUID, speed_error=0.001, max_stance_slip_m=0.010), False),  # slip < 1 cm, strictly
        (dict(LIQUID, speed_error=0.001, max_stance_slip_m=0.002, fell=True), False),
        (dict(LIQUID, speed_error=0.001, max_stance_slip_m=0.002, failed=True), False),
        (dict(LIQUID, speed_error=math.nan, max_stance_slip_m=0.002), False),  # nothing measured
        (dict(LIQUID, viscosity=1.1, speed_error=0.011, max_stance_slip_m=0.002), False),  # 1 % where mu <= 1.1
        (dict(LIQUID, viscosity=1.1, speed_error=0.0099, max_stance_slip_m=0.002), True),
        (dict(LIQUID, viscosity=1.11, speed_error=0.011, max_stance_slip_m=0.002), True),
        (dict(LIQUID, level=0.0, speed_error=0.0099, max_stance_slip_m=0.0049), True),  # land
        (dict(LIQUID, level=0.0, speed_error=0.0099, max_stance_slip_m=0.0051), False),  # 5 mm on land
        (dict(LIQUID, level=0.0, speed_error=0.011, max_stance_slip_m=0.002), False),  # 1 % on land, any mu
        (dict(LIQUID, density=0.0, speed_error=0.005, max_stance_slip_m=0.006), False),  # density 0 is land
    ],
)
def test_target_on_hand_made_records(record, meets):
    assert meets_target(**record) is meets


def cell(liquid="water", speed=0.5, level=0.5, error=0.004, slip=0.003, fell=False, friction=0.1, use=0.2, delta=-0.1, **kw) -> Cell:
    density, viscosity = {"water": (1000.0, 1.0), "1100:4": (1100.0, 4.0)}[liquid]
    measured = dict(speed=speed, level=level, liquid=liquid, density=density, viscosity=viscosity,
                    switch_at=None, fell=fell, fall_time=3.25 if fell else None, failed=False,
                    mean_speed=math.nan if fell else speed * (1 - error), speed_error=math.nan if fell else error,
                    max_stance_slip_m=slip, steps=20, unstable_steps=0, torque_demand=0.6,
                    saturated_fraction=0.3 if fell else 0.01, friction_demand=friction,
                    friction_use=math.nan if fell else use,
                    gait_friction_demand=gait_friction_demand(math.nan if fell else use, speed, speed * (1 - error)),
                    ipm_offset=delta, ipm_offset_at_bound=abs(delta) >= 0.25 - 1e-3, **kw)  # fmt: skip
    return Cell(**measured, meets_target=meets_target(**measured))


HAND_MADE = [cell("water", 0.3, 0.0, error=0.002), cell("water", 0.3, 0.5, error=0.03, use=0.95),  # beyond the gait
             cell("water", 0.7, 0.0, slip=0.007), cell("water", 0.7, 0.5),
             cell("1100:4", 0.3, 0.0), cell("1100:4", 0.3, 0.5, error=0.015),
             cell("1100:4", 0.7, 0.0, error=0.05, delta=-0.2498), cell("1100:4", 0.7, 0.5, fell=True, friction=1.3, delta=-0.25)]  # fmt: skip


def test_friction_demand_is_the_standing_drag_at_speed_over_the_friction_of_the_feet(model):
    """Against liquid_wrench (the drag kernels' public face, tested on closed forms): the sagittal drag of the
    standing pose translating at the speed, over mu (m g - buoyancy); zero on land; the seed's drag grows
    as the speed squared and the viscosity ratio, the friction budget not at all."""
    liquids = parse_liquids("1000:1,1000:4")  # the seed's drag model
    grid = envelope_grid([0.35, 0.7], [0.0, 0.6], liquids)
    got = friction_demand(model, grid)
    q = np.tile(standing_pose(model), (len(grid), 1))
    qd = np.zeros((len(grid), model.nv))
    qd[:, 2] = [v for v, _, _ in grid]
    df, _, bf, _ = liquid_wrench(model, q, qd, [h for _, h, _ in grid], [liq.density for *_, liq in grid],
                                 [liq.viscosity for *_, liq in grid])  # fmt: skip
    mu = float(model.contact_mu.numpy().min())
    np.testing.assert_allclose(got, -df[..., 2].sum(1) / (mu * (model.total_mass * 9.81 - bf[..., 1].sum(1))), rtol=1e-12)
    by = {(v, h, liq.name): d for (v, h, liq), d in zip(grid, got)}
    assert [by[(v, 0.0, n)] for v in (0.35, 0.7) for n in ("1000:1", "1000:4")] == [0.0] * 4
    assert by[(0.7, 0.6, "1000:1")] == pytest.approx(4 * by[(0.35, 0.6, "1000:1")], rel=1e-9)
    assert by[(0.7, 0.6, "1000:4")] == pytest.approx(4 * by[(0.7, 0.6, "1000:1")], rel=1e-9)
    assert 0 < by[(0.7, 0.6, "1000:1")] < 0.1  # water at the knees is far from the friction limit


def test_deep_fast_viscous_cells_are_out_of_reach(model):
    """1 m/s in 1 m of the 1100:4 liquid asks more friction than the feet have; 0.7 m/s does not."""
    fast, slow = friction_demand(model, envelope_grid([1.0, 0.7], [1.0], parse_liquids("1100:4")))
    assert fast >= OUT_OF_REACH > slow


def test_record_json_is_strict():
    fallen = HAND_MADE[-1]
    d = strict_json(json.dumps(fallen.to_json(), allow_nan=False))
    assert d["mean_speed"] is None and d["speed_error"] is None and d["fall_time"] == 3.25 and d["fell"]
    assert set(d) == {f.name for f in dataclasses.fields(Cell)}


def test_table_has_a_matrix_per_liquid_and_the_count():
    report = dict(duration=60.0, switch_at=None, controller="default", window=20.0, cells_meeting_target=4,
                  cell_count=8, falls=1, cells_out_of_reach=1, cells_beyond_gait=1, cells_placement_spent=1)  # fmt: skip
    text = format_envelope(report, HAND_MADE)
    lines = text.splitlines()
    assert lines[-1] == ("4/8 cells meet the target, 1 falls, 1 out of reach, 1 more beyond the gait, 1 more with the "
                         "foot placement spent")  # fmt: skip
    # slow with the IPM offset at its bound, and neither out of reach nor beyond the gait; the fall at the bound is not
    assert [(c.liquid, c.speed, c.level) for c in placement_spent(HAND_MADE)] == [("1100:4", 0.7, 0.0)]
    assert lines.count("foot placement spent (slow with the IPM offset at its bound): 0.7 m/s at 0 m (-0.250 m)") == 1
    assert [c.friction_demand >= OUT_OF_REACH for c in out_of_reach(HAND_MADE)] == [True]
    assert lines.count("out of reach (the drag needs more friction than the feet have, demand >= 1): "
                       "0.7 m/s at 0.5 m (1.30)") == 1  # fmt: skip
    assert [(c.liquid, c.speed, c.level) for c in beyond_gait(HAND_MADE)] == [("water", 0.3, 0.5)]
    assert lines.count("beyond the gait (its drag at the desired speed needs more friction than the feet have, "
                       "demand >= 1): 0.3 m/s at 0.5 m (1.01)") == 1  # fmt: skip
    assert sum(c.meets_target for c in HAND_MADE) == 4
    row = next(i for i, x in enumerate(lines) if x.startswith("1100:4: density 1100 kg/m^3, viscosity ratio 4"))
    assert lines[row + 1].split() == ["speed", "\\", "level", "0", "m", "0.5", "m"]
    assert lines[row + 2].split() == ["0.3", "m/s", "0.40", "(3.0)", "1.50", "(3.0)"]
    assert lines[row + 3].split() == ["0.7", "m/s", "5.00", "(3.0)", "*", "FELL", "3.2", "s"]
    water = lines.index("water: density 1000 kg/m^3, viscosity ratio 1")
    assert lines[water + 2].split() == ["0.3", "m/s", "0.20", "(3.0)", "3.00", "(3.0)", "*"]
    assert lines[water + 3].split() == ["0.7", "m/s", "0.40", "(7.0)", "*", "0.40", "(3.0)"]


def test_plot_writes_the_heat_maps_of_the_cells(tmp_path):
    path = tmp_path / "envelope.png"
    d = plot_envelope(HAND_MADE, path, title="test", window=20.0)
    assert path.stat().st_size > 10_000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [x[0] for x in d["liquids"]] == ["water", "1100:4"] and d["speeds"].tolist() == [0.3, 0.7]
    assert d["levels"].tolist() == [0.0, 0.5]
    np.testing.assert_allclose(d["error"]["water"], [[0.2, 3.0], [0.4, 0.4]])
    np.testing.assert_allclose(d["slip"]["water"], [[3.0, 3.0], [7.0, 3.0]])
    assert d["fell"]["1100:4"].tolist() == [[False, False], [False, True]]
    assert np.isnan(d["error"]["1100:4"][1, 1]) and d["fall_time"]["1100:4"][1, 1] == 3.25
    assert d["meets"]["water"].tolist() == [[True, False], [False, True]]
    assert d["beyond_gait"]["water"].tolist() == [[False, True], [False, False]] and not d["beyond_gait"]["1100:4"].any()
    assert d["gait"]["water"][0, 1] == pytest.approx(0.95 / 0.97**2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["envelope.png"]  # no temporary left


def test_cli_json_and_plot_of_a_small_grid(tmp_path, capsys):
    """A fall (maple syrup with the seed's drag, viscosity ratio 170, at 0.5 m falls within 2 s) gives null
    speeds in strict JSON; the plot is written."""
    plot = tmp_path / "env.png"
    grid = ["--speeds", "0.5", "--levels", "0,0.5", "--liquids", "water,1330:170"]
    code, out, err = run_main(capsys, "envelope", *grid, "--duration", "3", "--window", "1", "--json", "--plot", plot)
    assert code == 0, err
    r = strict_json(out)
    assert [(c["liquid"], c["level"]) for c in r["cells"]] == [("water", 0.0), ("water", 0.5), ("1330:170", 0.0),
                                                                ("1330:170", 0.5)]  # fmt: skip
    syrup = r["cells"][3]
    assert syrup["fell"] and syrup["mean_speed"] is None and 0 < syrup["fall_time"] < 2.0
    assert r["falls"] == sum(c["fell"] for c in r["cells"]) >= 1 and r["cell_count"] == 4
    assert r["cells_meeting_target"] == sum(c["meets_target"] for c in r["cells"])
    assert (r["duration"], r["window"], r["switch_at"], r["controller"]) == (3.0, 1.0, None, "default")
    assert r["plot"] == str(plot) and plot.read_bytes()[:4] == b"\x89PNG"


def test_cli_params_file_applies_its_parameters_and_warmup(model, tmp_path, capsys):
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"names": ["step_time"], "values": [0.5], "replay": {"warmup": 1.0}}))
    code, out, err = run_main(capsys, "envelope", "--params", params, "--speeds", "0.6", "--levels", "0.5",
                              "--liquids", "brine", "--duration", "2.5", "--window", "1", "--json")  # fmt: skip
    assert code == 0, err
    (c,) = strict_json(out)["cells"]
    ctrl = load_controller(model)
    _, rows = ctrl.decode(["step_time"], np.array([0.5]))
    brine = load_liquid("brine")
    res = run_walks(model, ctrl, duration=2.5, window=1.0, warmup=1.0, params=np.vstack([rows, ctrl.params]),
                    commands=CommandSchedule.make(speed=0.6),
                    liquid=LiquidSchedule.make(brine.drag_model, level=0.5, density=brine.density, viscosity=brine.viscosity))
    m = res.metrics
    assert c["mean_speed"] == m["mean_speed"][0] and c["steps"] == m["steps"][0]
    assert m["mean_speed"][1] != m["mean_speed"][0]  # the default's step time walks otherwise


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--speeds", ""], "--speeds: expected a comma-separated list"),
        (["--speeds", "0.3,,0.5"], "--speeds: expected a comma-separated list"),
        (["--speeds", "0,0.5"], "--speeds: must be a finite number > 0"),
        (["--speeds", "0.5,fast"], "--speeds: expected a number"),
        (["--speeds", "0.5,0.50"], "--speeds: the list repeats a value"),
        (["--levels", "-0.5"], "--levels: must be a finite number >= 0"),
        (["--levels", "nan"], "--levels: must be a finite number >= 0"),
        (["--liquids", "mercury_soup"], "--liquids: unknown liquid 'mercury_soup'"),
        (["--liquids", "1000:"], "--liquids: expected a number"),
        (["--liquids", "1000:1:2"], "--liquids: expected a preset name or RHO:MU"),
        (["--liquids=-5:1"], "--liquids: must be a finite number >= 0"),
        (["--liquids", "water,water"], "--liquids: the list repeats an item"),
        (["--levels", "1e300"], "--levels: 1e+300 m is outside 0 to 5 m"),
        (["--speeds", "9"], "--speeds: 9 m/s is outside -3 to 3 m/s"),
        (["--liquids", "1e300:1"], "--liquids: 1e+300 kg/m^3 is outside"),
        (["--liquids", "1000:1e9"], "--liquids: 1e+09 x water is outside"),
        (["--speeds", ",".join(f"{0.3 + 1e-4 * i:.4f}" for i in range(3000)),
          "--levels", ",".join(f"{1e-3 * i:.3f}" for i in range(900))], "the grid: 1.62e+07 walk(s) of 60 s would need"),
        (["--liquids", "1000:1,1000.0:1"], "--liquids: two liquids share a name"),
        (["--duration", "0"], "--duration: must be a positive finite number"),
        (["--duration", "inf"], "--duration: must be a positive finite number"),
        (["--duration", "20", "--window", "30"], "--window: must be > 0 and at most --duration (20 s)"),
        (["--window", "nan"], "--window"),
        (["--switch-at", "60"], "--switch-at: must be >= 0 and before the end of the walk (60 s)"),
        (["--switch-at", "-1"], "--switch-at"),
        (["--duration", "1.5", "--window", "1"], "ends within its warm-up"),
        (["--plot", "map.jpg"], "the name must end in .png"),
        (["--plot", "no/such/dir/map.png"], "does not exist"),
        (["--params", "no/such/file.json"], "no such file"),
        (["--config", "no/such/controller.toml"], "no such file"),
        (["--duration", "abc"], "--duration: invalid float value"),
        (["--speeds", "fast", "--plot", "OUT"], "--speeds"),  # nothing written on error
        (["--frobnicate"], "unrecognized"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    args = [str(tmp_path / "map.png") if a == "OUT" else a for a in args]
    code, out, err = run_main(capsys, "envelope", *args)
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1 and lines[0].startswith("warpwalk: error: "), err
    assert needle in lines[0], lines[0]
    assert list(tmp_path.iterdir()) == []
