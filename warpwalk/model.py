"""Model: the static, shared description of a character as flat Warp arrays.

Bodies are in depth-first order of the tree (children in the order their
joints appear in the config), which fixes the qpos/qvel layout (SPEC section 2)
and matches the exported MJCF. Array attribute names equal the kernel argument
names that read them (see ``launch.bind``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from .character import CharacterConfig, JointConfig, ShapeConfig, load_character_config
from .kernels import codes
from .kernels.codes import JointType, ShapeType, by_name
from .kernels.types import ModelArrays, SurfaceElement
from .runtime import DEVICE, make_struct
from .surface import box_voxel_grid, drag_elements, shape_volume

JOINT_TYPES = by_name(JointType)
JOINT_NQ = {t.name.lower(): n for t, n in codes.JOINT_NQ.items()}  # qpos coordinates per joint type name
JOINT_NV = {t.name.lower(): n for t, n in codes.JOINT_NV.items()}  # qvel DOFs per joint type name


@dataclass
class Model:
    """Static character data shared by every candidate.

    Shapes: nb bodies, nv velocity DOFs, nq position coordinates, ncp contact points. The kernel
    arrays and scalars are one ModelArrays struct, ``arrays``, whose fields read as the Model's.
    """

    config: CharacterConfig
    body_names: list[str]
    joint_names: list[str]  # per body: the joint to its parent ("root" for the free joint)
    joint_types: list[str]  # per body
    dof_names: list[str]  # per velocity DOF, e.g. "lHip:1"
    q_rest: np.ndarray  # rest pose (nq,)
    shapes: list[tuple[int, ShapeConfig]]  # (body index, shape), in body order
    nb: int
    nq: int
    nv: int
    ncp: int
    arrays: ModelArrays  # the kernel data (kernels/types.py), also read as attributes: model.body_mass, ...

    def __getattr__(self, name: str):
        """A field of ``arrays`` (see ModelArrays for shapes and units)."""
        if name in ModelArrays.vars:
            return getattr(self.arrays, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        return float(self.body_mass.numpy().sum())

    def body_index(self, name: str) -> int:
        return self.body_names.index(name)


def _dfs_order(cfg: CharacterConfig) -> list[tuple[str, JointConfig | None]]:
    children: dict[str, list[JointConfig]] = {}
    for j in cfg.joint:
        children.setdefault(j.parent, []).append(j)
    order: list[tuple[str, JointConfig | None]] = []

    def visit(body: str, joint: JointConfig | None):
        order.append((body, joint))
        for j in children.get(body, []):
            visit(j.child, j)

    visit(cfg.root, None)
    return order


def box_contact_points(lo, hi, spacing: float) -> list[tuple[float, float, float]]:
    """Corners of an axis-aligned box plus points along every edge no more than ``spacing`` apart.

    Against a plane the deepest point of a box is always a corner, so corners
    detect every penetration; the edge points spread the support force along
    the sole so that a box landing on an edge or resting flat gets a force
    distribution (and centre of pressure) close to the continuous one.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = [np.array([(lo, hi)[(c >> a) & 1][a] for a in range(3)]) for c in range(8)]
    pts = [tuple(c) for c in corners]
    for c in range(8):
        for a in range(3):
            if (c >> a) & 1:
                continue
            p0 = corners[c]
            p1 = corners[c | (1 << a)]
            n = max(1, math.ceil((hi[a] - lo[a]) / spacing - 1e-9))
            for k in range(1, n):
                pts.append(tuple(p0 + (p1 - p0) * k / n))
    return pts


def arr(x, dtype) -> wp.array:
    """Warp array on the simulation device from a list or numpy array (int, vec3i -> int32, else float64)."""
    if isinstance(x, np.ndarray) and x.dtype.names:  # structured: rows of a Warp struct
        return wp.array(x, dtype=dtype, device=DEVICE)
    integer = dtype is int or dtype == wp.vec3i
    return wp.array(np.asarray(x, dtype=np.int32 if integer else np.float64), dtype=dtype, device=DEVICE)


