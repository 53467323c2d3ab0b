"""Surface elements and volume voxels of the collision shapes, for the liquid model (SPEC section 5).

Each shape's surface is split into patches (body frame): centroid, outward
unit normal, exact patch area, and a half-size (half the patch's larger
edge) used to find the immersed fraction of a patch that the liquid surface
crosses. Patches follow the shape exactly, so their areas sum to the shape's
exact surface area at any resolution:

- sphere: latitude-longitude patches (areas r^2 dphi (cos t0 - cos t1); the drag integrates a sphere
  ring by ring instead, drag_elements);
- capsule: cylinder rings x sectors, plus latitude-longitude hemispheres (the drag sums the
  hemispheres' patches, drag_elements, and integrates the cylinder ring by ring);
- box: each face split into a grid.

Boxes also get voxel centres (buoyancy of boxes counts the voxels whose
centre is below the surface, as the seed paper does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .character import ShapeConfig


@dataclass
class Elements:
    """Surface patches of one or more shapes, body frame."""

    pos: np.ndarray  # centroid [m] (n, 3)
    normal: np.ndarray  # outward unit normal (n, 3)
    area: np.ndarray  # [m^2] (n,)
    half_size: np.ndarray  # half of the larger patch edge [m] (n,)


def _frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``axis`` to a right-handed orthonormal frame."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def _cap_patches(center, axis, r, theta0, theta1, size):
    """Latitude-longitude patches of the sphere zone between polar angles theta0 < theta1
    (measured from ``axis``) of a sphere of radius r."""
    u, w = _frame(axis)
    n_lat = max(1, math.ceil(r * (theta1 - theta0) / size))
    t = np.linspace(theta0, theta1, n_lat + 1)
    pos, nrm, area, half = [], [], [], []
    for t0, t1 in zip(t[:-1], t[1:]):
        ring = 2 * math.pi * r * math.sin(0.5 * (t0 + t1))
        n_lon = max(3, math.ceil(ring / size))
        dphi = 2 * math.pi / n_lon
        # centroid of a zone patch: mean direction over the patch, on the sphere
        tc = 0.5 * (t0 + t1)
        a = r * r * dphi * (math.cos(t0) - math.cos(t1))
        edge = max(r * (t1 - t0), r * math.sin(tc) * dphi)
        for k in range(n_lon):
            phi = (k + 0.5) * dphi
            d = math.cos(tc) * axis + math.sin(tc) * (math.cos(phi) * u + math.sin(phi) * w)
            pos.append(center + r * d), nrm.append(d), area.append(a), half.append(0.5 * edge)
    return pos, nrm, area, half


def _capsule_parts(shape: ShapeConfig, size: float) -> list:
    """A capsule's patches: its cylinder (rings x sectors), then the hemispheres at p2 and p1."""
    p1, p2, r = np.asarray(shape.p1), np.asarray(shape.p2), shape.radius
    length = float(np.linalg.norm(p2 - p1))
    axis = (p2 - p1) / length
    u, w = _frame(axis)
    n_len = max(1, math.ceil(length / size))
    n_around = max(3, math.ceil(2 * math.pi * r / size))
    dphi = 2 * math.pi / n_around
    pos, nrm, area, half = [], [], [], []
    for i in range(n_len):
        c = p1 + (i + 0.5) / n_len * (p2 - p1)
        for k in range(n_around):
            phi = (k + 0.5) * dphi
            d = math.cos(phi) * u + math.sin(phi) * w
            pos.append(c + r * d), nrm.append(d), area.append(r * dphi * length / n_len)
            half.append(0.5 * max(length / n_len, r * dphi))
    return [
        (pos, nrm, area, half),
        _cap_patches(p2, axis, r, 0.0, 0.5 * math.pi, size),
        _cap_patches(p1, -axis, r, 0.0, 0.5 * math.pi, size),
    ]


