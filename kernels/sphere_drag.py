"""Drag on a sphere: closed forms wholly wet, rings about the flow with a Gauss-Legendre rule where the
surface crosses it (SPEC 5).

On a sphere of centre c and radius R every surface point has n.v = n.V, V the velocity of the centre
(n . (omega x R n) = 0), so the seed's per-area term max(0, n.v) only depends on the angle from V.
On rings about V (c = cos of the angle from V, in [0, 1] on the facing half; dA = R^2 dc dphi) each
ring's wet part is an arc symmetric about the ring's lowest point: with the level z0 R above the centre,
u_par and u_perp the up direction's components along V and across it (e1), the ring's points at
azimuth phi (from e1) are wet where c u_par + s u_perp cos(phi) < z0, s = sqrt(1 - c^2). Its
moments (of 1, cos phi, cos^2 phi, sin^2 phi; the odd ones in sin phi vanish) are closed forms in one
arc cosine. Along c the rings are all wet or all dry outside [c-, c+] = z0 u_par -+ u_perp sqrt(1 - z0^2):
polynomials there, integrated exactly; across the band the arc's length has square-root edges at both
ends, which the substitution c = mid + half sin(t) turns smooth, and a 6-point Gauss-Legendre rule in t
(tests/test_sphere_drag.py; over 60 random motions against a fine latitude-longitude integration, the
largest error relative to the same motion's wholly wet drag: 2e-6 wholly wet, the reference's own, and
0.06 % with the level across the sphere at a random tilt; the 216 surface elements of the Bip's pelvis
had 0.4 % and 1.2 %).
"""

import warp as wp

from .codes import CORRELATION_SPHERE, DRAG_REYNOLDS
from .drag import dragsums, drag_coefficient
from .spatial import HALF, ONE, PI, ZERO, f64, unit_perpendicular, vec3

wp.set_module_options({"enable_backward": False})

# 6-point Gauss-Legendre rule on [-1, 1] in t, c = mid + half sin(pi t / 2): sin(pi x / 2) and
# (pi / 2) w cos(pi x / 2) of the positive nodes x (the negative ones mirror them)
SUB6_S0 = wp.constant(f64(0.36610702414060986))
SUB6_S1 = wp.constant(f64(0.8617074991595943))
SUB6_S2 = wp.constant(f64(0.9943791468972709))
SUB6_W0 = wp.constant(f64(0.6839686367307983))
SUB6_W1 = wp.constant(f64(0.2875379606562741))
SUB6_W2 = wp.constant(f64(0.02849340235156303))

ringsums = wp.types.vector(length=7, dtype=wp.float64)  # over c of c I0, c^2 I0, c s Ic, c^3 I0, c^2 s Ic, c s^2 Icc, c s^2 Iss


@wp.func
def wet_ring_polynomials(lo: f64, hi: f64) -> ringsums:
    """ringsums of the wholly wet rings c in [lo, hi] (I0 = 2 pi, Ic = 0, Icc = Iss = pi)."""
    d2 = hi * hi - lo * lo
    d4 = hi * hi * hi * hi - lo * lo * lo * lo
    c = PI * (HALF * d2 - f64(0.25) * d4)
    return ringsums(PI * d2, f64(2.0) * PI * (hi * hi * hi - lo * lo * lo) / f64(3.0), ZERO, HALF * PI * d4, ZERO, c, c)


@wp.func
def sub6_node(j: int) -> wp.vec2d:
    """Node j in 0..5 of the substituted rule: (sin(pi x / 2), weight in c per unit half-width)."""
    k = j // 2
    s = SUB6_S0
    w = SUB6_W0
    if k == 1:
        s = SUB6_S1
        w = SUB6_W1
    elif k == 2:
        s = SUB6_S2
        w = SUB6_W2
    if j % 2 == 1:
        s = -s
    return wp.vec2d(s, w)


