"""Reference poses of the character."""

from __future__ import annotations

import weakref

import numpy as np

from .dynamics import forward_kinematics
from .model import Model


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation by ``angle`` [rad] about ``axis``."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * a]


def contact_points_world(model: Model, q: np.ndarray, fk: dict | None = None) -> np.ndarray:
    """Lowest points of every contact sphere, world frame [m], (N, ncp, 3); ``fk``: forward_kinematics(model, q)
    when the caller has it."""
    fk = forward_kinematics(model, q) if fk is None else fk
    cb = model.contact_body.numpy()
    w, x, y, z = np.moveaxis(fk["quat"][:, cb], -1, 0)
    c = model.contact_pos.numpy()
    # rotate c by the body quaternions (vectorized quat_rotate)
    u = np.stack([x, y, z], -1)
    t = 2 * np.cross(u, c)
    p = fk["pos"][:, cb] + c + w[..., None] * t + np.cross(u, t)
    p[..., 1] -= model.contact_radius.numpy()
    return p


_standing: dict[tuple[int, float], tuple[weakref.ref, np.ndarray]] = {}  # (id(model), clearance): (model, pose)


def standing_pose(model: Model, clearance: float = 0.0) -> np.ndarray:
    """Upright pose with the arms down and the CoM above the middle of the feet (a new array).

    The arms hang by 1.5 rad shoulder rotations; the whole body leans about the
    ankles so the CoM is over the centre of the soles; the lowest contact
    point is ``clearance`` [m] above the ground. Needs a character with
    lUpperArm/rUpperArm/lFoot/rFoot bodies (the Bip). Computed once per model object and
    clearance (a bisection of 41 kinematics launches), taking its geometry and masses as fixed.
    """
    key = (id(model), clearance)
    hit = _standing.get(key)
    if hit is None or hit[0]() is not model:
        forget = weakref.ref(model, lambda _: _standing.pop(key, None))
        _standing[key] = hit = (forget, _standing_pose(model, clearance))
    return hit[1].copy()


def _standing_pose(model: Model, clearance: float) -> np.ndarray:
    """standing_pose's bisection."""
    q = model.q_rest.copy()
    qs = model.body_q_start.numpy()

    def put(body, vals):
        i = model.body_index(body)
        q[qs[i] : qs[i] + len(vals)] = vals

    put("lUpperArm", axis_angle_quat([0, 0, 1], -1.5))
    put("rUpperArm", axis_angle_quat([0, 0, 1], 1.5))
    mass = model.body_mass.numpy()
    feet = [model.body_index(b) for b in ("lFoot", "rFoot")]
    sole = np.isin(model.contact_body.numpy(), feet)

    def com_minus_sole(lean):
        qq = q.copy()
        qq[3:7] = axis_angle_quat([1, 0, 0], lean)
        for b in ("lFoot", "rFoot"):
            i = model.body_index(b)
            qq[qs[i]] = -lean
        fk = forward_kinematics(model, qq)
        com = (fk["pos"][0] * mass[:, None]).sum(0) / mass.sum()
        pts = contact_points_world(model, qq, fk)[0][sole]
        return com[2] - 0.5 * (pts[:, 2].min() + pts[:, 2].max()), qq

    lo, hi = -0.3, 0.3
    for _ in range(40):  # bisection on the lean angle
        mid = 0.5 * (lo + hi)
        if com_minus_sole(mid)[0] < 0:
            lo = mid
        else:
            hi = mid
    q = com_minus_sole(0.5 * (lo + hi))[1]
    q[1] += clearance - contact_points_world(model, q)[0][:, 1].min()
    return q
