"""Spatial algebra in float64 (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2).

Motion vectors m = (w, v) and force vectors f = (n, f) keep the angular part on
top (Warp's ``spatial_vector`` layout). warpwalk expresses every spatial
quantity in world-aligned axes about a reference point o (the root body's
origin at the current step), so no coordinate transforms are needed between
bodies and lever arms stay short however far the character walks.

Quaternions are stored in MuJoCo order (w, x, y, z) in state arrays; Warp's
``quatd`` is (x, y, z, w): read them with ``quat_from_wxyz`` and write the four components back
in (w, x, y, z) order.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
vec3 = wp.vec3d
mat33 = wp.mat33d
quat = wp.quatd
spvec = wp.spatial_vectord
spmat = wp.spatial_matrixd

ZERO = wp.constant(f64(0.0))
ONE = wp.constant(f64(1.0))
HALF = wp.constant(f64(0.5))
PI = wp.constant(f64(3.141592653589793))


@wp.func
def spatial_vector(top: vec3, bottom: vec3) -> spvec:
    """6-vector (top, bottom): (w, v) for motions, (n, f) for forces."""
    return spvec(top[0], top[1], top[2], bottom[0], bottom[1], bottom[2])


@wp.func
def spatial_matrix_from_blocks(a: mat33, b: mat33, c: mat33, d: mat33) -> spmat:
    """6x6 matrix [[a, b], [c, d]] from four 3x3 blocks."""
    m = spmat()
    for i in range(3):
        for j in range(3):
            m[i, j] = a[i, j]
            m[i, j + 3] = b[i, j]
            m[i + 3, j] = c[i, j]
            m[i + 3, j + 3] = d[i, j]
    return m


@wp.func
def spatial_matrix_blocks(m: spmat):
    """The four 3x3 blocks (a, b, c, d) of m = [[a, b], [c, d]]."""
    a = mat33()
    b = mat33()
    c = mat33()
    d = mat33()
    for i in range(3):
        for j in range(3):
            a[i, j] = m[i, j]
            b[i, j] = m[i, j + 3]
            c[i, j] = m[i + 3, j]
            d[i, j] = m[i + 3, j + 3]
    return a, b, c, d


@wp.func
def spatial_inertia(mass: f64, principal: vec3, rot: mat33, com: vec3) -> spmat:
    """Spatial inertia about o [kg, kg m, kg m^2] of a rigid body.

    mass [kg]; principal: principal inertia about the CoM [kg m^2] along the
    columns of ``rot`` (body axes in world axes); com: CoM position relative to o [m].
    I_o = [[Ic + m (|c|^2 1 - c c^T), m cx], [-m cx, m 1]] with Ic = rot diag(principal) rot^T, cx = skew(com).
    """
    pr = wp.cw_mul(vec3(rot[0, 0], rot[0, 1], rot[0, 2]), principal)  # rows of rot diag(principal)
    ps = wp.cw_mul(vec3(rot[1, 0], rot[1, 1], rot[1, 2]), principal)
    pt = wp.cw_mul(vec3(rot[2, 0], rot[2, 1], rot[2, 2]), principal)
    r1 = vec3(rot[1, 0], rot[1, 1], rot[1, 2])
    r2 = vec3(rot[2, 0], rot[2, 1], rot[2, 2])
    mc = mass * com
    cc = wp.dot(mc, com)
    xy = wp.dot(pr, r1) - mc[0] * com[1]
    xz = wp.dot(pr, r2) - mc[0] * com[2]
    yz = wp.dot(ps, r2) - mc[1] * com[2]
    ic = mat33(
        wp.dot(pr, vec3(rot[0, 0], rot[0, 1], rot[0, 2])) + cc - mc[0] * com[0], xy, xz,
        xy, wp.dot(ps, r1) + cc - mc[1] * com[1], yz,
        xz, yz, wp.dot(pt, r2) + cc - mc[2] * com[2],
    )  # fmt: skip
    mcx = mass * wp.skew(com)
    return spatial_matrix_from_blocks(ic, mcx, -mcx, wp.diag(vec3(mass, mass, mass)))


@wp.func
def sub_outer6(m: spmat, a: spvec, b: spvec) -> spmat:
    """m - a b^T for 6-vectors a, b."""
    for i in range(6):
        for j in range(6):
            m[i, j] = m[i, j] - a[i] * b[j]
    return m


@wp.func
def force_at_point(point: vec3, force: vec3) -> spvec:
    """Spatial force about o of a force [N] applied at ``point`` (relative to o) [m]."""
    return spatial_vector(wp.cross(point, force), force)


@wp.func
def unit_perpendicular(axis: vec3) -> vec3:
    """A unit vector perpendicular to the unit ``axis``: axis x e_x, or axis x e_y where the axis is near e_x."""
    p = wp.cross(axis, vec3(ONE, ZERO, ZERO))
    if wp.abs(axis[0]) > f64(0.9):
        p = wp.cross(axis, vec3(ZERO, ONE, ZERO))
    return wp.normalize(p)


@wp.func
def point_velocity(twist: spvec, point: vec3) -> vec3:
    """Velocity [m/s] of the body point at ``point`` (relative to o) for a body twist (w, v_o)."""
    return wp.spatial_bottom(twist) + wp.cross(wp.spatial_top(twist), point)


@wp.func
def quat_from_wxyz(w: f64, x: f64, y: f64, z: f64) -> quat:
    """Warp quaternion from MuJoCo (w, x, y, z) components."""
    return quat(x, y, z, w)


@wp.func
def quat_integrate(q: quat, omega_local: vec3, dt: f64) -> quat:
    """q * exp(omega dt / 2), renormalized: rotation by a body-frame angular velocity [rad/s] over dt [s]."""
    angle = wp.length(omega_local) * dt
    if angle > f64(1.0e-300):
        dq = wp.quat_from_axis_angle(omega_local / wp.length(omega_local), angle)
        q = q * dq
    return wp.normalize(q)


@wp.func
def quat_rotvec(q: quat) -> vec3:
    """Rotation vector (axis * angle, |angle| <= pi) of a unit quaternion [rad]."""
    v = vec3(q[0], q[1], q[2])
    w = q[3]
    if w < ZERO:
        v = -v
        w = -w
    s = wp.length(v)
    if s < f64(1.0e-12):
        return f64(2.0) * v
    return (f64(2.0) * wp.atan2(s, w) / s) * v


@wp.func
def spd_solve6(a: spmat, b: spvec) -> spvec:
    """x with a x = b for a symmetric positive-definite 6x6 ``a`` (LDL^T factorization, no pivoting)."""
    low = spmat()
    d = spvec()
    for j in range(6):
        dj = a[j, j]
        for k in range(j):
            dj = dj - low[j, k] * low[j, k] * d[k]
        d[j] = dj
        for i in range(j + 1, 6):
            t = a[i, j]
            for k in range(j):
                t = t - low[i, k] * low[j, k] * d[k]
            low[i, j] = t / dj
    x = b
    for i in range(6):
        for k in range(i):
            x[i] = x[i] - low[i, k] * x[k]
    for i in range(6):
        x[i] = x[i] / d[i]
    for ii in range(6):
        i = 5 - ii
        for k in range(i + 1, 6):
            x[i] = x[i] - low[k, i] * x[k]
    return x