@wp.func(inline=False)
def crossing_ring_sums(lo: f64, hi: f64, z0: f64, u_par: f64, u_perp: f64) -> ringsums:
    """ringsums of the rings c in [lo, hi], which the surface crosses (see the module docstring)."""
    mid = HALF * (lo + hi)
    half = HALF * (hi - lo)
    out = ringsums()
    j = int(0)
    while j < 6:
        node = sub6_node(j)
        c = mid + half * node[0]
        s = wp.sqrt(wp.max(ZERO, ONE - c * c))
        rho = wp.clamp((z0 - c * u_par) / (s * u_perp), -ONE, ONE)  # cos of the dry half-arc
        alpha = wp.acos(rho)
        sa = wp.sqrt(ONE - rho * rho)
        wet = PI - alpha
        i0 = f64(2.0) * wet
        ic = f64(-2.0) * sa
        k = half * node[1] * c
        out = out + k * ringsums(i0, c * i0, s * ic, c * c * i0, c * s * ic, s * s * (wet - sa * rho), s * s * (wet + sa * rho))
        j += 1
    return out


@wp.func
def sphere_drag_sums(
    centre: vec3, radius: f64, vc: vec3, omega: vec3, up: vec3, depth: f64, drag_model: int, re_scale: f64
) -> dragsums:
    """element_drag_sums' sums of a = max(0, n.v) dA (times 1, r, r r^T) over the wet surface of the sphere
    at ``centre`` of ``radius`` (body frame [m]) [m^3/s, m^4/s, m^5/s]; v = vc + omega x r, ``up`` the world's
    up in the body frame, ``depth`` the level above the body origin [m]. With DRAG_REYNOLDS the sums carry
    the sphere's C_d(Re), Re = re_scale |V| 2 radius, V the centre's velocity."""
    out = dragsums()
    z0 = (depth - wp.dot(up, centre)) / radius  # the level above the centre, in radii
    v = vc + wp.cross(omega, centre)
    speed = wp.length(v)
    if z0 <= -ONE or speed <= ZERO:
        return out
    vh = v / speed
    u_par = wp.dot(up, vh)
    e1 = up - u_par * vh
    u_perp = wp.length(e1)
    if u_perp > f64(1.0e-12):
        e1 = e1 / u_perp
    else:  # flow along the vertical: the rings are horizontal, each wholly wet or dry
        e1 = unit_perpendicular(vh)
    e2 = wp.cross(vh, e1)
    band = u_perp * wp.sqrt(wp.max(ZERO, ONE - z0 * z0))
    c_lo = wp.clamp(z0 * u_par - band, ZERO, ONE)
    c_hi = wp.clamp(z0 * u_par + band, ZERO, ONE)
    if z0 >= ONE:
        c_lo = ONE
        c_hi = ONE
    m = ringsums()
    if c_lo > ZERO and z0 > HALF * c_lo * u_par:  # rings below the band: wet where the middle one is
        m = m + wet_ring_polynomials(ZERO, c_lo)
    if c_hi > c_lo:
        m = m + crossing_ring_sums(c_lo, c_hi, z0, u_par, u_perp)
    if c_hi < ONE and z0 > HALF * (c_hi + ONE) * u_par:
        m = m + wet_ring_polynomials(c_hi, ONE)
    k = speed * radius * radius
    if drag_model == DRAG_REYNOLDS:
        k = k * drag_coefficient(CORRELATION_SPHERE, re_scale * f64(2.0) * radius * speed)
    l0 = k * m[0]
    m1 = (k * radius) * (m[1] * vh + m[2] * e1)
    kr = k * radius * radius
    m2 = kr * (
        m[3] * wp.outer(vh, vh)
        + m[4] * (wp.outer(vh, e1) + wp.outer(e1, vh))
        + m[5] * wp.outer(e1, e1)
        + m[6] * wp.outer(e2, e2)
    )
    s1 = l0 * centre + m1
    s2 = m2 + wp.outer(centre, m1) + wp.outer(m1, centre) + l0 * wp.outer(centre, centre)
    return dragsums(l0, s1[0], s1[1], s1[2], s2[0, 0], s2[1, 1], s2[2, 2], s2[0, 1], s2[0, 2], s2[1, 2])
