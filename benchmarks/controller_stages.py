"""Where the walking controller's time goes: the cost of each stage of one control step.

N candidates of the default controller walk 1 s in 0.5 m of water (as ``warpwalk bench
--profile``); then, on copies of that state, one launch per k runs the first k stages of
kernels/walk.py's eval_walk_controller (a copy of its stage calls, in its order: keep the two in
step) ``reps`` times per candidate. A stage's
cost is the difference of consecutive prefixes [us of process CPU time per candidate-step]; the
repetitions drift the copy as the profile's controller part does (the phase advances, a stance
swap may happen). Run: python benchmarks/controller_stages.py [--candidates 256] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import warp as wp

import warpwalk as ww
from warpwalk.balls import NO_BALLS
from warpwalk.bench import WATER
from warpwalk.kernels.learning import advance_phase, observe
from warpwalk.kernels.metrics import target_acceleration
from warpwalk.kernels.schedule import schedule_at
from warpwalk.kernels.swing import compute_swing_ik, update_manual_weight
from warpwalk.kernels.torques import (
    actuator_effort,
    add_gravity_compensation,
    add_virtual_force,
    apply_stance_hip_rule,
    compute_pd_torques,
    joint_torques_to_tau,
    torque_demand,
    virtual_force,
)
from warpwalk.kernels.trajectories import compute_targets
from warpwalk.kernels.types import BallArrays, DataArrays, LiquidArrays, ModelArrays, StateArrays
from warpwalk.kernels.walk_types import (
    P_STEP_TIME,
    CommandArrays,
    ControllerArrays,
    ControllerDataArrays,
    ControllerStateArrays,
    MetricArrays,
)
from warpwalk.kernels.walker import make_walker, model_mass, param, set_stance
from warpwalk.launch import launch
from warpwalk.walk import CommandSchedule, start_walks

wp.set_module_options({"enable_backward": False})

STAGES = ("walker (sensing)", "phase, stance swap, learning", "manual-swing weight", "targets (trajectories)",
          "swing IK", "PD torques", "gravity/buoyancy/drag compensation", "virtual force", "stance-hip rule",
          "tau = S^T T", "effort, demand", "observe, phase, target acceleration")  # fmt: skip


@wp.kernel
def controller_prefix(
    model: ModelArrays, liquid: LiquidArrays, balls: BallArrays, ctrl: ControllerArrays, cmd: CommandArrays,
    cs: ControllerStateArrays, cdata: ControllerDataArrays, state: StateArrays, data: DataArrays, metrics: MetricArrays,
    stages: int, reps: int, cid_offset: int,
):  # fmt: skip
    """The first ``stages`` stages of eval_walk_controller, ``reps`` times per candidate."""
    cid = wp.tid() + cid_offset
    row = cid % liquid.knot_time.shape[0]
    dt = model.timestep
    for r in range(reps):
        liquid_now = schedule_at(state.time[cid], liquid.knot_time, liquid.knot_value, row)
        w = make_walker(cid, model, ctrl, cmd, cs, state, data, liquid_now, liquid.drag_model[row])
        if stages >= 2:
            w = set_stance(w, ctrl, cs, data, advance_phase(w, model, ctrl, cs, state, data, metrics))
        if stages >= 3:
            update_manual_weight(w, model, ctrl, cs)
        if stages >= 4:
            compute_targets(w, model, ctrl, cdata)
        if stages >= 5:
            w.com_offset = compute_swing_ik(w, model, ctrl, cs, cdata, data)
        if stages >= 6:
            compute_pd_torques(w, model, ctrl, cdata, data)
        if stages >= 7:
            add_gravity_compensation(w, model, ctrl, cdata, data)
        hip_vf = wp.vec3d()
        if stages >= 8:
            hip_vf = add_virtual_force(w, model, ctrl, cdata, data, virtual_force(w, ctrl, model_mass(model)))
        if stages >= 9:
            apply_stance_hip_rule(w, model, ctrl, cdata, data, hip_vf)
        if stages >= 10:
            joint_torques_to_tau(cid, model, cdata, data)
        if stages >= 11:
            cdata.effort[cid] = actuator_effort(cid, model, data)
            cdata.demand[cid] = torque_demand(cid, model, data)
        if stages >= 12:
            observe(w, cs, dt)
            cs.phase[cid] = w.phase + dt / param(w, ctrl, P_STEP_TIME)
            cdata.target_accel[cid] = target_acceleration(w, ctrl, cs, cdata, dt)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--candidates", type=int, default=256)
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    model = ww.load_character()
    buf = start_walks(model, ww.load_controller(model), [CommandSchedule()] * a.candidates, [WATER["seed"]], [NO_BALLS])
    buf.advance(round(1.0 / model.timestep))
    cost = [0.0]
    for k in range(1, len(STAGES) + 1):
        best = float("inf")
        for _ in range(a.repeat):
            b = buf.copy()
            t = time.process_time()
            launch(controller_prefix, b.n, [*b.kernel_args(), k, a.reps])
            best = min(best, time.process_time() - t)
        cost.append(1e6 * best / (a.candidates * a.reps))
    print(f"controller stages, us of CPU time per candidate-step ({a.candidates} candidates, best of {a.repeat}):")
    for k, name in enumerate(STAGES):
        print(f"  {name:40s} {cost[k + 1] - cost[k]:7.3f}")
    print(f"  {'all stages':40s} {cost[-1]:7.3f}")


if __name__ == "__main__":
    main()