def build_model(cfg: CharacterConfig) -> Model:
    """Build the Model arrays from a validated character config."""
    order = _dfs_order(cfg)
    bodies = {b.name: b for b in cfg.body}
    names = [b for b, _ in order]
    parent, jtype, qs, ds = [], [], [], []
    a_par, a_chi, ax0, ax1 = [], [], [], []
    lo, hi, tmax, dof_names, jnames, jtypes = [], [], [], [], [], []
    nq = nv = 0
    for _, j in order:
        t = "free" if j is None else j.type
        parent.append(-1 if j is None else names.index(j.parent))
        jtype.append(JOINT_TYPES[t])
        qs.append(nq)
        ds.append(nv)
        nq += JOINT_NQ[t]
        nv += JOINT_NV[t]
        jnames.append("root" if j is None else j.name)
        jtypes.append(t)
        zero = (0.0, 0.0, 0.0)
        if j is None:
            a_par.append(zero), a_chi.append(zero), ax0.append(zero), ax1.append(zero)
            lo += [-np.inf] * 6
            hi += [np.inf] * 6
            tmax += [0.0] * 6
            dof_names += [f"root:{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
            continue
        a_par.append(j.pos_in_parent)
        a_chi.append(j.pos_in_child)
        if t == "ball":
            ax0.append(j.swing_axis), ax1.append(j.twist_axis)
        elif t == "hinge":
            ax0.append(j.axis), ax1.append(zero)
        else:
            ax0.append(j.axis_parent), ax1.append(j.axis_child)
        n = JOINT_NV[t]
        lo += list(j.limits[0::2])
        hi += list(j.limits[1::2])
        tmax += [j.torque_limit] * n
        dof_names += [f"{j.name}:{k}" for k in range(n)] if n > 1 else [j.name]

    q_rest = np.zeros(nq)
    q_rest[0:3] = cfg.root_position
    for t, s in zip(jtypes, qs):
        if t == "free":
            q_rest[s + 3] = 1.0
        elif t == "ball":
            q_rest[s] = 1.0

    shapes = [(i, s) for i, b in enumerate(names) for s in bodies[b].shapes]
    cb, cp, cr, cm = [], [], [], []
    for i, s in shapes:
        mu = bodies[names[i]].friction
        if s.type == "sphere":
            prims = [(s.center, s.radius)]
        elif s.type == "capsule":
            prims = [(s.p1, s.radius), (s.p2, s.radius)]
        else:
            prims = [(p, 0.0) for p in box_contact_points(s.corner_min, s.corner_max, cfg.contact.box_edge_spacing)]
        for c, r in prims:
            cb.append(i), cp.append(c), cr.append(r), cm.append(mu)


    liquid = _liquid_arrays(cfg, shapes, len(names))
    c = cfg.contact
    return Model(
        config=cfg,
        body_names=names,
        joint_names=jnames,
        joint_types=jtypes,
        dof_names=dof_names,
        q_rest=q_rest,
        shapes=shapes,
        nb=len(names),
        nq=nq,
        nv=nv,
        ncp=len(cb),
        arrays=make_struct(
            ModelArrays,
            body_parent=arr(parent, int),
            body_jtype=arr(jtype, int),
            body_q_start=arr(qs, int),
            body_qd_start=arr(ds, int),
            body_anchor_parent=arr(a_par, wp.vec3d),
            body_anchor_child=arr(a_chi, wp.vec3d),
            body_axis0=arr(ax0, wp.vec3d),
            body_axis1=arr(ax1, wp.vec3d),
            body_mass=arr([bodies[b].mass for b in names], wp.float64),
            body_inertia=arr([bodies[b].principal_inertia for b in names], wp.vec3d),
            dof_limit_lower=arr(lo, wp.float64),
            dof_limit_upper=arr(hi, wp.float64),
            dof_tau_max=arr(tmax, wp.float64),
            contact_body=arr(cb, int),
            contact_pos=arr(cp, wp.vec3d),
            contact_radius=arr(cr, wp.float64),
            contact_mu=arr(cm, wp.float64),
            body_contact_start=arr(np.searchsorted(cb, np.arange(len(names))), int),
            body_contact_count=arr(np.bincount(cb, minlength=len(names)), int),
            gravity=wp.vec3d(*cfg.gravity),
            timestep=cfg.timestep,
            contact_kn=c.normal_stiffness,
            contact_cn=c.normal_damping,
            contact_kt=c.tangential_stiffness,
            contact_ct=c.tangential_damping,
            contact_slide_load=c.slide_load,
            limit_stiffness=cfg.joint_limits.stiffness,
            limit_damping=cfg.joint_limits.damping,
            capsule_slices=cfg.liquid.capsule_slices,
            **{k: arr(v, t) for k, (v, t) in liquid.items()},
        ),
    )


SHAPE_TYPES = by_name(ShapeType)


def _bound_radius(s: ShapeConfig) -> float:
    if s.type == "sphere":
        return float(np.linalg.norm(s.center)) + s.radius
    if s.type == "capsule":
        return max(np.linalg.norm(s.p1), np.linalg.norm(s.p2)) + s.radius
    lo, hi = np.asarray(s.corner_min), np.asarray(s.corner_max)
    return float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))


ELEMENT_GROUP = 8  # consecutive surface elements (neighbours on their shape) per culling group


