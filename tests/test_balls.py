"""Thrown-ball kernel (kernels/balls.py) against closed forms and a numpy re-integration."""

import numpy as np
import pytest

import warpwalk as ww
from support.balls import BALL, one_ball
from support.bodies import variant
from warpwalk.kernels import step as K
from warpwalk.kernels.types import BallArrays
from warpwalk.poses import standing_pose
from warpwalk.launch import launch
from warpwalk.liquid import NO_LIQUID, liquid_arrays
from warpwalk.state import State, make_data, make_joint_control

G = 9.81
def run(model, q0, balls: BallArrays, seconds: float, every: int = 1):
    """Passive character (no torques) and the ball; samples (q, qd, ball pos, ball vel) every ``every`` steps."""
    state = State(model, q0)
    data = make_data(model, 1)
    control = make_joint_control(model, 1)
    args = [model.arrays, liquid_arrays([NO_LIQUID]), balls, control, state.arrays, data]
    out = []
    for _ in range(int(round(seconds / model.timestep)) // every):
        launch(K.simulate_joint_control, 1, [*args, every])
        out.append((state.q[0].copy(), state.qd[0].copy(), state.arrays.ball_pos.numpy()[0, 0].copy(),
                    state.arrays.ball_vel.numpy()[0, 0].copy()))  # fmt: skip
    return [np.array(x) for x in zip(*out)]


def reference_bounce(h0: float, r: float, m: float, k: float, c: float, dt: float, seconds: float):
    """Vertical drop of the ball: m y'' = max(0, k d - c y') - m g, d = max(0, r - y); semi-implicit Euler."""
    y, v, ys, vs = h0, 0.0, [], []
    for _ in range(int(round(seconds / dt))):
        d = r - y
        f = max(0.0, k * d - c * v) if d > 0 else 0.0
        v += (f / m - G) * dt
        y += v * dt
        ys.append(y), vs.append(v)
    return np.array(ys), np.array(vs)


def test_ball_dropped_beside_the_character_bounces_like_the_1d_reference(model):
    q0 = standing_pose(model)
    h0 = q0[1]  # released at pelvis height, 2 m to the side: it never touches the character
    _, _, pos, vel = run(model, q0, one_ball((2.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 2.0)
    y_ref, v_ref = reference_bounce(h0, BALL.radius, BALL.mass, BALL.stiffness, BALL.damping, model.timestep, 2.0)
    np.testing.assert_allclose(pos[:, 1], y_ref, atol=1e-9)
    np.testing.assert_allclose(vel[:, 1], v_ref, atol=1e-8)
    assert np.abs(pos[:, [0, 2]] - pos[0, [0, 2]]).max() < 1e-12  # no horizontal force without sliding
    # it comes to rest on the spring: penetration m g / k
    assert pos[-1, 1] == pytest.approx(BALL.radius - BALL.mass * G / BALL.stiffness, abs=2e-4)


def test_ball_hit_conserves_momentum_of_ball_and_character():
    """Airborne character (5 m up, no ground): total momentum changes only by gravity, P(t) = P(0) + M g t.

    The ball-body forces are equal and opposite within a step, but semi-implicit Euler maps the
    updated velocities through the old configuration, so the discrete momentum drifts at first
    order in dt (as in test_conservation): small, and halving with dt.
    """

    def drift(dt):
        model = variant(timestep=dt)
        q0 = standing_pose(model)
        q0[1] += 5.0
        balls = one_ball((1.0, 0.45, 0.0), (-5.0, 0.0, 0.0))  # from the left, at the torso
        every = int(round(0.01 / dt))
        q, qd, _, vel = run(model, q0, balls, 0.6, every=every)
        fk = ww.forward_kinematics(model, q, qd)
        mass = model.body_mass.numpy()
        p_body = (fk["vel"] * mass[None, :, None]).sum(1)
        t = 0.01 * np.arange(1, len(q) + 1)
        expected = BALL.mass * np.array([-5.0, 0.0, 0.0]) + np.outer(t, [0.0, -(mass.sum() + BALL.mass) * G, 0.0])
        assert vel[-1, 0] > -3.5 and p_body[-1, 0] < -5.0  # the ball really hit and pushed the character to -x
        return np.abs(p_body + BALL.mass * vel - expected).max() / (BALL.mass * 5.0)

    d1, d2 = drift(5e-4), drift(2.5e-4)
    assert d1 < 0.01
    assert d2 < 0.6 * d1
