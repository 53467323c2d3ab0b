"""Liquid drag per surface element (SPEC 5, 5b), the C_d(Re) correlations, and the drag sums.

Per surface element below the level: v = v_o + omega x r at the element centroid,
A_n = A max(0, n . v/|v|), F = -1/2 rho |v|^2 A_n C_d mu v/|v| = -1/2 rho C_d mu A max(0, n . v) v,
applied at the centroid. An element that the surface crosses contributes the immersed
fraction of its vertical extent (linear in the level), so the force changes continuously
with the level. Each body sums its elements in its own frame, where they are constants
(element_drag_sums), skipping element groups above the level; a capsule's cylinder
(cylinder_drag.py) and a sphere (sphere_drag.py) are integrated ring by ring instead into the same
sums (dragsums), which drag_sums_wrench turns into the force and its moment.

Reynolds-number drag (DRAG_REYNOLDS): C_d(Re) of the shape's correlation (F. M. White, Viscous
Fluid Flow: sphere_drag_coefficient, cylinder_drag_coefficient; 0 < Re <= 2e5) with
Re = rho |v| D / eta from the local speed |v| and the shape's characteristic length D.
"""

import warp as wp

from .codes import CORRELATION_CYLINDER, CORRELATION_SPHERE, DRAG_REYNOLDS
from .spatial import HALF, ONE, PI, ZERO, f64, point_velocity, spatial_vector, spvec, vec3
from .types import DataArrays, ModelArrays

wp.set_module_options({"enable_backward": False})

REYNOLDS_MIN = wp.constant(f64(1.0e-9))  # floor of Re (a still liquid element, or density 0)
REYNOLDS_MAX = wp.constant(f64(2.0e5))  # top of White's correlations, below the drag crisis
EULER_GAMMA = wp.constant(f64(0.5772156649015329))
INVISCID_REYNOLDS_SCALE = wp.constant(f64(1.0e300))  # rho / eta of an inviscid liquid [s/m^2]
SEED_WATER_DENSITY = wp.constant(f64(1000.0))  # [kg/m^3], the seed's water (viscosity ratio 1, C_d 1)
DRAG_FACTOR_SPEED = wp.constant(f64(0.5))  # reference speed of liquid_drag_factor [m/s]
DRAG_FACTOR_LENGTH = wp.constant(f64(0.1))  # reference diameter of liquid_drag_factor [m] (the Bip's leg capsules)


@wp.func
def sphere_drag_coefficient(re: f64) -> f64:
    """White's sphere correlation (Viscous Fluid Flow, ch. 3): C_d = 24/Re + 6/(1 + sqrt(Re)) + 0.4,
    0 <= Re <= 2e5; its 24/Re is the Stokes limit."""
    return f64(24.0) / re + f64(6.0) / (ONE + wp.sqrt(re)) + f64(0.4)


@wp.func
def cylinder_drag_coefficient(re: f64) -> f64:
    """Circular cylinder across the flow: White's C_d = 1 + 10 / Re^(2/3) for 1 <= Re <= 2e5 (Viscous
    Fluid Flow, ch. 3), Lamb's Oseen solution C_d = 8 pi / (Re (0.5 - gamma_E - ln(Re / 8))) below Re = 1."""
    if re < ONE:
        return f64(8.0) * PI / (re * (HALF - EULER_GAMMA - wp.log(re / f64(8.0))))
    c = wp.cbrt(re)
    return ONE + f64(10.0) / (c * c)


@wp.func
def drag_coefficient(correlation: int, re: f64) -> f64:
    """C_d(Re) of a shape's correlation (CORRELATION_SPHERE or CORRELATION_CYLINDER), Re clamped to
    [REYNOLDS_MIN, REYNOLDS_MAX]."""
    r = wp.clamp(re, REYNOLDS_MIN, REYNOLDS_MAX)
    if correlation == CORRELATION_SPHERE:
        return sphere_drag_coefficient(r)
    return cylinder_drag_coefficient(r)


@wp.func
def reynolds_scale(density: f64, viscosity: f64) -> f64:
    """rho / eta [s/m^2], so that Re = rho |v| D / eta = scale |v| D; an inviscid liquid (eta <= 0) gets
    a scale that puts every Re at the top of the correlations."""
    if viscosity > ZERO:
        return density / viscosity
    return INVISCID_REYNOLDS_SCALE


@wp.func
def liquid_drag_factor(liquid: wp.vec4d, drag_model: int) -> f64:
    """Drag of ``liquid`` = (level, density, viscosity, C_d) on a cylinder across the flow, relative to the
    seed's water: rho C_d mu / 1000 kg/m^3 with the seed's model (water 1); with Reynolds drag
    rho C_d C_d(Re) / 1000 kg/m^3, C_d(Re) the cylinder's at DRAG_FACTOR_SPEED and DRAG_FACTOR_LENGTH
    (water 1.007)."""
    if drag_model == DRAG_REYNOLDS:
        re = reynolds_scale(liquid[1], liquid[2]) * DRAG_FACTOR_SPEED * DRAG_FACTOR_LENGTH
        return liquid[1] * liquid[3] * drag_coefficient(CORRELATION_CYLINDER, re) / SEED_WATER_DENSITY
    return liquid[1] * liquid[2] * liquid[3] / SEED_WATER_DENSITY


