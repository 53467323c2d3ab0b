"""Kernels that expose single controller stages for unit tests (one thread per test case)."""

import warp as wp

from .spatial import f64, quat, vec3
from .types import ModelArrays
from .walk import leg_ik

wp.set_module_options({"enable_backward": False})


@wp.kernel
def probe_leg_ik(
    model: ModelArrays,
    thigh: int,
    shank: int,
    foot: int,
    hip: wp.array(dtype=vec3),
    target: wp.array(dtype=vec3),
    normal: wp.array(dtype=vec3),
    rot_out: wp.array(dtype=quat),
    angle_out: wp.array(dtype=f64),
):
    """leg_ik for each (hip, target, normal) triple: world thigh orientation and knee angle."""
    i = wp.tid()
    r, a = leg_ik(model, thigh, shank, foot, hip[i], target[i], normal[i])
    rot_out[i] = r
    angle_out[i] = a
