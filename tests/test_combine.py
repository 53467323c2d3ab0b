"""``warpwalk combine`` on hand-written sweep directories: the variant grid, the seed's swing-ankle mean rule,
the written controller (loads, walks), and one-line errors for missing or repeated cells; the kernels'
state combiner with and without the seed's level rule for the pelvis-torso curve against a numpy reference;
the shipped combined controller's walks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tomli_w
import warp as wp

from support.cli import assert_one_line_error, run_main
from support.controller_files import default_without_liquid_sets
from warpwalk.combine import CHECK_CELLS, SWING_ANKLE, combine, walk_cells
from warpwalk.commands.options import options_named
from warpwalk.controller import default_controller_path, load_controller_config
from warpwalk.controller_arrays import load_controller
from warpwalk.errors import UserError
from support import controller_probe as P
from warpwalk.objective import OPTIMIZED_CURVES, parameter_names
from warpwalk.runtime import DEVICE
from warpwalk.liquid import LiquidSchedule
from warpwalk.walk import CommandSchedule, run_walks

LEVELS = (0.0, 0.25, 0.5)
F361, F281 = [3.0, 6.0, 1.0], [2.0, 8.0, 1.0]


def knot_offset(speed: float, level: float, weights) -> float:
    """What the hand-written best files add to every default knot: distinct per cell and weights."""
    return 0.1 * speed + 0.2 * level + 0.01 * weights[0]


def write_sweep(d: Path, ctrl, cells, replay: dict | None = None, fitness: float | None = None, shift: float = 0.0) -> Path:
    """A sweep directory with config.json and one best file per (speed, level, weights) of ``cells``
    (with the objective's ``replay`` settings and ``fitness`` if given; ``shift`` added to every knot)."""
    (d / "best").mkdir(parents=True)
    names = parameter_names(ctrl)
    runs = []
    for speed, level, weights in cells:
        cell = {"name": f"r_L{level}_V{speed}_w{weights[0]}", "speed": speed, "level": level, "weights": weights}
        values = [ctrl.knot_value[ctrl.curve_names.index(n.split("[")[0]), int(n[:-1].split("[")[1])]
                  + knot_offset(speed, level, weights) + shift for n in names]  # fmt: skip
        best = {"names": names, "values": values, "cell": cell, **({"replay": replay} if replay else {}),
                **({"fitness": fitness} if fitness is not None else {})}  # fmt: skip
        (d / "best" / f"{cell['name']}.json").write_text(json.dumps(best))
        runs.append(cell)
    (d / "config.json").write_text(json.dumps({"runs": runs}))
    return d


@pytest.fixture(scope="module")
def ctrl(model):
    return load_controller(model)


@pytest.fixture
def sweeps(tmp_path, ctrl):
    """Two sweep dirs: 0.3 m/s at the three levels; 0.7 m/s at the three levels, also with f(2,8,1)."""
    slow = write_sweep(tmp_path / "slow", ctrl, [(0.3, h, F361) for h in LEVELS])
    fast = write_sweep(tmp_path / "fast", ctrl, [(0.7, h, w) for h in LEVELS for w in (F361, F281)])
    return slow, fast


@pytest.mark.parametrize("seed_rules", [False, True], ids=["own sets", "seed rules"])
def test_combined_controller_grid_and_swing_ankle_rule(model, ctrl, sweeps, tmp_path, seed_rules):
    """Every cell's optimized knots; with the seed's rules the swing ankle at 0.25 and 0.5 m is their
    mean, at 0 m its own, and the level rule is on; without them every set is its run's own."""
    out = tmp_path / "combined.toml"
    summary = combine(sweeps, out, seed_rules=seed_rules)
    assert summary["variants"] == 6 and summary["speeds"] == [0.3, 0.7] and summary["levels"] == list(LEVELS)
    assert out.read_text().startswith(default_controller_path().read_text().rstrip("\n"))
    cfg = load_controller_config(out)
    assert cfg.combiner.back_level_rule == seed_rules
    assert (load_controller(model, out).arrays.back_comp == ctrl.curve_names.index(BACK)) == seed_rules
    assert [(v.speed, v.level) for v in cfg.variant] == [(s, h) for s in (0.3, 0.7) for h in LEVELS]
    for v in cfg.variant:
        assert set(v.knots) == set(OPTIMIZED_CURVES)
        for curve, values in v.knots.items():
            i = ctrl.curve_names.index(curve)
            default = ctrl.knot_value[i, : ctrl.knot_count[i]]
            if seed_rules and curve == SWING_ANKLE and v.level >= 0.25:  # mean over the levels >= 0.25 m
                expected = default + np.mean([knot_offset(v.speed, h, F361) for h in (0.25, 0.5)])
            else:
                expected = default + knot_offset(v.speed, v.level, F361)
            np.testing.assert_allclose(values, expected, rtol=0, atol=1e-15)


def test_a_passing_supplementary_run_replaces_a_penalized_one(ctrl, tmp_path):
    """A cell in two sweeps: the run whose best passed the speed and balance tests is combined, whatever
    the walks' duration; two passing runs, or none, are one error."""
    slow = write_sweep(tmp_path / "slow", ctrl, [(0.3, h, F361) for h in LEVELS], fitness=5.0)
    fast = write_sweep(tmp_path / "fast", ctrl, [(0.7, h, F361) for h in LEVELS], fitness=5.0)
    (fast / "best" / "r_L0.5_V0.7_w3.0.json").write_text(json.dumps(
        {**json.loads((fast / "best" / "r_L0.5_V0.7_w3.0.json").read_text()), "fitness": 1e10 + 5.0}))  # fmt: skip
    deep = write_sweep(tmp_path / "deep", ctrl, [(0.7, 0.5, F361)], replay={"duration": 30.0, "warmup": 10.0},
                       fitness=6.0, shift=0.05)  # fmt: skip
    out = tmp_path / "c.toml"
    combine([slow, fast, deep], out)
    (v,) = [v for v in load_controller_config(out).variant if (v.speed, v.level) == (0.7, 0.5)]
    i = ctrl.curve_names.index("STANCE_Knee.x")
    np.testing.assert_allclose(v.knots["STANCE_Knee.x"], ctrl.knot_value[i, : ctrl.knot_count[i]]
                               + knot_offset(0.7, 0.5, F361) + 0.05, rtol=0, atol=1e-15)  # fmt: skip
    again = write_sweep(tmp_path / "again", ctrl, [(0.7, 0.5, F361)], fitness=7.0)
    with pytest.raises(UserError, match=r"\(0.7 m/s, 0.5 m\) twice: .*passed the speed and balance tests$"):
        combine([slow, fast, deep, again], tmp_path / "d.toml")
    other = write_sweep(tmp_path / "other", ctrl, [(0.7, 0.5, F361)], replay={"manual_swing": False}, fitness=1.0)
    with pytest.raises(UserError, match="replay settings differ .*one controller and swing mode"):
        combine([slow, fast, other], tmp_path / "e.toml")


def test_combined_controller_loads_and_walks(model, sweeps, tmp_path, capsys):
    out = tmp_path / "combined.toml"
    code, printed, _ = run_main(capsys, "combine", *sweeps, "--out", out, "--weights", "3,6,1")
    assert code == 0 and printed.startswith(f"wrote {out}: 6 variants")
    combined = load_controller(model, out)
    assert combined.arrays.variant_count == 6 and combined.arrays.variant_value.shape[0] == 6
    res = run_walks(model, combined, duration=1.0, commands=CommandSchedule.make(speed=0.5))
    assert not res.metrics["failed"][0] and not res.metrics["fell"][0]


def test_missing_cell_is_named_and_nothing_written(sweeps, tmp_path):
    slow, fast = sweeps
    (fast / "best" / "r_L0.25_V0.7_w3.0.json").unlink()
    out = tmp_path / "combined.toml"
    with pytest.raises(UserError, match=r"no best file for \(0.7 m/s, 0.25 m\)$"):
        combine([slow, fast], out)
    (slow / "best" / "r_L0.0_V0.3_w3.0.json").unlink()
    with pytest.raises(UserError, match=r"no best file for \(0.3 m/s, 0 m\), \(0.7 m/s, 0.25 m\)$"):
        combine([slow, fast], out)
    assert not out.exists()


def test_repeated_cells_and_bad_arguments(sweeps, tmp_path, capsys):
    slow, _ = sweeps
    out = tmp_path / "c.toml"
    assert_one_line_error(capsys, "(0.3 m/s, 0 m) twice", "combine", slow, slow, "--out", out)
    assert_one_line_error(capsys, "must end in .toml", "combine", slow, "--out", tmp_path / "c.txt")
    assert_one_line_error(capsys, "no run with weights 1,1,1", "combine", slow, "--out", out, "--weights", "1,1,1")
    assert_one_line_error(capsys, "--weights: expected three numbers", "combine", slow, "--out", out, "--weights", "3")
    assert_one_line_error(capsys, "not a sweep directory", "combine", tmp_path, "--out", out)
    combine([slow], out)
    assert_one_line_error(capsys, "already has [[variant]] tables", "combine", slow, "--out", out, "--base", out)
    ruled = tmp_path / "ruled.toml"
    ruled.write_text(default_controller_path().read_text() + "\n[combiner]\nback_level_slope = 0.3\n")
    assert_one_line_error(capsys, "has a [combiner] table", "combine", slow, "--out", tmp_path / "r.toml", "--base", ruled)
    assert not (tmp_path / "r.toml").exists()


def test_combined_controller_keeps_the_runs_swing_mode(model, ctrl, tmp_path):
    """The sweep's evaluations walk with the manual swing trajectory (its curves are optimized): the
    combined controller turns it on; runs of another controller or swing mode are refused, runs of
    other walks (duration) combine."""
    replay = {"controller": None, "duration": 2.0, "warmup": 1.0, "manual_swing": True}
    d = write_sweep(tmp_path / "manual", ctrl, [(0.5, h, F361) for h in LEVELS], replay)
    out = tmp_path / "combined.toml"
    combine([d], out)
    assert load_controller_config(out).swing.manual and not load_controller_config().swing.manual
    base = default_controller_path().read_text().rstrip("\n").split("\n")
    changed = [(a, b) for a, b in zip(base, out.read_text().split("\n")) if a != b]
    assert len(changed) == 1 and changed[0][1].startswith("manual = true"), changed
    other = write_sweep(tmp_path / "other", ctrl, [(0.5, h, F361) for h in LEVELS], {**replay, "controller": "x.toml"})
    with pytest.raises(UserError, match=r"optimized on the controller x.toml; give it as --base"), options_named():
        combine([other], tmp_path / "c2.toml")
    mixed = write_sweep(tmp_path / "mixed", ctrl, [(0.3, h, F361) for h in LEVELS], {**replay, "manual_swing": False})
    with pytest.raises(UserError, match=r"replay settings differ"):
        combine([d, mixed], tmp_path / "c3.toml")
    assert not (tmp_path / "c2.toml").exists() and not (tmp_path / "c3.toml").exists()
    longer = write_sweep(tmp_path / "longer", ctrl, [(0.3, h, F361) for h in LEVELS], {**replay, "duration": 3.0})
    combine([d, longer], tmp_path / "c4.toml")  # other walks (duration, warm-up, liquid): the same controller
    assert load_controller_config(tmp_path / "c4.toml").swing.manual


def catmull_rom_ref(phases, values, x):
    """Non-uniform Catmull-Rom through (phases, values) at x (numpy reference): cubic Hermite segments
    with slopes (v[k+1] - v[k-1]) / (p[k+1] - p[k-1]) inside and half the end chord's slope at the
    ends; constant beyond the first and last knot."""
    p, v, x = np.asarray(phases, float), np.asarray(values, float), np.asarray(x, float)
    if len(p) == 1:
        return np.full(x.shape, v[0])
    m = np.empty(len(p))
    m[1:-1] = (v[2:] - v[:-2]) / (p[2:] - p[:-2])
    m[0], m[-1] = 0.5 * (v[1] - v[0]) / (p[1] - p[0]), 0.5 * (v[-1] - v[-2]) / (p[-1] - p[-2])
    i = np.clip(np.searchsorted(p, x, side="right") - 1, 0, len(p) - 2)
    h = p[i + 1] - p[i]
    s = np.clip((x - p[i]) / h, 0.0, 1.0)
    return ((2 * s**3 - 3 * s**2 + 1) * v[i] + (s**3 - 2 * s**2 + s) * h * m[i] + (3 * s**2 - 2 * s**3) * v[i + 1]
            + (s**3 - s**2) * h * m[i + 1])  # fmt: skip


def combiner_ref(grid, x):
    """{index: weight} of the grid values around x with SPEC 6.11's second-order weights (nearest outside)."""
    if x <= grid[0] or x >= grid[-1]:
        return {int(np.argmin(np.abs(np.asarray(grid) - x))): 1.0}
    j = int(np.searchsorted(grid, x))
    e1, e2 = (x - grid[j - 1]) ** 2, (x - grid[j]) ** 2
    return {j - 1: e2 / (e1 + e2), j: e1 / (e1 + e2)}


def combined_curve(model, ctrl, curve, speed, level, phase):
    """The kernels' value of ``curve`` of ``ctrl`` at each (speed [m/s], level [m], phase)."""
    c = ctrl.curve_names.index(curve)
    args = [wp.array(np.asarray(a, float), dtype=wp.float64, device=DEVICE) for a in (speed, level, phase)]
    out = wp.zeros(len(phase), dtype=wp.float64, device=DEVICE)
    wp.launch(P.probe_controller_curve, dim=len(phase), inputs=[ctrl.arrays, c, *args, out], device=DEVICE)
    return out.numpy()


BACK = "pelvis_torso.x"
BACK_KEYS = "[[0.0, -0.003098], [0.3, 0.02], [0.6, 0.05], [0.9, 0.01]]"  # a multi-key pelvis-torso curve


@pytest.mark.parametrize("back_keys,rule", [(None, True), (BACK_KEYS, True), (BACK_KEYS, False)],
                         ids=["one key", "four keys", "rule off"])  # fmt: skip
def test_state_combiner_and_the_back_level_rule(model, tmp_path, back_keys, rule):
    """The kernels' combined curves against numpy (Catmull-Rom per set, SPEC 6.11's weights over speed
    and level); in every set the last pelvis-torso key is the seed's rule 0.4623 h - 0.0156 at the level
    h now, its other keys stay the set's: before the third-last key the curve is the sets' own blend.
    With the rule off (``back_level_rule = false``) every curve is the sets' own blend."""
    speeds, levels = (0.3, 0.7), (0.0, 0.5, 1.0)
    base = default_without_liquid_sets()
    if back_keys:
        base = base.replace("knots = [[0.0, -0.003098]]", f"knots = {back_keys}", 1)
    if not rule:
        base += "\n[combiner]\nback_level_rule = false\n"
    path = tmp_path / "variants.toml"
    path.write_text(base)
    plain = load_controller(model, path)
    rng = np.random.default_rng(3)
    curves = (BACK, "STANCE_Knee.x")
    count = {k: int(plain.knot_count[plain.curve_names.index(k)]) for k in curves}
    sets = {(s, h): {k: rng.uniform(-0.3, 0.3, count[k]).tolist() for k in curves} for s in speeds for h in levels}
    table = [{"speed": s, "level": h, "knots": k} for (s, h), k in sets.items()]
    path.write_text(base + "\n" + tomli_w.dumps({"variant": table}))
    ctrl = load_controller(model, path)
    n = 400
    speed = np.concatenate([rng.uniform(0.2, 0.8, n - 4), [0.3, 0.5, 0.7, 0.9]])
    level = np.concatenate([rng.uniform(-0.1, 1.2, n - 4), [0.0, 0.5, 1.0, 0.25]])
    phase = rng.uniform(-0.05, 1.05, n)
    for curve in curves:
        i = plain.curve_names.index(curve)
        p = plain.knot_phase[i, : count[curve]]
        got = combined_curve(model, ctrl, curve, speed, level, phase)
        own = np.zeros(n)  # the blend of the sets' own curves
        for q in range(n):
            ws, wl = combiner_ref(speeds, speed[q]), combiner_ref(levels, level[q])
            blend = own_blend = 0.0
            for a, wa in ws.items():
                for b, wb in wl.items():
                    values = np.array(sets[speeds[a], levels[b]][curve])
                    own_blend += wa * wb * catmull_rom_ref(p, values, phase[q])
                    if curve == BACK and rule:
                        values[-1] = 0.4623 * level[q] - 0.0156
                    blend += wa * wb * catmull_rom_ref(p, values, phase[q])
            own[q] = own_blend
            assert got[q] == pytest.approx(blend, abs=1e-12), (curve, speed[q], level[q], phase[q])
        if curve == BACK and not rule:
            np.testing.assert_allclose(got, own, rtol=0, atol=1e-12)
        elif curve == BACK:
            after = phase >= p[-1]  # the last key's value: the rule
            np.testing.assert_allclose(got[after], 0.4623 * level[after] - 0.0156, rtol=0, atol=1e-12)
            before = phase <= p[-3] if len(p) >= 3 else np.zeros(n, bool)
            np.testing.assert_allclose(got[before], own[before], rtol=0, atol=1e-12)
            assert after.sum() > 10 and (len(p) == 1 or before.sum() > 100)
            assert np.abs(got - own).max() > 0.01  # the rule changes the curve


def test_check_cells_walk_as_run_walks_and_cover_the_grid_and_between(model):
    """walk_cells: each cell's fall, speed error and per-second energy and drag (after the 2 s warm-up) are
    run_walks' for that cell walked alone; the check grid holds 0.3-0.7 m/s x 0-1 m and cells off its keys."""
    assert {(v, h) for v in (0.3, 0.5, 0.7) for h in (0.0, 0.25, 0.5, 0.75, 1.0)} < set(CHECK_CELLS)
    assert any(v not in (0.3, 0.5, 0.7) and h not in (0.0, 0.25, 0.5, 0.75, 1.0) for v, h in CHECK_CELLS)
    ctrl = load_controller(model)
    cells = [(0.6, 0.35), (0.3, 0.0)]
    rows = walk_cells(model, ctrl, cells, duration=3.0, window=1.0)
    for (v, h), row in zip(cells, rows):
        m = run_walks(model, ctrl, duration=3.0, window=1.0, commands=CommandSchedule.make(speed=v),
                      liquid=LiquidSchedule.make(level=h)).metrics  # fmt: skip
        assert (row["speed"], row["level"], row["fell"]) == (v, h, bool(m["fell"][0]))
        assert row["speed_error"] == m["speed_error"][0] and row["max_slip_m"] == m["max_stance_slip"][0]
        assert row["energy_per_s"] == pytest.approx(m["energy"][0] / 1.0, rel=1e-12)
        assert row["drag_per_s"] == pytest.approx(m["drag"][0] / 1.0, rel=1e-12)
    assert rows[1]["drag_per_s"] == 0.0 < rows[0]["drag_per_s"]  # no liquid on land


PAPER_COMBINED = Path(__file__).resolve().parents[1] / "configs" / "controller" / "paper_combined.toml"
# cells of its check (speed [m/s], level [m]): keys of its grid, between them, and three the 2026-12-24 run's seed rules missed
PAPER_WALKS = ((0.3, 0.0), (0.7, 0.75), (0.7, 1.0), (0.5, 0.5), (0.4, 0.6), (0.6, 0.35), (0.3, 0.5), (0.3, 1.0), (0.5, 0.25))


@pytest.fixture(scope="module")
def paper_walks(model):
    assert set(PAPER_WALKS) <= set(CHECK_CELLS)
    return walk_cells(model, load_controller(model, PAPER_COMBINED), PAPER_WALKS)


def test_the_shipped_combined_controller_walks_its_cells(paper_walks):
    """configs/controller/paper_combined.toml (warpwalk combine of the seed's study run on the shipped
    default, docs/paper_study.md), walked 60 s from standing in water: no fall and the speed within 1 % over
    the last 20 s, on grid keys (the deep fast one included), between them, and where the seed's rules fell
    or ran slow."""
    assert [r for r in paper_walks if r["fell"]] == []
    assert [(r["speed"], r["level"]) for r in paper_walks if not r["speed_error"] <= 0.01] == []


def test_the_shipped_combined_controller_is_what_combine_writes_from_the_study(tmp_path):
    """paper_combined.toml is `warpwalk combine` of the committed sweeps at 0.3 and 0.7 m/s of the study on
    the shipped default (docs/paper_study/sweeps), the default's liquid sets included."""
    study = PAPER_COMBINED.parents[2] / "docs" / "paper_study" / "sweeps"
    out = tmp_path / "combined.toml"
    combine([study / "paper", study / "paper_deep"], out)
    written, shipped = load_controller_config(out), load_controller_config(PAPER_COMBINED)
    default = load_controller_config()
    for key in ("heavy_liquid", "deep_liquid", "deep_heavy_liquid"):
        assert getattr(shipped, key) is not None and getattr(shipped, key) == getattr(default, key)
    assert written == shipped