@wp.func
def immersed_fraction(height: f64, half_extent: f64, level: f64) -> f64:
    """Immersed fraction of a patch centred at ``height`` spanning +-half_extent vertically [m]."""
    if half_extent <= f64(1.0e-12):
        if height < level:
            return ONE
        return ZERO
    return wp.clamp((level - height) / (f64(2.0) * half_extent) + HALF, ZERO, ONE)


@wp.func
def element_immersion(height: f64, half_size: f64, normal_y: f64, level: f64) -> f64:
    """Immersed fraction of an element at ``height`` [m] with half-size [m] and world normal y-component
    ``normal_y``: its vertical half-extent is half_size sqrt(1 - normal_y^2) (see immersed_fraction)."""
    if height - half_size >= level:
        return ZERO
    if height + half_size <= level:
        return ONE
    return immersed_fraction(height, half_size * wp.sqrt(wp.max(ZERO, ONE - normal_y * normal_y)), level)


dragsums = wp.types.vector(length=10, dtype=wp.float64)  # sum a, sum a r (xyz), sum a r r^T (xx yy zz xy xz yz)


@wp.func
def element_drag_sums(
    model: ModelArrays, i: int, vc: vec3, omega: vec3, up: vec3, depth: f64, drag_model: int, re_scale: f64
) -> dragsums:
    """Sums over body ``i``'s immersed surface elements of a = A frac max(0, n.v), a r and a r r^T (body frame,
    r about the body origin; v = vc + omega x r, ``up`` the world's up in the body frame, ``depth`` the level
    above the body origin [m]) [m^3/s, m^4/s, m^5/s]. With DRAG_REYNOLDS each element's a also carries
    C_d(Re), Re = re_scale |v| D (see reynolds_scale) with the speed |v| of its group's centre (the groups:
    at most 8 neighbouring elements of one shape, a few cm across; one C_d per group instead of per element
    costs 8x fewer square and cube roots).

    With n.v = n.v_c + omega.(r x n) per element only a few multiply-adds. Element groups wholly above the
    level are skipped, wholly below it need no immersed fraction.
    """
    vw = spatial_vector(vc, omega)  # n.v = (n, r x n) . (v_c, omega)
    s0 = ZERO
    s1x = ZERO
    s1y = ZERO
    s1z = ZERO
    sxx = ZERO
    syy = ZERO
    szz = ZERO
    sxy = ZERO
    sxz = ZERO
    syz = ZERO
    g = model.body_group_start[i]
    g_end = g + model.body_group_count[i]
    while g < g_end:
        hg = wp.dot(up, model.group_center[g])
        reach = model.group_reach[g]
        if hg - reach < depth:
            wet = hg + reach <= depth
            e = model.group_elem_start[g]
            e_end = e + model.group_elem_count[g]
            group_cd = -ONE  # the group's C_d(Re), once one of its elements faces the flow
            while e < e_end:
                el = model.elements[e]
                vn = wp.dot(el.line, vw)
                if vn > ZERO:
                    r = el.pos
                    a = el.area * vn
                    if drag_model == DRAG_REYNOLDS:
                        if group_cd < ZERO:
                            speed = wp.length(vc + wp.cross(omega, model.group_center[g]))
                            group_cd = drag_coefficient(CORRELATION_CYLINDER, re_scale * model.group_length[g] * speed)
                        a = a * group_cd
                    if not wet:
                        a = a * element_immersion(wp.dot(up, r), el.half_size, wp.dot(up, wp.spatial_top(el.line)), depth)
                    tx = a * r[0]
                    ty = a * r[1]
                    tz = a * r[2]
                    s0 = s0 + a
                    s1x = s1x + tx
                    s1y = s1y + ty
                    s1z = s1z + tz
                    sxx = sxx + tx * r[0]
                    syy = syy + ty * r[1]
                    szz = szz + tz * r[2]
                    sxy = sxy + tx * r[1]
                    sxz = sxz + tx * r[2]
                    syz = syz + ty * r[2]
                e += 1
        g += 1
    return dragsums(s0, s1x, s1y, s1z, sxx, syy, szz, sxy, sxz, syz)


@wp.func
def drag_sums_wrench(sums: dragsums, vc: vec3, omega: vec3) -> spvec:
    """(T, F) = (S1 x v_c + (tr(S2) 1 - S2) omega, S0 v_c + omega x S1) of the sums (S0, S1, S2) of a, a r,
    a r r^T (see element_drag_sums): the integral of a v and its moment about the body origin, body frame."""
    s1 = vec3(sums[1], sums[2], sums[3])
    force = sums[0] * vc + wp.cross(omega, s1)
    s2w = vec3(
        sums[4] * omega[0] + sums[7] * omega[1] + sums[8] * omega[2],
        sums[7] * omega[0] + sums[5] * omega[1] + sums[9] * omega[2],
        sums[8] * omega[0] + sums[9] * omega[1] + sums[6] * omega[2],
    )
    torque = wp.cross(s1, vc) + (sums[4] + sums[5] + sums[6]) * omega - s2w
    return spatial_vector(torque, force)
