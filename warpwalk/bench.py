"""Throughput benchmark (``warpwalk bench``): warpwalk and MuJoCo side by side, same machine, same run.

Every scenario starts the Bip from its standing pose, dt = model.timestep:

- ``passive``: no joint torques, ground contact (it collapses, so contacts come and go);
- ``liquid``: the same in 0.5 m of water (per-element drag and buoyancy; with the Reynolds drag
  model also added mass);
- ``walk``: the default walking controller (``warpwalk walk`` defaults) in 0.5 m of water:
  the full step (controller, liquid, contacts, ABA, metrics).

MuJoCo (when installed) runs ``mujoco.rollout`` on the exported MJCF from the same standing
state, with 2 and 1 threads, without and with its fluid model (inertia-box model, density
1000 kg/m^3, viscosity 0.001 Pa s; MuJoCo's fluid fills the whole world, it has no surface).
Every measurement of one batch size N runs the same number of steps, ``duration`` / dt;
small batches run longer (at least MIN_WORK candidate-steps: by default N < 64) so that they
can be timed. Figures are candidate-steps per second (wall clock); the real-time factor is
simulated seconds per wall second of one candidate; ratios are warpwalk over MuJoCo with 2
threads at equal N (passive over MuJoCo without fluid; liquid and walk over MuJoCo with fluid). Warm-up (kernel
loading, compiling on a first run) and each call's set-up (initial state, allocation: the
same call with 0 steps) are timed apart and not included.

``profile`` adds the per-part cost of a walk step (warpwalk/profile.py) in the same water. Every
result names the CPU and its vector extensions, and carries ``load_warning`` (else null) when the
1-minute load average before the run exceeds the cores the bench leaves idle (CPUs - threads) by
more than LOAD_MARGIN: another job shares the cores, and the figures are low and noisy. With
``repeat`` rounds, each row's ``round_spread`` is the largest over its measurements of the slowest
round's time over the best, minus 1: how much the machine itself moved while the row was measured
(a virtual machine's neighbours do not show in its load average).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import warp as wp

from .errors import UserError
from .launch import default_threads
from .liquid import LiquidSchedule, check_drag_model
from .model import Model, load_character
from .poses import standing_pose
from .profile import run_profile
from .provenance import cpu_vector_extensions, measured_on
from .simulate import simulate

SCENARIOS = ("passive", "liquid", "walk")
WATER = {  # 0.5 m of water for each drag model: 1000 kg/m^3, viscosity ratio 1 = 1.0e-3 Pa s
    "seed": LiquidSchedule.make(level=0.5),
    "reynolds": LiquidSchedule.make("reynolds", level=0.5, density=1000.0, viscosity=1.0e-3),
}
MUJOCO_FLUID = {"density": 1000.0, "viscosity": 0.001}  # kg/m^3, Pa s
MUJOCO_VARIANTS = (("nofluid", 2), ("nofluid", 1), ("fluid", 2), ("fluid", 1))
MIN_WORK = 12_800  # candidate-steps at least per measurement (N >= 64 then run exactly ``duration``)
DEFAULT_CANDIDATES = (1, 16, 64, 256, 1024, 4096)
ROLLOUT_BUFFER_BYTES = 32e6  # MuJoCo rollout state output per chunk of steps, at most
LOAD_MARGIN = 0.5  # load [runnable threads] above the idle cores that counts as another job on the bench's
RATIO_BASE = {"passive": "mujoco_nofluid_2t", "liquid": "mujoco_fluid_2t", "walk": "mujoco_fluid_2t"}


class _Warpwalk:
    """The three warpwalk scenarios; each call runs ``n`` candidates for ``steps`` steps."""

    def __init__(self, model: Model, threads: int | None, water: LiquidSchedule):
        from .controller_arrays import load_controller

        self.model = model
        self.water = water
        self.controller = load_controller(model)
        self.q0 = standing_pose(model)
        self.threads = threads

    def run(self, scenario: str, n: int, steps: int) -> None:
        if scenario == "walk":
            from .walk import CommandSchedule, run_walks

            run_walks(self.model, self.controller, duration=steps * self.model.timestep,
                      commands=[CommandSchedule()] * n, liquid=self.water, threads=self.threads)  # fmt: skip
            return
        liquid = self.water if scenario == "liquid" else LiquidSchedule()
        simulate(self.model, np.tile(self.q0, (n, 1)), steps=steps, liquid=liquid, threads=self.threads)


class _Mujoco:
    """``mujoco.rollout`` of the exported MJCF from the standing state, with or without fluid."""

    def __init__(self, model: Model, q0: np.ndarray):
        import mujoco

        from .mjcf import mjcf_string

        self.mujoco = mujoco
        self.models = {}
        self.state0 = {}
        for fluid in ("nofluid", "fluid"):
            mj = mujoco.MjModel.from_xml_string(mjcf_string(model))
            if fluid == "fluid":
                mj.opt.density, mj.opt.viscosity = MUJOCO_FLUID["density"], MUJOCO_FLUID["viscosity"]
            d = mujoco.MjData(mj)
            d.qpos[:] = q0
            mujoco.mj_forward(mj, d)
            spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
            x0 = np.zeros(mujoco.mj_stateSize(mj, spec))
            mujoco.mj_getState(mj, d, x0, spec)
            self.models[fluid], self.state0[fluid] = mj, x0

    def run(self, fluid: str, nthread: int, n: int, steps: int) -> None:
        from mujoco import rollout

        mj, x0 = self.models[fluid], self.state0[fluid]
        datas = [self.mujoco.MjData(mj) for _ in range(nthread)]
        chunk = max(1, min(steps, int(ROLLOUT_BUFFER_BYTES // (8 * n * x0.size))))  # float64 states
        out = np.empty((n, chunk, x0.size))
        x = np.tile(x0, (n, 1))
        done = 0
        with rollout.Rollout(nthread=nthread) as r:
            while done < steps:
                k = min(chunk, steps - done)
                r.rollout(mj, datas, x, nstep=k, state=out[:, :k])
                x = out[:, k - 1].copy()
                done += k


def _timed(fn, *args) -> float:
    """Wall time [s] of one call of fn(*args)."""
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def best_times(measurements: dict, repeat: int) -> tuple[dict[str, float], dict[str, float]]:
    """Shortest wall time [s] of each of ``measurements`` (name: (fn, args)) over ``repeat`` rounds that
    call each once in turn: interleaved, so that a slow spell of a shared machine falls on warpwalk and
    MuJoCo alike instead of on whichever was being repeated then, and the ratios stay side by side.
    Also each one's spread: its slowest round's time over its best, minus 1 (0 for one round)."""
    times = {name: [] for name in measurements}
    for _ in range(repeat):
        for name, (fn, args) in measurements.items():
            times[name].append(_timed(fn, *args))
    return {k: min(t) for k, t in times.items()}, {k: max(t) / max(min(t), 1e-12) - 1.0 for k, t in times.items()}


def _bytes_per_candidate(struct, n: int) -> int:
    """Bytes of a kernel struct's arrays that have one row per candidate (first dimension n)."""
    arrays = [a for a in vars(struct).values() if isinstance(a, wp.array) and a.shape[0] == n]
    return sum(a.capacity for a in arrays) // n