def _shape_parts(shape: ShapeConfig, size: float) -> list:
    if shape.type == "sphere":
        return [_cap_patches(np.asarray(shape.center), np.array([0.0, 1.0, 0.0]), shape.radius, 0.0, math.pi, size)]
    if shape.type == "capsule":
        return _capsule_parts(shape, size)
    lo, hi = np.asarray(shape.corner_min), np.asarray(shape.corner_max)
    pos, nrm, area, half = [], [], [], []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        nb = max(1, math.ceil((hi[b] - lo[b]) / size))
        nc = max(1, math.ceil((hi[c] - lo[c]) / size))
        db, dc = (hi[b] - lo[b]) / nb, (hi[c] - lo[c]) / nc
        for side, coord in ((-1.0, lo[a]), (1.0, hi[a])):
            for i in range(nb):
                for j in range(nc):
                    p = np.empty(3)
                    p[a], p[b], p[c] = coord, lo[b] + (i + 0.5) * db, lo[c] + (j + 0.5) * dc
                    n = np.zeros(3)
                    n[a] = side
                    pos.append(p), nrm.append(n), area.append(db * dc), half.append(0.5 * max(db, dc))
    return [(pos, nrm, area, half)]


def _elements(parts: list) -> Elements:
    cat = [np.concatenate([np.asarray(p[k], float).reshape(-1, 3 if k < 2 else 1) for p in parts]) for k in range(4)]
    return Elements(pos=cat[0], normal=cat[1], area=cat[2][:, 0], half_size=cat[3][:, 0])


def shape_elements(shape: ShapeConfig, size: float) -> Elements:
    """Surface patches of one shape with edges of about ``size`` [m] or less (a capsule's cylinder first)."""
    return _elements(_shape_parts(shape, size))


def drag_elements(shape: ShapeConfig, size: float) -> Elements:
    """The patches whose drag is summed element by element (kernels/drag.py): all of a box's, a capsule's
    hemispheres (its cylinder is integrated ring by ring: kernels/cylinder_drag.py), none of a sphere's
    (kernels/sphere_drag.py)."""
    if shape.type == "sphere":
        return _elements([((), (), (), ())])
    parts = _shape_parts(shape, size)
    return _elements(parts[1:] if shape.type == "capsule" else parts)


def box_voxel_grid(shape: ShapeConfig, size: float) -> np.ndarray:
    """Voxels per axis of the grid of edge <= ``size`` [m] filling a box, (3,) int."""
    lo, hi = np.asarray(shape.corner_min), np.asarray(shape.corner_max)
    return np.maximum(1, np.ceil((hi - lo) / size - 1e-9)).astype(int)


def box_voxels(shape: ShapeConfig, size: float) -> tuple[np.ndarray, float]:
    """Centres of a grid of voxels of edge <= ``size`` [m] filling a box (body frame), and one voxel's volume."""
    lo, hi = np.asarray(shape.corner_min), np.asarray(shape.corner_max)
    n = box_voxel_grid(shape, size)
    axes = [lo[a] + (np.arange(n[a]) + 0.5) * (hi[a] - lo[a]) / n[a] for a in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return centres, float(np.prod((hi - lo) / n))


def shape_volume(shape: ShapeConfig) -> float:
    """Exact volume of a shape [m^3]."""
    if shape.type == "sphere":
        return 4.0 / 3.0 * math.pi * shape.radius**3
    if shape.type == "capsule":
        length = float(np.linalg.norm(np.subtract(shape.p2, shape.p1)))
        return math.pi * shape.radius**2 * length + 4.0 / 3.0 * math.pi * shape.radius**3
    return float(np.prod(np.subtract(shape.corner_max, shape.corner_min)))


def shape_area(shape: ShapeConfig) -> float:
    """Exact surface area of a shape [m^2]."""
    if shape.type == "sphere":
        return 4.0 * math.pi * shape.radius**2
    if shape.type == "capsule":
        length = float(np.linalg.norm(np.subtract(shape.p2, shape.p1)))
        return 2.0 * math.pi * shape.radius * length + 4.0 * math.pi * shape.radius**2
    e = np.subtract(shape.corner_max, shape.corner_min)
    return float(2 * (e[0] * e[1] + e[1] * e[2] + e[0] * e[2]))
