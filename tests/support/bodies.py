"""Models for the tests: the Bip with changed fields, one-body models, random states, a standing hold."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from warpwalk.character import BodyConfig, CharacterConfig, ShapeConfig, load_character_config
from warpwalk.model import JOINT_NV, build_model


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


def sphere_model(radius, density, position=(0.0, 0.0, 0.0)):
    """A free sphere of ``radius`` [m] and ``density`` [kg/m^3] at ``position`` [m]."""
    mass = density * 4.0 / 3.0 * math.pi * radius**3
    sphere = ShapeConfig(type="sphere", center=(0.0, 0.0, 0.0), radius=radius)
    return single_body(sphere, mass, [0.4 * mass * radius**2] * 3, position=position)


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
