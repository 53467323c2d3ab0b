"""A thrown ball launched at once, for the ball kernel's tests."""

import warp as wp

from warpwalk.balls import BallThrows, ball_arrays
from warpwalk.kernels.types import BallArrays
from warpwalk.runtime import DEVICE

BALL = BallThrows(count=1)  # 5 kg, r 0.12 m, k 1e4 N/m, c 134 N s/m


def one_ball(offset, velocity, ball=BALL) -> BallArrays:
    """One ball launched at t = 0 from ``offset`` (from the pelvis, character frame) at ``velocity``."""
    a = ball_arrays([ball], [0.0])
    a.ball_launch_time = wp.array([[0.0]], dtype=wp.float64, device=DEVICE)
    a.ball_launch_offset = wp.array([[offset]], dtype=wp.vec3d, device=DEVICE)
    a.ball_launch_velocity = wp.array([[velocity]], dtype=wp.vec3d, device=DEVICE)
    return a
