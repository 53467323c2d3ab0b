"""Buoyancy and added mass of the shapes (SPEC 5, 5b): immersed volumes and their centroids.

- Buoyancy, per shape: F = rho g V_immersed upward at the centre of buoyancy.
  Sphere: exact spherical cap. Capsule: the cylinder and the two hemispheres
  cut into slabs along the axis; each slab's immersed volume is exact for a
  cylinder slab at any tilt (closed-form integral of the circular-segment
  area), its centroid is taken in the slab's mid-plane. Box: voxel centres
  below the level, as in the seed paper, counted per column of the grid.
  Fully dry or fully wet shapes (and capsule slabs) take a closed-form
  shortcut.
- Added mass (when the liquid's row asks for it): per shape, the liquid it must accelerate,
  scaled by its immersed fraction f = V_immersed / V, as a translational inertia
  at the centre of buoyancy (shape_added_inertia), added to the body's spatial
  inertia in ABA (tree.eval_aba), so it acts implicitly. Sphere (and box, as the
  sphere of its volume): 1/2 rho V_immersed along every axis; capsule: rho pi r^2 L f
  across its axis, nothing along it, plus the 1/2 rho (4/3 pi r^3) f of its two caps
  on every axis, and the strip-theory rotational part rho pi r^2 f L_w^2 / 12 across
  the axis (wet length L_w = f L). The added mass's rate of change with immersion
  is left out.
"""

import warp as wp

from .codes import SHAPE_CAPSULE, SHAPE_SPHERE
from .spatial import HALF, ONE, PI, ZERO, f64, mat33, spatial_matrix_from_blocks, spmat, vec3
from .types import DataArrays, ModelArrays

wp.set_module_options({"enable_backward": False})


@wp.func
def sphere_cap_volume(radius: f64, depth: f64) -> f64:
    """Volume [m^3] of the cap of height ``depth`` in [0, 2r] of a sphere: pi d^2 (3r - d) / 3."""
    return PI * depth * depth * (f64(3.0) * radius - depth) / f64(3.0)


@wp.func
def sphere_cap_centroid_drop(radius: f64, depth: f64) -> f64:
    """Distance [m] of a cap's centroid below the sphere centre: 3 (2r - d)^2 / (4 (3r - d))."""
    e = f64(2.0) * radius - depth
    return f64(3.0) * e * e / (f64(4.0) * (f64(3.0) * radius - depth))


@wp.func
def segment_area_integral(rho: f64, delta: f64) -> f64:
    """G(delta) = integral of the disk-segment area A(d) for d from -rho to delta.

    A(d) = rho^2 acos(-d/rho) + d sqrt(rho^2 - d^2) is the area of the part of a
    disk of radius rho at in-plane distance < d from the centre line, so
    G = rho^2 (d acos(-d/rho) + sqrt(rho^2 - d^2)) - (rho^2 - d^2)^(3/2) / 3.
    """
    if delta <= -rho:
        return ZERO
    if delta >= rho:
        return PI * rho * rho * delta
    w = wp.sqrt(rho * rho - delta * delta)
    return rho * rho * (delta * wp.acos(-delta / rho) + w) - w * w * w / f64(3.0)


@wp.func
def slab_immersion(center: vec3, axis: vec3, rho: f64, thickness: f64, level: f64) -> wp.vec2d:
    """Immersed volume [m^3] of a cylinder slab (radius rho, length ``thickness`` along the unit
    ``axis``, centred at ``center``) below ``level``, and the in-plane centroid offset [m] of the
    immersed part of its mid-plane disk along the disk's upward direction.

    With s = sqrt(1 - a_y^2) and heights along the slab y(t) = y_c + a_y t, the
    immersed disk area is A(rho, (level - y(t)) / s); integrated over t it is
    (s / |a_y|) (G(d_hi) - G(d_lo)), exact at any tilt.
    """
    ay = wp.abs(axis[1])
    s = wp.sqrt(wp.max(ZERO, ONE - ay * ay))
    dy = level - center[1]
    vol = ZERO
    if ay * thickness <= f64(1.0e-9) * (rho + thickness):
        # axis horizontal: constant segment along the slab
        d = wp.clamp(dy / wp.max(s, f64(1.0e-300)), -rho, rho)
        vol = thickness * (rho * rho * wp.acos(-d / rho) + d * wp.sqrt(rho * rho - d * d))
    elif s <= f64(1.0e-9):
        # axis vertical: horizontal disks, the slab is wet up to the level
        vol = PI * rho * rho * wp.clamp(dy + HALF * thickness, ZERO, thickness)
    else:
        d_hi = (dy + HALF * ay * thickness) / s
        d_lo = (dy - HALF * ay * thickness) / s
        vol = (s / ay) * (segment_area_integral(rho, d_hi) - segment_area_integral(rho, d_lo))
    # centroid of the wet part of the mid-plane disk (segment d < delta): -(2/3)(rho^2-delta^2)^(3/2)/A
    off = ZERO
    if s > f64(1.0e-9):
        d = wp.clamp(dy / s, -rho, rho)
        area = rho * rho * wp.acos(-d / rho) + d * wp.sqrt(rho * rho - d * d)
        if area > f64(1.0e-300):
            w = wp.sqrt(rho * rho - d * d)
            off = -f64(2.0) / f64(3.0) * w * w * w / area
    return wp.vec2d(vol, off)


