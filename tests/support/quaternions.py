"""Quaternion helpers of the tests, (w, x, y, z) as in warpwalk."""

import numpy as np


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


def rotate(quat, p):
    """Rotate p (..., 3) by unit quaternions (w, x, y, z) (..., 4)."""
    w, u = quat[..., :1], quat[..., 1:]
    t = 2 * np.cross(u, p)
    return p + w * t + np.cross(u, t)
