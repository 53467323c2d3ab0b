"""The profiling kernel of ``warpwalk bench --profile``: one part of a walk step, repeated.

Each thread repeats one part (codes.ProfilePart) of kernels/walk.py's step ``reps`` times on its
candidate's state, so that the part's cost per candidate-step is the launch's time over
N * reps. The host runs it on copies of a walk's buffers (warpwalk/profile.py), so the walk's
state stays as it was for the next part; within one launch the repetitions see what the
earlier ones wrote (the drift below), which changes no part's control flow much:

- kinematics (eval_kinematics): rewrites the same poses, twists and motion subspaces;
- contacts (eval_ground_contacts, ground only): each repetition moves the contact anchors by one
  step of the frozen body motion, and adds its forces to data.body_fext once more;
- liquid (the schedule look-up, then drag, buoyancy and added mass): rewrites the same forces and
  adds them to data.body_fext once more;
- controller (eval_walk_controller, after its own schedule look-up for the liquid): successive
  control steps on a frozen body: the phase advances by dt / step time per repetition and a
  stance swap may happen once;
- ABA (torque clamp, joint limits, eval_aba): each repetition adds the joint-limit torques to
  data.tau once more (clamped again the next time);
- integration (integrate_step): successive steps at the same accelerations; the time advances;
- metrics (update_metrics): accumulates the objective's integrals once per repetition.

Failed or fallen candidates are not skipped (the walk's kernel would skip them).
"""

import warp as wp

from .codes import PART_ABA, PART_CONTACTS, PART_CONTROLLER, PART_INTEGRATION, PART_KINEMATICS, PART_LIQUID
from .contact import eval_ground_contacts
from .liquid import eval_liquid_forces
from .metrics import update_metrics
from .schedule import schedule_at
from .step import eval_joint_dynamics, integrate_step
from .tree import eval_kinematics
from .types import BallArrays, DataArrays, LiquidArrays, ModelArrays, StateArrays
from .walk import eval_walk_controller
from .walk_types import CommandArrays, ControllerArrays, ControllerDataArrays, ControllerStateArrays, MetricArrays

wp.set_module_options({"enable_backward": False})


@wp.kernel
def profile_part(
    model: ModelArrays, liquid: LiquidArrays, balls: BallArrays, ctrl: ControllerArrays, cmd: CommandArrays,
    cs: ControllerStateArrays, cdata: ControllerDataArrays, state: StateArrays, data: DataArrays, metrics: MetricArrays,
    part: int, reps: int, cid_offset: int,
):  # fmt: skip
    """Repeat ``part`` (a codes.ProfilePart) ``reps`` times for each candidate (arguments as simulate_walk's)."""
    cid = wp.tid() + cid_offset
    row = cid % liquid.knot_time.shape[0]
    origin = data.body_pos[cid, 0]
    for r in range(reps):
        if part == PART_KINEMATICS:
            eval_kinematics(cid, model, state.q, state.qd, data)
        elif part == PART_CONTACTS:
            eval_ground_contacts(cid, model, state, data, origin)
        elif part == PART_LIQUID:
            now = schedule_at(state.time[cid], liquid.knot_time, liquid.knot_value, row)
            eval_liquid_forces(cid, model, data, origin, now, liquid.drag_model[row], liquid.added_mass[row])
        elif part == PART_CONTROLLER:
            now = schedule_at(state.time[cid], liquid.knot_time, liquid.knot_value, row)
            eval_walk_controller(cid, model, ctrl, cmd, cs, cdata, state, data, metrics, now, liquid.drag_model[row])
        elif part == PART_ABA:
            eval_joint_dynamics(cid, model, state, data)
        elif part == PART_INTEGRATION:
            integrate_step(cid, model, state, data)
        else:
            update_metrics(cid, model, ctrl, cmd, cs, cdata, state, data, metrics)
