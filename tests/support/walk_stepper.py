"""One candidate of the walking kernel stepped one control step at a time, for controller tests."""

from __future__ import annotations

from warpwalk import walk as W
from warpwalk.balls import NO_BALLS, ball_arrays
from warpwalk.walk_buffers import WalkBuffers

BALL_WALK_SPEED = 0.7  # m/s: the walk speed the (absent) balls are aimed for


class WalkStepper:
    """One candidate walked one control step per ``step()``, the warm-up off; its WalkBuffers (state,
    data, cs, cdata, metrics, ...) are readable in between as attributes."""

    def __init__(self, model, ctrl, cmds, liquid, q0=None, qd0=None):
        if q0 is None:
            q0, qd0 = W.initial_state(model, ctrl, cmds, 1)
        arrays = ctrl.candidates()
        arrays.warmup = 0.0
        balls = ball_arrays([NO_BALLS], [BALL_WALK_SPEED])
        self.buffers = WalkBuffers.create(model, ctrl, arrays, cmds, [liquid], balls, q0, qd0)

    def __getattr__(self, name):
        return getattr(self.buffers, name)

    def step(self):
        self.buffers.advance(1, threads=1)
