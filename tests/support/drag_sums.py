"""One shape's drag sums in a test kernel: a capsule's cylinder (kernels/cylinder_drag.py) or a sphere
(kernels/sphere_drag.py), turned into the wrench of max(0, n.v) v dA by drag_sums_wrench."""

from __future__ import annotations

import numpy as np
import warp as wp

from warpwalk.kernels.codes import SHAPE_CAPSULE
from warpwalk.kernels.cylinder_drag import cylinder_drag_sums
from warpwalk.kernels.drag import drag_sums_wrench
from warpwalk.kernels.spatial import f64, spvec, vec3
from warpwalk.kernels.sphere_drag import sphere_drag_sums

wp.set_module_options({"enable_backward": False})


@wp.kernel
def _shape_kernel(
    shape_type: int,
    ends: wp.array2d(dtype=vec3),
    radius: f64,
    motion: wp.array2d(dtype=vec3),
    depth: wp.array(dtype=f64),
    drag_model: int,
    re_scale: f64,
    out: wp.array(dtype=spvec),
):
    i = wp.tid()
    vc = motion[i, 0]
    omega = motion[i, 1]
    up = motion[i, 2]
    if shape_type == SHAPE_CAPSULE:
        sums = cylinder_drag_sums(ends[i, 0], ends[i, 1], radius, vc, omega, up, depth[i], drag_model, re_scale)
    else:
        sums = sphere_drag_sums(ends[i, 0], radius, vc, omega, up, depth[i], drag_model, re_scale)
    out[i] = drag_sums_wrench(sums, vc, omega)


def shape_wrench(shape_type, p1, p2, radius, vc, omega, up, depth, drag_model=0, re_scale=0.0):
    """(torque about the body origin, force) of the ring integrals of the capsule p1-p2's cylinder
    (``shape_type`` SHAPE_CAPSULE) or of the sphere at p1 (SHAPE_SPHERE; p2 unused) for rows of motions
    vc, omega (n, 3) each (broadcast), the world's up and ``depth`` in the body frame."""
    vc = np.atleast_2d(vc)
    n = len(vc)
    ends = np.stack([np.broadcast_to(p1, (n, 3)), np.broadcast_to(p2, (n, 3))], axis=1)
    motion = np.stack([vc, np.broadcast_to(omega, (n, 3)), np.broadcast_to(up, (n, 3))], axis=1)
    out = wp.zeros(n, dtype=spvec, device="cpu")
    wp.launch(_shape_kernel, n, [int(shape_type), wp.array(ends, dtype=vec3, device="cpu"), radius,
                                 wp.array(motion, dtype=vec3, device="cpu"),
                                 wp.array(np.broadcast_to(depth, (n,)).astype(float), dtype=f64, device="cpu"),
                                 drag_model, re_scale, out], device="cpu")  # fmt: skip
    w = out.numpy()
    return w[:, :3], w[:, 3:]
