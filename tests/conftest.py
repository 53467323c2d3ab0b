"""Shared fixtures. Warp caches compiled kernels on disk, so each kernel module
compiles once per machine; the model is built once per test session."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import tomli_w

import warpwalk as ww
from warpwalk.character import BodyConfig, CharacterConfig, ShapeConfig, load_character_config
from warpwalk.model import JOINT_NV, build_model
from warpwalk.poses import axis_angle_quat, standing_pose


def qmul(a, b):
    """Hamilton product of (w, x, y, z) quaternions (..., 4)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    w1, v1, w2, v2 = a[..., :1], a[..., 1:], b[..., :1], b[..., 1:]
    return np.concatenate([w1 * w2 - (v1 * v2).sum(-1, keepdims=True), w1 * v2 + w2 * v1 + np.cross(v1, v2)], -1)


def quat_exp(phi):
    """Unit (w, x, y, z) quaternion of the rotation vector ``phi`` (3,)."""
    a = np.linalg.norm(phi)
    return np.array([1.0, 0, 0, 0]) if a == 0 else np.concatenate([[np.cos(a / 2)], np.sin(a / 2) * np.asarray(phi) / a])


def rotvec(q):
    """Rotation vectors (..., 3) of (w, x, y, z) quaternions (..., 4), angles in [0, pi]."""
    q = np.asarray(q, float)
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    return 2 * np.arctan2(s, q[..., :1]) * q[..., 1:] / np.maximum(s, 1e-300)


@pytest.fixture(scope="session")
def model():
    return ww.load_character()


def variant(**changes):
    """The default Bip with some top-level config fields replaced (e.g. gravity)."""
    return build_model(dataclasses.replace(load_character_config(), **changes))


def single_body(shape: ShapeConfig, mass: float, inertia, friction=0.8, gravity=(0.0, -9.81, 0.0), position=(0, 0, 0)):
    """A one-body model (free joint) with one collision shape; contact, liquid and timestep of the Bip."""
    base = load_character_config()
    body = BodyConfig(name="body", mass=mass, principal_inertia=tuple(inertia), friction=friction, shapes=(shape,))
    cfg = CharacterConfig(
        name="single", gravity=tuple(gravity), timestep=base.timestep, root="body", root_position=tuple(position),
        contact=base.contact, joint_limits=base.joint_limits, liquid=base.liquid, body=(body,),
    )  # fmt: skip
    return build_model(cfg)


def random_states(model, n, rng, scale_qd=2.0, scale_tau=20.0):
    """Random configurations (random unit quaternions for free and ball joints), velocities, torques."""
    q = np.tile(model.q_rest, (n, 1))
    qs = model.body_q_start.numpy()
    for i, t in enumerate(model.joint_types):
        s = qs[i]
        if t == "free":
            q[:, s : s + 3] += rng.normal(size=(n, 3))
            quat = rng.normal(size=(n, 4))
            q[:, s + 3 : s + 7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        elif t == "ball":
            quat = rng.normal(size=(n, 4))
            q[:, s : s + 4] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        elif t == "hinge":
            q[:, s] = rng.uniform(-2, 2, n)
        else:
            q[:, s : s + 2] = rng.uniform(-2, 2, (n, 2))
    return q, rng.normal(size=(n, model.nv)) * scale_qd, rng.normal(size=(n, model.nv)) * scale_tau


# Joint-space PD hold that keeps the Bip standing: stiff enough at the ankles to
# beat the gravitational stiffness m g h ~ 750 N m/rad, with damping kept below
# the explicit-integration limit kd dt / I < 2 on the light distal bodies.
HOLD_GAINS = {
    "torso": (1000, 50), "head": (200, 20), "lUpperArm": (20, 5), "rUpperArm": (20, 5),
    "lLowerArm": (5, 1), "rLowerArm": (5, 1), "lUpperLeg": (1000, 50), "rUpperLeg": (1000, 50),
    "lLowerLeg": (1000, 30), "rLowerLeg": (1000, 30), "lFoot": (1500, 10), "rFoot": (1500, 10),
    "lToes": (10, 0.5), "rToes": (10, 0.5),
}  # fmt: skip


def hold_gains(model):
    kp, kd = np.zeros(model.nv), np.zeros(model.nv)
    ds = model.body_qd_start.numpy()
    for b, (p, d) in HOLD_GAINS.items():
        i = model.body_index(b)
        n = JOINT_NV[model.joint_types[i]]
        kp[ds[i] : ds[i] + n], kd[ds[i] : ds[i] + n] = p, d
        if model.joint_types[i] == "universal":
            kd[ds[i] + 1] = 2.0  # foot roll axis: tiny inertia
    return kp, kd


def run_cli(*args, timeout=600):
    """Run ``warpwalk ARGS`` in a subprocess; returns CompletedProcess (text)."""
    return subprocess.run(
        [sys.executable, "-m", "warpwalk", *args], capture_output=True, text=True, timeout=timeout
    )


__all__ = [
    "ShapeConfig", "axis_angle_quat", "hold_gains", "random_states", "run_cli", "single_body", "standing_pose",
    "tiny_sweep_toml", "variant",
]  # fmt: skip


def tiny_sweep_toml(levels=(0.0, 0.5), duration: float = 2.0) -> str:
    """The smallest real sweep of the walking objective: one run per level [m] at 0.7 m/s, f(3,6,1), 4
    candidates x 1 generation of ``duration`` s walks with a 1 s warm-up. Its best walks do not meet the
    speed test: that is not what the tests using it check."""
    return tomli_w.dumps({
        "name": "tiny", "seed": 0,
        "study": [{"name": "t", "levels": list(levels), "speeds": [0.7], "weights": [[3.0, 6.0, 1.0]], "seeds": [1]}],
        "cma": {"popsize": 4, "max_generations": 1, "sigma0": 0.1},
        "problem": {"duration": duration, "warmup": 1.0},
    })  # fmt: skip


@pytest.fixture(scope="session")
def tiny_sweep(tmp_path_factory):
    """Output directory of ``tiny_sweep_toml()``, run once per session in-process; tests must not write into it."""
    from warpwalk.sweep import run_sweep

    d = tmp_path_factory.mktemp("tiny_sweep")
    (d / "tiny.toml").write_text(tiny_sweep_toml())
    run_sweep(d / "tiny.toml", d / "out", workers=1, progress=False)
    return d / "out"
