"""Drag on a capsule's cylinder: exact ring integrals, a Gauss-Legendre rule along the axis (SPEC 5).

On the lateral surface every point of the ring at axial position s has n.v = n.V(s), V(s) the velocity
of the ring's centre (n . (omega x r n) = 0). With theta measured from V_perp(s) (q = |V_perp|),
n.v = q cos(theta): over the ring's facing (cos > 0) and wet arc, the seed's per-area term
max(0, n.v) and its first and second moments in the point's position are closed forms in the arc's
ends. The wet arc is the whole ring, none of it, or the ring less one dry arc (where the surface
crosses it: no immersed-fraction approximation). Along the axis the integrand is smooth except where
|V_perp(s)| is smallest and where rings start or stop crossing the surface, so a Gauss-Legendre rule
is applied on each piece between those points: 3 points on a wholly wet piece, 4 on one across the
surface (tests/test_cylinder_drag.py: against patches 16 times finer than the model's elements,
0.06 % of the wholly wet drag, 0.3 % with the level across the cylinder; the 110-187 elements a
cylinder had: 0.5 % and 1.7 %; benchmarks/drag_quadrature.py).
"""

import warp as wp

from .codes import CORRELATION_CYLINDER, DRAG_REYNOLDS
from .drag import dragsums, drag_coefficient
from .spatial import HALF, ONE, ZERO, f64, unit_perpendicular, vec3

wp.set_module_options({"enable_backward": False})

arcmoments = wp.types.vector(length=6, dtype=wp.float64)  # over theta of cos (1; cos, sin; cos^2, cos sin, sin^2)

HALF_PI = wp.constant(f64(1.5707963267948966))
THIRD = wp.constant(f64(1.0 / 3.0))
GL3_X = wp.constant(f64(0.7745966692414834))  # 3-point Gauss-Legendre rule on [-1, 1]: 0, +-x; weights
GL3_W0 = wp.constant(f64(8.0 / 9.0))
GL3_W1 = wp.constant(f64(5.0 / 9.0))
GL4_X0 = wp.constant(f64(0.33998104358485626))  # 4 points: +-x0, +-x1; weights
GL4_X1 = wp.constant(f64(0.8611363115940526))
GL4_W0 = wp.constant(f64(0.6521451548625461))
GL4_W1 = wp.constant(f64(0.34785484513745385))


@wp.func
def gauss_legendre_node(points: int, j: int) -> wp.vec2d:
    """Node j (x, weight) on [-1, 1] of the 3- or 4-point Gauss-Legendre rule."""
    if points == 3:
        if j == 0:
            return wp.vec2d(ZERO, GL3_W0)
        if j == 1:
            return wp.vec2d(GL3_X, GL3_W1)
        return wp.vec2d(-GL3_X, GL3_W1)
    x = GL4_X0
    w = GL4_W0
    if j >= 2:
        x = GL4_X1
        w = GL4_W1
    if j % 2 == 1:
        x = -x
    return wp.vec2d(x, w)


@wp.func
def facing_arc_moments() -> arcmoments:
    """arc_moments over the whole facing half theta in [-pi/2, pi/2]."""
    return arcmoments(f64(2.0), HALF_PI, ZERO, f64(4.0) * THIRD, ZERO, f64(2.0) * THIRD)


@wp.func
def arc_moments(t1: f64, s1: f64, c1: f64, t2: f64, s2: f64, c2: f64) -> arcmoments:
    """Integrals over theta in [t1, t2] of cos(theta) times 1, cos, sin, cos^2, cos sin, sin^2; s and c are
    the sines and cosines of the ends."""
    return arcmoments(
        s2 - s1,
        HALF * (t2 - t1) + HALF * (s2 * c2 - s1 * c1),
        HALF * (s2 * s2 - s1 * s1),
        (s2 - s2 * s2 * s2 * THIRD) - (s1 - s1 * s1 * s1 * THIRD),
        -(c2 * c2 * c2 - c1 * c1 * c1) * THIRD,
        (s2 * s2 * s2 - s1 * s1 * s1) * THIRD,
    )


