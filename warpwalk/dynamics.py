"""Batched rigid-body dynamics API (SPEC section 9): no contact, no liquid, gravity on.

Inputs are float64 numpy arrays with a leading candidate dimension (a single
vector is treated as one candidate); outputs are float64 numpy arrays of shape
(N, ...). Kernels run in float64.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .kernels import dynamics_api as K
from .launch import launch
from .model import Model
from .runtime import DEVICE
from .state import as_batch, make_data


def _wp(a: np.ndarray):
    return wp.array(a, dtype=wp.float64, device=DEVICE)


def _inputs(model: Model, q, qd):
    q = as_batch(q, model.nq, "q")
    n = q.shape[0]
    qd = np.zeros((n, model.nv)) if qd is None else np.broadcast_to(as_batch(qd, model.nv, "qd", n), (n, model.nv))
    return n, _wp(q), _wp(np.ascontiguousarray(qd))


def forward_dynamics(model: Model, q, qd, tau) -> np.ndarray:
    """Generalized accelerations qdd (N, nv) = M^-1 (tau - C(q, qd)) by the articulated-body algorithm.

    q (N, nq), qd (N, nv), tau (N, nv) generalized forces (root: world force [N]
    and body-frame torque [N m]; joints: torques [N m] in the child frame).
    """
    n, qw, qdw = _inputs(model, q, qd)
    tau = np.broadcast_to(as_batch(tau, model.nv, "tau", n), (n, model.nv))
    out = wp.zeros((n, model.nv), dtype=wp.float64, device=DEVICE)
    data = make_data(model, n)
    launch(K.compute_forward_dynamics, n, [model.arrays, qw, qdw, _wp(np.ascontiguousarray(tau)), data, out])
    return out.numpy()


def inverse_dynamics(model: Model, q, qd, qdd) -> np.ndarray:
    """Generalized forces tau (N, nv) = M(q) qdd + C(q, qd) by recursive Newton-Euler."""
    n, qw, qdw = _inputs(model, q, qd)
    qdd = np.broadcast_to(as_batch(qdd, model.nv, "qdd", n), (n, model.nv))
    out = wp.zeros((n, model.nv), dtype=wp.float64, device=DEVICE)
    data = make_data(model, n)
    launch(K.compute_inverse_dynamics, n, [model.arrays, qw, qdw, _wp(np.ascontiguousarray(qdd)), data, out])
    return out.numpy()


def mass_matrix(model: Model, q) -> np.ndarray:
    """Joint-space mass matrix M(q) (N, nv, nv) by the composite-rigid-body algorithm."""
    n, qw, qdw = _inputs(model, q, None)
    out = wp.zeros((n, model.nv, model.nv), dtype=wp.float64, device=DEVICE)
    data = make_data(model, n)
    launch(K.compute_mass_matrix, n, [model.arrays, qw, qdw, data, out])
    return out.numpy()


def forward_kinematics(model: Model, q, qd=None) -> dict[str, np.ndarray]:
    """World pose and velocity of every body's centre of mass.

    Returns dict: "pos" (N, nb, 3) [m], "quat" (N, nb, 4) (w, x, y, z),
    "vel" (N, nb, 3) CoM linear velocity [m/s], "omega" (N, nb, 3) angular
    velocity in world axes [rad/s].
    """
    n, qw, qdw = _inputs(model, q, qd)
    data = make_data(model, n)
    launch(K.compute_body_kinematics, n, [model.arrays, qw, qdw, data])
    return body_frames(data, q=qw)


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors v (..., 3) rotated by unit quaternions (w, x, y, z) (..., 4)."""
    w, u = quat[..., :1], quat[..., 1:]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def momentum(model: Model, q, qd, point=None) -> tuple[np.ndarray, np.ndarray]:
    """Whole-character linear momentum P [kg m/s] and angular momentum L [kg m^2/s] about ``point``
    ((N, 3) or (3,) [m]; default the world origin), world axes, each (N, 3)."""
    fk = forward_kinematics(model, q, qd)
    quat, inertia = fk["quat"], model.body_inertia.numpy()  # principal, body axes
    conj = quat * np.array([1.0, -1.0, -1.0, -1.0])
    spin = quat_rotate(quat, inertia * quat_rotate(conj, fk["omega"]))
    lin = model.body_mass.numpy()[None, :, None] * fk["vel"]
    arm = fk["pos"] - (0.0 if point is None else np.asarray(point, float).reshape(-1, 1, 3))
    return lin.sum(1), (spin + np.cross(arm, lin)).sum(1)


def body_frames(data, q) -> dict[str, np.ndarray]:
    """Body CoM poses and velocities from kinematics scratch (see forward_kinematics)."""
    pos = data.body_pos.numpy()
    xyzw = data.body_rot.numpy()
    twist = data.body_twist.numpy()
    origin = q.numpy()[:, None, 0:3]
    omega = twist[..., 0:3]
    vel = twist[..., 3:6] + np.cross(omega, pos - origin)
    return {"pos": pos, "quat": xyzw[..., [3, 0, 1, 2]], "vel": vel, "omega": omega}


def liquid_forces_about_com(model: Model, q, qd, liquid) -> tuple[np.ndarray, ...]:
    """(drag_force, drag_torque, buoyancy_force, buoyancy_torque) per body, world frame, torques about
    each body's CoM, for liquid arrays ``liquid`` evaluated at t = 0 (see warpwalk.liquid_wrench)."""
    n, qw, qdw = _inputs(model, q, qd)
    data = make_data(model, n)
    launch(K.compute_liquid_wrench, n, [model.arrays, liquid, qw, qdw, data])
    arm = data.body_pos.numpy() - qw.numpy()[:, None, 0:3]
    out = []
    for w in (data.body_drag.numpy(), data.body_buoyancy.numpy()):
        f = w[..., 3:6]
        out += [f, w[..., 0:3] - np.cross(arm, f)]
    return tuple(out)
