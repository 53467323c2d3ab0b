"""A recording of the falling Bip with a liquid and two balls, for the USD tests."""

import numpy as np

import warpwalk as ww
from warpwalk.poses import axis_angle_quat, standing_pose
from warpwalk.recording import record_frames

RECORD_EVERY = 33  # physics steps per frame: ~60 fps at dt = 5e-4 s
MODES = [(ext, shapes) for ext in (".usda", ".usdc", ".usdz") for shapes in ("implicit", "mesh")]
METADATA = {"speed": np.float64(1.25), "level": 0.5, "name": "walk", "parameters": np.arange(3.0),
            "liquid": {"density": np.float32(1000.0), "viscosity": 1e-3}}  # fmt: skip
BALL_RADIUS = np.array([0.05, 0.08])


def make_recording(model, levels=(0.0, 0.0), balls=True):
    """The Bip falling from 0.3 m for 1.5 s at ~60 fps, the liquid level ramping from levels[0] to levels[1] [m];
    two balls flying and spinning if ``balls``."""
    r = ww.simulate(model, standing_pose(model, clearance=0.3), steps=3000, record_every=RECORD_EVERY)
    nf = len(r.frames_time)
    extra = {}
    if balls:
        t = r.frames_time[:, None, None]
        spin = np.array([axis_angle_quat([0, 0, 1], 3.0 * ti) for ti in r.frames_time])  # 3 rad/s about z
        extra = dict(ball_pos=np.array([[1.0, 1.0, 0.0], [-1.0, 0.5, 0.5]]) + t * [0.5, 0.0, -0.2],
                     ball_quat=np.stack([spin, spin], 1), ball_radius=BALL_RADIUS)  # fmt: skip
    return record_frames(model, r.frames_time, r.frames_q[:, 0], fps=1 / (RECORD_EVERY * model.timestep),
                         liquid_level=np.linspace(*levels, nf), metadata=dict(METADATA), **extra)  # fmt: skip
