"""Throughput benchmark (``warpwalk bench``): warpwalk and MuJoCo side by side, same machine, same run.

Scenario "passive": the Bip released at rest standing on the ground with no
joint torques (it collapses, so contacts come and go), dt = 5e-4 s. MuJoCo
runs the exported MJCF with ``mujoco.rollout`` (nthread 2 and 1) from the same
initial state. Figures are candidate-steps per second; the real-time factor
is simulated seconds per wall second of each candidate. Compile and warm-up
time is measured apart and never included.
"""

from __future__ import annotations

import os
import time

import numpy as np

from .launch import default_threads
from .model import load_character
from .poses import standing_pose
from .simulate import simulate


def _warpwalk_rate(model, q0, n: int, steps: int) -> float:
    qb = np.tile(q0, (n, 1))
    simulate(model, qb, steps=2)  # warm-up: allocations and (cached) kernel load
    t = time.perf_counter()
    simulate(model, qb, steps=steps)
    return n * steps / (time.perf_counter() - t)


def _mujoco_rate(model, q0, n: int, steps: int, nthread: int) -> float:
    import mujoco
    from mujoco import rollout

    from .mjcf import mjcf_string

    mj = mujoco.MjModel.from_xml_string(mjcf_string(model))
    datas = [mujoco.MjData(mj) for _ in range(nthread)]
    d = datas[0]
    d.qpos[:] = q0
    mujoco.mj_forward(mj, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros(mujoco.mj_stateSize(mj, spec))
    mujoco.mj_getState(mj, d, x0, spec)
    chunk = min(steps, 100)
    x = np.tile(x0, (n, 1))
    out = np.empty((n, chunk, x0.size))
    rollout.rollout(mj, datas, x, nstep=2)  # warm-up
    t = time.perf_counter()
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        rollout.rollout(mj, datas, x, nstep=k, state=out[:, :k])
        x = out[:, k - 1].copy()
        done += k
    return n * steps / (time.perf_counter() - t)


def run_bench(candidates=(1, 16, 256, 1024), duration: float = 0.5, mujoco: bool = True) -> dict:
    """Measure all scenarios for each batch size; returns a JSON-ready dict."""
    t0 = time.perf_counter()
    model = load_character()
    q0 = standing_pose(model)
    simulate(model, q0, steps=1)
    warmup = time.perf_counter() - t0
    dt = model.timestep
    steps = max(1, int(round(duration / dt)))
    have_mujoco = False
    if mujoco:
        try:
            import mujoco as _  # noqa: F401

            have_mujoco = True
        except ImportError:
            pass
    rows = []
    for n in candidates:
        row = {"candidates": n, "warpwalk_passive": _warpwalk_rate(model, q0, n, steps)}
        if have_mujoco:
            row["mujoco_rollout_2t"] = _mujoco_rate(model, q0, n, steps, 2)
            row["mujoco_rollout_1t"] = _mujoco_rate(model, q0, n, steps, 1)
            row["ratio_vs_mujoco_2t"] = row["warpwalk_passive"] / row["mujoco_rollout_2t"]
        row["warpwalk_realtime_factor"] = row["warpwalk_passive"] / n * dt
        rows.append(row)
    return {
        "scenario": "passive: Bip released standing, no torques, ground contact",
        "timestep_s": dt,
        "simulated_seconds": steps * dt,
        "threads": default_threads(),
        "cpu_count": os.cpu_count(),
        "warmup_compile_s": warmup,
        "units": "candidate-steps per second",
        "rows": rows,
    }


def format_table(result: dict) -> str:
    """Human-readable table of ``run_bench`` output."""
    cols = [k for k in result["rows"][0] if k != "candidates"]
    head = f"{'N':>6} " + " ".join(f"{c:>22}" for c in cols)
    lines = [
        f"{result['scenario']}; dt {result['timestep_s']} s, {result['simulated_seconds']} s simulated, "
        f"{result['threads']} threads; warm-up/compile {result['warmup_compile_s']:.1f} s",
        f"({result['units']}; ratio = warpwalk / MuJoCo rollout with 2 threads)",
        head,
    ]
    for r in result["rows"]:
        lines.append(f"{r['candidates']:>6} " + " ".join(f"{r[c]:>22.3f}" if c.startswith(("ratio", "warpwalk_real"))
                                                          else f"{r[c]:>22,.0f}" for c in cols))  # fmt: skip
    return "\n".join(lines)