def memory_per_candidate(model: Model, controller) -> dict[str, int]:
    """Bytes of per-candidate arrays: ``simulation`` (state and step scratch) and ``walk`` (plus the
    controller's state, scratch, metrics and one row of controller parameters, as in a sweep)."""
    from . import walk
    from .state import State, make_data
    from .walk_buffers import make_controller_data, make_controller_state, make_metrics

    n = 2
    state = State(model, np.tile(standing_pose(model), (n, 1)))
    sim = _bytes_per_candidate(state.arrays, n) + _bytes_per_candidate(make_data(model, n), n)
    cmds = [walk.CommandSchedule()] * n
    ctrl = (_bytes_per_candidate(make_controller_state(model, controller, state, cmds), n)
            + _bytes_per_candidate(make_controller_data(model, n), n) + _bytes_per_candidate(make_metrics(n), n)
            + controller.knot_phase.nbytes + controller.knot_value.nbytes + controller.params.nbytes)  # fmt: skip
    return {"simulation": sim, "walk": sim + ctrl}


def load_warning(load: float, cpu_count: int, threads: int) -> str | None:
    """The warning that other jobs share the cores when the 1-minute load average ``load`` before the run
    exceeds the cores that ``threads`` bench threads leave idle on ``cpu_count`` CPUs by LOAD_MARGIN; else None."""
    if load <= max(cpu_count - threads, 0) + LOAD_MARGIN:
        return None
    return (f"load average {load:.2f} before the run on {cpu_count} CPUs with {threads} bench threads: "
            "another job shares the cores; the figures are low and noisy")  # fmt: skip