@wp.func
def capsule_buoyancy_moments(p1: vec3, p2: vec3, radius: f64, level: f64, slices: int) -> wp.vec4d:
    """Immersed volume V [m^3] of a capsule (world segment p1-p2, radius) and V times its centre
    of buoyancy [m^4], as (V, V c_x, V c_y, V c_z). The cylinder is ``slices`` slabs; each
    hemisphere ``slices`` / 2 slabs (midpoint radius)."""
    seg = p2 - p1
    length = wp.length(seg)
    axis = seg / length
    up = vec3(ZERO, ONE, ZERO)
    e = up - axis[1] * axis  # upward direction within a slab's disk (unnormalized)
    el = wp.length(e)
    if el > f64(1.0e-12):
        e = e / el
    moments = wp.vec4d(ZERO, ZERO, ZERO, ZERO)
    ncap = wp.max(1, slices // 2)
    total = slices + 2 * ncap
    for k in range(total):
        t = ZERO
        thick = ZERO
        rho = radius
        if k < slices:
            thick = length / f64(slices)
            t = (f64(k) + HALF) * thick
        else:
            j = k - slices
            cap = j // ncap  # 0: beyond p2, 1: before p1
            jj = j - cap * ncap
            thick = radius / f64(ncap)
            x = (f64(jj) + HALF) * thick  # distance from the hemisphere's base
            rho = wp.sqrt(radius * radius - x * x)
            t = length + x
            if cap == 1:
                t = -x
        c = p1 + t * axis
        reach = HALF * thick * wp.abs(axis[1]) + rho * el  # the slab's vertical half-extent
        if c[1] + reach <= level:  # wholly immersed: the closed form of slab_immersion there
            vol = PI * rho * rho * thick
            moments = moments + wp.vec4d(vol, vol * c[0], vol * c[1], vol * c[2])
        elif c[1] - reach < level:
            vo = slab_immersion(c, axis, rho, thick, level)
            cc = c + vo[1] * e
            moments = moments + wp.vec4d(vo[0], vo[0] * cc[0], vo[0] * cc[1], vo[0] * cc[2])
    return moments


@wp.func
def box_voxels_below(lo: vec3, hi: vec3, grid: wp.vec3i, up: vec3, depth: f64):
    """Number of voxel centres of a box's grid (corners lo, hi, body frame) with height up.p < depth
    [m] (``up``: the world vertical in the body frame), and the sum of those centres [m].

    Along a column of the grid the heights form an arithmetic sequence, so each column's
    count and sum are closed forms: the same voxels as testing every centre, at the cost
    of one test per column.
    """
    spacing = vec3((hi[0] - lo[0]) / f64(grid[0]), (hi[1] - lo[1]) / f64(grid[1]), (hi[2] - lo[2]) / f64(grid[2]))
    # columns along the axis k with the most voxels
    k = 0
    if grid[1] > grid[k]:
        k = 1
    if grid[2] > grid[k]:
        k = 2
    a = (k + 1) % 3
    b = (k + 2) % 3
    nk = grid[k]
    step = up[k] * spacing[k]  # height change from one voxel to the next along the column
    count = int(0)
    total = vec3(ZERO, ZERO, ZERO)
    for ia in range(grid[a]):
        for ib in range(grid[b]):
            p0 = lo + HALF * spacing
            p0[a] = p0[a] + f64(ia) * spacing[a]
            p0[b] = p0[b] + f64(ib) * spacing[b]
            room = depth - wp.dot(up, p0)  # the column's voxel j is below iff j * step < room
            first = int(0)
            last = nk  # voxels first..last-1
            if step > ZERO:
                last = int(wp.ceil(wp.clamp(room / step, ZERO, f64(nk))))
            elif step < ZERO:
                first = int(wp.floor(wp.clamp(room / step, f64(-1.0), f64(nk)))) + 1
            elif room <= ZERO:
                last = 0
            c = wp.max(last - first, 0)
            if c > 0:
                count = count + c
                total = total + f64(c) * p0
                total[k] = total[k] + spacing[k] * (f64(c) * f64(first) + f64(c * (c - 1)) * HALF)
    return count, total


@wp.func
def shape_buoyancy_moments(cid: int, model: ModelArrays, data: DataArrays, s: int, level: f64) -> wp.vec4d:
    """(V, V c) of shape ``s`` of candidate ``cid`` below ``level`` (see capsule_buoyancy_moments)."""
    b = model.shape_body[s]
    rot = data.body_rot[cid, b]
    pos = data.body_pos[cid, b]
    r = model.shape_radius[s]
    st = model.shape_type[s]
    if st == SHAPE_SPHERE:
        c = pos + wp.quat_rotate(rot, model.shape_a[s])
        depth = wp.clamp(level - (c[1] - r), ZERO, f64(2.0) * r)
        v = sphere_cap_volume(r, depth)
        cy = c[1] - sphere_cap_centroid_drop(r, depth)
        return wp.vec4d(v, v * c[0], v * cy, v * c[2])
    if st == SHAPE_CAPSULE:
        p1 = pos + wp.quat_rotate(rot, model.shape_a[s])
        p2 = pos + wp.quat_rotate(rot, model.shape_b[s])
        if wp.max(p1[1], p2[1]) + r <= level:
            v = model.shape_volume[s]
            c = HALF * (p1 + p2)
            return wp.vec4d(v, v * c[0], v * c[1], v * c[2])
        if wp.min(p1[1], p2[1]) - r >= level:
            return wp.vec4d(ZERO, ZERO, ZERO, ZERO)
        return capsule_buoyancy_moments(p1, p2, r, level, model.capsule_slices)
    # box: voxel centres below the level
    lo = model.shape_a[s]
    hi = model.shape_b[s]
    c = pos + wp.quat_rotate(rot, HALF * (lo + hi))
    ext = HALF * (hi - lo)
    rm = wp.quat_to_matrix(rot)
    half_height = wp.abs(rm[1, 0]) * ext[0] + wp.abs(rm[1, 1]) * ext[1] + wp.abs(rm[1, 2]) * ext[2]
    if c[1] + half_height <= level:
        v = model.shape_volume[s]
        return wp.vec4d(v, v * c[0], v * c[1], v * c[2])
    if c[1] - half_height >= level:
        return wp.vec4d(ZERO, ZERO, ZERO, ZERO)
    up = wp.quat_rotate_inv(rot, vec3(ZERO, ONE, ZERO))
    count, total = box_voxels_below(lo, hi, model.shape_voxel_grid[s], up, level - pos[1])
    if count == 0:
        return wp.vec4d(ZERO, ZERO, ZERO, ZERO)
    v = model.shape_voxel_volume[s] * f64(count)
    c = pos + wp.quat_rotate(rot, total / f64(count))
    return wp.vec4d(v, v * c[0], v * c[1], v * c[2])


@wp.func
def translational_inertia(mass: mat33, rotational: mat33, point: vec3) -> spmat:
    """Spatial inertia about o [kg, kg m, kg m^2] of a translational inertia ``mass`` (3x3, world axes [kg])
    and a rotational one (about ``point``, world axes [kg m^2]) at ``point`` (relative to o [m]):
    [[J - [c]x M [c]x, [c]x M], [-M [c]x, M]]."""
    cx = wp.skew(point)
    cm = cx * mass
    return spatial_matrix_from_blocks(rotational - cm * cx, cm, -mass * cx, mass)


@wp.func
def shape_added_inertia(
    cid: int, model: ModelArrays, data: DataArrays, s: int, immersed: f64, point: vec3, density: f64
) -> spmat:  # fmt: skip
    """Added-mass spatial inertia about o of shape ``s`` (buoyancy.py's docstring) with ``immersed`` volume [m^3]
    below the surface and centre of buoyancy ``point`` (relative to o [m])."""
    eye = wp.identity(n=3, dtype=f64)
    if model.shape_type[s] != SHAPE_CAPSULE:
        return translational_inertia((HALF * density * immersed) * eye, mat33(), point)
    r = model.shape_radius[s]
    frac = immersed / model.shape_volume[s]
    seg = wp.quat_rotate(data.body_rot[cid, model.shape_body[s]], model.shape_b[s] - model.shape_a[s])
    length = wp.length(seg)
    axis = seg / length
    across = eye - wp.outer(axis, axis)
    m_across = density * PI * r * r * length * frac
    m_caps = HALF * density * f64(4.0) / f64(3.0) * PI * r * r * r * frac
    wet = frac * length
    return translational_inertia(m_caps * eye + m_across * across, (m_across * wet * wet / f64(12.0)) * across, point)