@wp.func(inline=False)
def wet_facing_arc_moments(cx: f64, cy: f64, rho: f64) -> arcmoments:
    """arc_moments over the wet part of a ring's facing half theta in [-pi/2, pi/2]: the points at angle
    theta with cos(theta - phi) > rho are above the surface, phi the angle of the unit (cx, cy) (the ring's
    up direction), rho the level above the ring's centre over the ring's rise (radius times the up
    component in the ring's plane). The wet arc runs counter-clockwise from A = phi + w to B = phi - w
    (cos w = rho); each of its ends in the facing half needs one arc sine."""
    if rho >= ONE:
        return facing_arc_moments()
    if rho <= -ONE:
        return arcmoments()
    sw = wp.sqrt(ONE - rho * rho)
    ca = cx * rho - cy * sw  # A
    sa = cy * rho + cx * sw
    cb = cx * rho + cy * sw  # B
    sb = cy * rho - cx * sw
    m = arcmoments()
    if ca > ZERO and cb > ZERO:
        ta = wp.asin(sa)
        tb = wp.asin(sb)
        if sa <= sb:
            m = arc_moments(ta, sa, ca, tb, sb, cb)
        else:  # through the back half: from A to pi/2 and from -pi/2 to B
            m = arc_moments(ta, sa, ca, HALF_PI, ONE, ZERO) + arc_moments(-HALF_PI, -ONE, ZERO, tb, sb, cb)
    elif ca > ZERO:
        m = arc_moments(wp.asin(sa), sa, ca, HALF_PI, ONE, ZERO)
    elif cb > ZERO:
        m = arc_moments(-HALF_PI, -ONE, ZERO, wp.asin(sb), sb, cb)
    elif cx <= rho:  # theta = 0 is wet: the wet arc covers the facing half
        m = facing_arc_moments()
    return m


@wp.func
def median3(a: f64, b: f64, c: f64) -> f64:
    """The middle one of a, b, c."""
    return wp.max(wp.min(a, b), wp.min(wp.max(a, b), c))


