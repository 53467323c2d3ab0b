"""Host-side containers for the time-varying State, the per-step Data scratch and
joint-space Control of N candidates (kernel structs in kernels/types.py)."""

from __future__ import annotations

import copy

import numpy as np
import warp as wp

from .errors import UserError
from .kernels.types import DataArrays, JointControlArrays, StateArrays
from .model import Model
from .runtime import DEVICE, clone_struct, make_struct, zeros

BALL_PARKED = 1.0e6  # m: every coordinate of a ball before its launch (far from everything)


def as_batch(x, width: int, name: str, rows: int | None = None) -> np.ndarray:
    """float64 (rows, width) copy of ``x`` (a (width,) vector becomes one row); shape errors are UserErrors."""
    a = np.array(x, dtype=np.float64, copy=True)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != width:
        raise UserError(f"{name}: expected shape (N, {width}) or ({width},), got {np.shape(x)}")
    if rows is not None and a.shape[0] not in (1, rows):
        raise UserError(f"{name}: expected 1 or {rows} rows, got {a.shape[0]}")
    return a


class State:
    """Time-varying state of N candidates (Warp arrays; ``.q``/``.qd`` are (N, nq)/(N, nv) float64)."""

    def __init__(self, model: Model, q0: np.ndarray, qd0: np.ndarray | None = None, nballs: int = 1):
        q0 = as_batch(q0, model.nq, "q0")
        n = q0.shape[0]
        qd0 = np.zeros((n, model.nv)) if qd0 is None else as_batch(qd0, model.nv, "qd0", rows=n)
        qd0 = np.broadcast_to(qd0, (n, model.nv))
        self.n = n
        self.arrays = make_struct(
            StateArrays,
            q=wp.array(q0, dtype=wp.float64, device=DEVICE),
            qd=wp.array(np.ascontiguousarray(qd0), dtype=wp.float64, device=DEVICE),
            contact_disp=zeros((n, model.ncp), wp.vec3d),
            contact_slide=zeros((n, model.ncp), wp.float64),
            time=zeros(n, wp.float64),
            failed=zeros(n, wp.int32),
            ball_pos=wp.array(np.full((n, nballs, 3), BALL_PARKED), dtype=wp.vec3d, device=DEVICE),
            ball_vel=zeros((n, nballs), wp.vec3d),
            ball_rot=wp.array(np.tile([0.0, 0.0, 0.0, 1.0], (n, nballs, 1)), dtype=wp.quatd, device=DEVICE),
            ball_omega=zeros((n, nballs), wp.vec3d),
        )

    def copy(self) -> State:
        """A State with its own copies of the arrays."""
        new = copy.copy(self)
        new.arrays = clone_struct(StateArrays, self.arrays)
        return new

    @property
    def q(self) -> np.ndarray:
        return self.arrays.q.numpy()

    @property
    def qd(self) -> np.ndarray:
        return self.arrays.qd.numpy()

    @property
    def failed(self) -> np.ndarray:
        return self.arrays.failed.numpy().astype(bool)

    @property
    def time(self) -> np.ndarray:
        return self.arrays.time.numpy()


def make_data(model: Model, n: int) -> DataArrays:
    """Per-step scratch for n candidates (about 24 kB each for the Bip; see ``warpwalk bench``)."""
    nb, nv, ncp = model.nb, model.nv, model.ncp
    sv, sm = wp.spatial_vectord, wp.spatial_matrixd
    return make_struct(
        DataArrays,
        body_rot=zeros((n, nb), wp.quatd),
        body_pos=zeros((n, nb), wp.vec3d),
        body_anchor=zeros((n, nb), wp.vec3d),
        body_twist=zeros((n, nb), sv),
        body_bias=zeros((n, nb), sv),
        dof_motion=zeros((n, nv), sv),
        body_fext=zeros((n, nb), sv),
        body_art_inertia=zeros((n, nb), sm),
        body_art_bias=zeros((n, nb), sv),
        dof_aba_w=zeros((n, nv), sv),
        dof_aba_y=zeros((n, nv), wp.float64),
        body_acc=zeros((n, nb), sv),
        body_force=zeros((n, nb), sv),
        body_composite=zeros((n, nb), sm),
        contact_normal_force=zeros((n, ncp), wp.float64),
        body_drag=zeros((n, nb), sv),
        body_buoyancy=zeros((n, nb), sv),
        body_added_inertia=zeros((n, nb), sm),
        added_mass_on=zeros(n, wp.int32),
        tau=zeros((n, nv), wp.float64),
        qdd=zeros((n, nv), wp.float64),
    )


def make_joint_control(model: Model, n: int, tau=None, q_target=None, kp=None, kd=None) -> JointControlArrays:
    """Joint-space commands: feed-forward ``tau`` (N|1, nv) and/or a PD hold of ``q_target``
    (N|1, nq) with gains ``kp``, ``kd`` (N|1, nv or scalars). Missing parts are zero."""
    tau = np.zeros((1, model.nv)) if tau is None else as_batch(tau, model.nv, "tau", rows=n)
    if q_target is None:
        q_target, kp, kd = model.q_rest, 0.0, 0.0
    q_target = as_batch(q_target, model.nq, "q_target", rows=n)
    kp = as_batch(np.broadcast_to(np.asarray(kp, float), (model.nv,)) if np.ndim(kp) == 0 else kp, model.nv, "kp", n)
    kd = as_batch(np.broadcast_to(np.asarray(kd, float), (model.nv,)) if np.ndim(kd) == 0 else kd, model.nv, "kd", n)
    if kp.shape[0] != kd.shape[0]:
        raise UserError("kp and kd: need the same number of rows")
    if not (np.isfinite(q_target).all() and np.isfinite(kp).all() and np.isfinite(kd).all()):
        raise UserError("q_target, kp, kd: must be finite")

    def arr(a):
        return wp.array(a, dtype=wp.float64, device=DEVICE)

    return make_struct(JointControlArrays, ctrl_tau=arr(tau), ctrl_q_target=arr(q_target), ctrl_kp=arr(kp), ctrl_kd=arr(kd))