def run_bench(candidates=DEFAULT_CANDIDATES, duration: float = 0.1, mujoco: bool = True,
              threads: int | None = None, repeat: int = 1, min_work: int = MIN_WORK,
              drag_model: str = "seed", profile: int | None = None) -> dict:  # fmt: skip
    """Measure every scenario for each batch size (see the module docstring); returns a JSON-ready dict.

    ``duration``: simulated seconds per measurement [s], run longer where N * steps < ``min_work``
    candidate-steps; ``threads``: warpwalk launch threads (default: $WARPWALK_THREADS or the CPU count);
    ``repeat``: each figure is the best of that many rounds, each round timing every scenario and MuJoCo
    variant once in turn (best_times; on a machine shared with other jobs);
    ``drag_model``: the water's (liquid and walk scenarios), ``seed`` or ``reynolds``; ``profile``: that
    many candidates for the per-part profile (none without).
    """
    if not candidates or min(candidates) < 1:
        raise UserError(f"bench: candidates must be >= 1, got {list(candidates)}")
    if not 0 < duration < math.inf:
        raise UserError(f"bench: duration must be a positive finite number, got {duration}")
    if threads is not None and threads < 1:
        raise UserError(f"bench: threads must be >= 1, got {threads}")
    if repeat < 1:
        raise UserError(f"bench: repeat must be >= 1, got {repeat}")
    if profile is not None and profile < 1:
        raise UserError(f"bench: profile candidates must be >= 1, got {profile}")
    check_drag_model(drag_model, "bench: drag model")
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    model = load_character()
    ww = _Warpwalk(model, threads, WATER[drag_model])
    load_time = time.perf_counter() - t0
    warmup = {s: _timed(ww.run, s, 2, 2) for s in SCENARIOS}  # kernel loading / first compile
    mj = None
    if mujoco:
        try:
            mj = _Mujoco(model, ww.q0)
        except ImportError:
            pass
    if mj is not None:
        for fluid, nthread in MUJOCO_VARIANTS:
            warmup[f"mujoco_{fluid}_{nthread}t"] = _timed(mj.run, fluid, nthread, 2, 2)
    dt = model.timestep
    rows = []
    for n in candidates:
        steps = max(1, round(duration / dt), math.ceil(min_work / n))
        row = {"candidates": n, "steps": steps}
        measurements = {}
        for s in SCENARIOS:
            measurements[f"setup_{s}_s"] = (ww.run, (s, n, 0))
            measurements[f"warpwalk_{s}"] = (ww.run, (s, n, steps))
        for fluid, nthread in MUJOCO_VARIANTS if mj is not None else ():
            measurements[f"mujoco_{fluid}_{nthread}t"] = (mj.run, (fluid, nthread, n, steps))
        best, spread = best_times(measurements, repeat)
        for s in SCENARIOS:
            row[f"warpwalk_{s}"] = n * steps / max(best[f"warpwalk_{s}"] - best[f"setup_{s}_s"], 1e-9)
            row[f"setup_{s}_s"] = best[f"setup_{s}_s"]
        if mj is not None:
            for fluid, nthread in MUJOCO_VARIANTS:
                row[f"mujoco_{fluid}_{nthread}t"] = n * steps / best[f"mujoco_{fluid}_{nthread}t"]
            for s in SCENARIOS:
                row[f"ratio_{s}"] = row[f"warpwalk_{s}"] / row[RATIO_BASE[s]]
        for s in SCENARIOS:
            row[f"realtime_{s}"] = row[f"warpwalk_{s}"] / n * dt
        row["round_spread"] = max(v for k, v in spread.items() if not k.startswith("setup_"))
        rows.append(row)
    prof = None if profile is None else run_profile(model, ww.controller, ww.water, profile, threads=threads, repeat=repeat)
    return {
        "scenarios": {
            "passive": "Bip released standing, no torques, ground contact",
            "liquid": f"passive in 0.5 m of water, {drag_model} drag model",
            "walk": f"default walking controller in 0.5 m of water, {drag_model} drag model",
            "mujoco": f"mujoco.rollout on the exported MJCF, fluid: {MUJOCO_FLUID}" if mj is not None else None,
        },
        "timestep_s": dt,
        "threads": threads or default_threads(),
        "load_warning": load_warning(load0[0], os.cpu_count() or 1, threads or default_threads()),
        "repeat": repeat,
        "load_average_before": load0,
        "load_average_after": os.getloadavg(),
        "mujoco_version": mj.mujoco.__version__ if mj is not None else None,
        "model_load_s": load_time,
        "warmup_s": warmup,
        **measured_on(),
        "cpu_vector_extensions": cpu_vector_extensions(),
        "memory_per_candidate_bytes": memory_per_candidate(model, ww.controller),
        "units": "candidate-steps per second (wall clock)",
        "rows": rows,
        "profile": prof,
    }
