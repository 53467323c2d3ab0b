"""Kernels behind the dynamics and liquid API (no contact; gravity on).

One thread per candidate: forward kinematics, ABA forward dynamics, RNEA
inverse dynamics and the CRBA mass matrix (warpwalk.forward_dynamics, ...).
External forces are whatever data.body_fext holds (zero from the API).
"""

import warp as wp

from .liquid import eval_liquid_forces
from .schedule import schedule_at
from .spatial import f64
from .tree import eval_aba, eval_crba, eval_kinematics, eval_rnea
from .types import DataArrays, LiquidArrays, ModelArrays

wp.set_module_options({"enable_backward": False})


@wp.kernel
def compute_forward_dynamics(
    model: ModelArrays,
    q_in: wp.array2d(dtype=f64),
    qd_in: wp.array2d(dtype=f64),
    tau_in: wp.array2d(dtype=f64),
    data: DataArrays,
    qdd_out: wp.array2d(dtype=f64),
    cid_offset: int,
):
    """qdd = M^-1 (tau - C + J^T f_ext) for each candidate (ABA)."""
    cid = wp.tid() + cid_offset
    eval_kinematics(cid, model, q_in, qd_in, data)
    eval_aba(cid, model, tau_in, data, qdd_out)


@wp.kernel
def compute_inverse_dynamics(
    model: ModelArrays,
    q_in: wp.array2d(dtype=f64),
    qd_in: wp.array2d(dtype=f64),
    qdd_in: wp.array2d(dtype=f64),
    data: DataArrays,
    tau_out: wp.array2d(dtype=f64),
    cid_offset: int,
):
    """tau = M qdd + C - J^T f_ext for each candidate (RNEA)."""
    cid = wp.tid() + cid_offset
    eval_kinematics(cid, model, q_in, qd_in, data)
    eval_rnea(cid, model, qdd_in, data, tau_out)


@wp.kernel
def compute_mass_matrix(
    model: ModelArrays,
    q_in: wp.array2d(dtype=f64),
    qd_in: wp.array2d(dtype=f64),
    data: DataArrays,
    mass_out: wp.array3d(dtype=f64),
    cid_offset: int,
):
    """Joint-space mass matrix M(q) for each candidate (CRBA)."""
    cid = wp.tid() + cid_offset
    eval_kinematics(cid, model, q_in, qd_in, data)
    eval_crba(cid, model, data, mass_out)


@wp.kernel
def compute_body_kinematics(
    model: ModelArrays,
    q_in: wp.array2d(dtype=f64),
    qd_in: wp.array2d(dtype=f64),
    data: DataArrays,
    cid_offset: int,
):
    """World poses and twists of every body (data.body_rot, body_pos, body_twist)."""
    cid = wp.tid() + cid_offset
    eval_kinematics(cid, model, q_in, qd_in, data)


@wp.kernel
def compute_liquid_wrench(
    model: ModelArrays,
    liquid: LiquidArrays,
    q_in: wp.array2d(dtype=f64),
    qd_in: wp.array2d(dtype=f64),
    data: DataArrays,
    cid_offset: int,
):
    """Liquid drag and buoyancy per body (data.body_drag, body_buoyancy; spatial, about o) at t = 0."""
    cid = wp.tid() + cid_offset
    eval_kinematics(cid, model, q_in, qd_in, data)
    row = cid % liquid.knot_time.shape[0]
    liquid_now = schedule_at(f64(0.0), liquid.knot_time, liquid.knot_value, row)
    eval_liquid_forces(cid, model, data, data.body_pos[cid, 0], liquid_now, liquid.drag_model[row], liquid.added_mass[row])