@wp.func(inline=False)  # out of line: inlined into the liquid loop it slowed the element sums beside it
def cylinder_drag_sums(
    p1: vec3, p2: vec3, radius: f64, vc: vec3, omega: vec3, up: vec3, depth: f64, drag_model: int, re_scale: f64
) -> dragsums:
    """element_drag_sums' sums of a = max(0, n.v) dA (times 1, r, r r^T) over the wet lateral surface of the
    cylinder p1-p2 of ``radius`` (body frame [m]) [m^3/s, m^4/s, m^5/s]; v = vc + omega x r, ``up`` the
    world's up in the body frame, ``depth`` the level above the body origin [m]. With DRAG_REYNOLDS each
    ring's a also carries the cylinder's C_d(Re), Re = re_scale |V(s)| 2 radius.

    The rings are summed in the cylinder's frame (axis d, b1, b2) about p1, where the ring at s has its
    centre at s d and V_perp(s) = a0 + s a1 in the (b1, b2) plane; the sums are moved to the body frame once."""
    seg = p2 - p1
    length = wp.length(seg)
    d = seg / length
    b1 = unit_perpendicular(d)
    b2 = wp.cross(d, b1)
    v0 = vc + wp.cross(omega, p1)
    a1w = wp.cross(omega, d)
    a0y = wp.dot(v0, b1)  # V_perp(s) = (a0y + s a1y, a0z + s a1z) in (b1, b2)
    a0z = wp.dot(v0, b2)
    a1y = wp.dot(a1w, b1)
    a1z = wp.dot(a1w, b2)
    v_axial = wp.dot(v0, d)
    uy = wp.dot(up, b1)
    uz = wp.dot(up, b2)
    u = wp.sqrt(uy * uy + uz * uz)
    ua = wp.dot(up, d)
    h1 = wp.dot(up, p1)  # the ring centre's height h1 + s ua (above the body origin)
    rise = radius * u  # a ring's highest point above its centre
    out = dragsums()
    if wp.min(h1, h1 + length * ua) - rise >= depth:
        return out
    # cuts: |V_perp| smallest, and where rings start or stop crossing the surface (outside (0, L): L)
    x0 = length
    aa = a1y * a1y + a1z * a1z
    if aa > ZERO:
        x0 = -(a0y * a1y + a0z * a1z) / aa
    x1 = length
    x2 = length
    if ua != ZERO:
        x1 = (depth - h1 - rise) / ua
        x2 = (depth - h1 + rise) / ua
    if not (x0 > ZERO and x0 < length):
        x0 = length
    if not (x1 > ZERO and x1 < length):
        x1 = length
    if not (x2 > ZERO and x2 < length):
        x2 = length
    r2 = radius * radius
    l0 = ZERO  # the sums in the cylinder's frame about p1: a, a r (x along d), a r r^T
    l1x = ZERO
    l1y = ZERO
    l1z = ZERO
    lxx = ZERO
    lyy = ZERO
    lzz = ZERO
    lxy = ZERO
    lxz = ZERO
    lyz = ZERO
    lo = ZERO
    piece = int(0)
    while piece < 4:  # while loops: not unrolled, so that the rule's code stays small
        hi = length
        if piece == 0:
            hi = wp.min(x0, wp.min(x1, x2))
        elif piece == 1:
            hi = median3(x0, x1, x2)
        elif piece == 2:
            hi = wp.max(x0, wp.max(x1, x2))
        if hi > lo:
            mid = HALF * (lo + hi)
            half = HALF * (hi - lo)
            margin = depth - h1 - mid * ua  # the level above the middle ring's centre
            if margin > -rise:  # not wholly dry
                crossing = margin < rise
                points = 3  # wholly wet: 3 points (0.2 % of the drag); across the surface 4 (0.3 %)
                if crossing:
                    points = 4
                j = int(0)
                while j < points:
                    node = gauss_legendre_node(points, j)
                    wgt = node[1]
                    s = mid + half * node[0]
                    vy = a0y + s * a1y
                    vz = a0z + s * a1z
                    q = wp.sqrt(vy * vy + vz * vz)
                    if q > ZERO:
                        inv_q = ONE / q
                        f1y = vy * inv_q  # f1 = V_perp / q, f2 = d x f1 = (-f1z, f1y)
                        f1z = vz * inv_q
                        m = facing_arc_moments()
                        if crossing:
                            m = wet_facing_arc_moments((uy * f1y + uz * f1z) / u, (uz * f1y - uy * f1z) / u, (depth - h1 - s * ua) / rise)
                        k = half * wgt * radius * q
                        if drag_model == DRAG_REYNOLDS:
                            speed = wp.sqrt(q * q + v_axial * v_axial)
                            k = k * drag_coefficient(CORRELATION_CYLINDER, re_scale * f64(2.0) * radius * speed)
                        km = k * m[0]
                        ey = radius * (m[1] * f1y - m[2] * f1z)  # r (m1 f1 + m2 f2)
                        ez = radius * (m[1] * f1z + m[2] * f1y)
                        l0 = l0 + km
                        l1x = l1x + km * s
                        l1y = l1y + k * ey
                        l1z = l1z + k * ez
                        lxx = lxx + km * s * s
                        lxy = lxy + k * s * ey
                        lxz = lxz + k * s * ez
                        kr = k * r2  # r^2 (m3 f1 f1^T + m4 (f1 f2^T + f2 f1^T) + m5 f2 f2^T) in the plane
                        lyy = lyy + kr * (m[3] * f1y * f1y - f64(2.0) * m[4] * f1y * f1z + m[5] * f1z * f1z)
                        lzz = lzz + kr * (m[3] * f1z * f1z + f64(2.0) * m[4] * f1y * f1z + m[5] * f1y * f1y)
                        lyz = lyz + kr * (m[3] * f1y * f1z + m[4] * (f1y * f1y - f1z * f1z) - m[5] * f1y * f1z)
                    j += 1
        lo = wp.max(lo, hi)
        piece += 1
    # to the body frame: R = [d b1 b2], S1 = R l1 + l0 p1, S2 = R L2 R^T + p1 (R l1)^T + (R l1) p1^T + l0 p1 p1^T
    rot = wp.matrix_from_cols(d, b1, b2)
    g1 = rot * vec3(l1x, l1y, l1z)
    g2 = rot * wp.mat33d(lxx, lxy, lxz, lxy, lyy, lyz, lxz, lyz, lzz) * wp.transpose(rot)
    g2 = g2 + wp.outer(p1, g1) + wp.outer(g1, p1) + l0 * wp.outer(p1, p1)
    s1 = g1 + l0 * p1
    return dragsums(l0, s1[0], s1[1], s1[2], g2[0, 0], g2[1, 1], g2[2, 2], g2[0, 1], g2[0, 2], g2[1, 2])