def _element_groups(body: np.ndarray, shape: np.ndarray, pos: np.ndarray, half: np.ndarray, nb: int) -> dict:
    """Each body's elements (sorted by body, then shape) cut into groups of at most ELEMENT_GROUP consecutive
    ones of one shape, each with a bounding sphere (centre, reach = radius + largest half-size, body frame [m])
    so the liquid kernel can skip a dry group or treat a wholly wet one without per-element level tests."""
    g_body, g_shape, g_start, g_count, g_centre, g_reach = [], [], [], [], [], []
    for b in range(nb):
        idx = np.flatnonzero(body == b)
        for s in dict.fromkeys(shape[idx]):
            run = idx[shape[idx] == s]
            for k in range(0, len(run), ELEMENT_GROUP):
                e = run[k : k + ELEMENT_GROUP]
                lo, hi = pos[e].min(0), pos[e].max(0)
                c = 0.5 * (lo + hi)
                g_body.append(b), g_shape.append(s), g_start.append(e[0]), g_count.append(len(e)), g_centre.append(c)
                g_reach.append(np.linalg.norm(pos[e] - c, axis=1).max() + half[e].max())
    counts = np.bincount(g_body, minlength=nb)
    return {
        "body_group_start": (np.r_[0, np.cumsum(counts)[:-1]], int),
        "body_group_count": (counts, int),
        "group_elem_start": (g_start, int),
        "group_elem_count": (g_count, int),
        "group_center": (np.asarray(g_centre, float).reshape(-1, 3), wp.vec3d),
        "group_reach": (g_reach, wp.float64),
    }, np.asarray(g_shape, int)


def _reynolds_length(s: ShapeConfig) -> float:
    """Characteristic length for the Reynolds number [m] of a shape's surface elements (the cylinder's
    C_d(Re), kernels/drag.py): a capsule's diameter (its hemispheres), a box's smallest edge."""
    if s.type == "box":
        return float(np.min(np.subtract(s.corner_max, s.corner_min)))
    return 2.0 * s.radius


def _element_records(pos, normal, area, half) -> np.ndarray:
    """SurfaceElement rows (kernels/types.py) of the elements as a numpy structured array."""
    rec = np.zeros(len(area), dtype=SurfaceElement.numpy_dtype())
    rec["line"] = np.hstack([normal, np.cross(pos, normal)])
    rec["pos"], rec["area"], rec["half_size"] = pos, area, half
    return rec


def _liquid_arrays(cfg: CharacterConfig, shapes, nb: int) -> dict:
    """Surface elements (sorted by body), shape table and box voxels, as (values, dtype) pairs."""
    lq = cfg.liquid
    eb, es, ep, en, ea, eh = [], [], [], [], [], []
    sa, sb, sr, st, sv, vg, vv = [], [], [], [], [], [], []
    bound = np.zeros(nb)
    zero = (0.0, 0.0, 0.0)
    for k, (i, s) in enumerate(shapes):
        el = drag_elements(s, lq.element_size)
        eb += [i] * len(el.area)
        es += [k] * len(el.area)
        ep.append(el.pos), en.append(el.normal), ea.append(el.area), eh.append(el.half_size)
        bound[i] = max(bound[i], _bound_radius(s))
        st.append(SHAPE_TYPES[s.type])
        sv.append(shape_volume(s))
        if s.type == "box":
            n = box_voxel_grid(s, lq.voxel_size)
            vg.append(n), vv.append(shape_volume(s) / n.prod())
            sa.append(s.corner_min), sb.append(s.corner_max), sr.append(0.0)
        else:
            vg.append((0, 0, 0)), vv.append(0.0)
            sa.append(s.center if s.type == "sphere" else s.p1)
            sb.append(zero if s.type == "sphere" else s.p2)
            sr.append(s.radius)
    pos, normal, half = np.concatenate(ep), np.concatenate(en), np.concatenate(eh)
    groups, g_shape = _element_groups(np.asarray(eb), np.asarray(es), pos, half, nb)
    reynolds = [_reynolds_length(s) for _, s in shapes]
    return {
        "elements": (_element_records(pos, normal, np.concatenate(ea), half), SurfaceElement),
        **groups,
        "group_length": ([reynolds[k] for k in g_shape], wp.float64),
        "body_bound_radius": (bound, wp.float64),
        "shape_body": ([i for i, _ in shapes], int),
        "body_shape_start": (np.searchsorted([i for i, _ in shapes], np.arange(nb)), int),
        "body_shape_count": (np.bincount([i for i, _ in shapes], minlength=nb), int),
        "shape_type": (st, int),
        "shape_a": (sa, wp.vec3d),
        "shape_b": (sb, wp.vec3d),
        "shape_radius": (sr, wp.float64),
        "shape_volume": (sv, wp.float64),
        "shape_voxel_grid": (vg, wp.vec3i),
        "shape_voxel_volume": (vv, wp.float64),
    }


def load_character(path: str | Path | None = None) -> Model:
    """Load a character TOML (default: the embedded Cartwheel-3D Bip) into a Model."""
    return build_model(load_character_config(path))
