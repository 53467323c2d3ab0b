"""Spatial algebra in float64 (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2).

Motion vectors m = (w, v) and force vectors f = (n, f) keep the angular part on
top (Warp's ``spatial_vector`` layout). warpwalk expresses every spatial
quantity in world-aligned axes about a reference point o (the root body's
origin at the current step), so no coordinate transforms are needed between
bodies and lever arms stay short however far the character walks.

Quaternions are stored in MuJoCo order (w, x, y, z) in state arrays; Warp's
``quatd`` is (x, y, z, w): convert with ``quat_from_wxyz`` / ``quat_to_wxyz``.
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
def spatial_inertia(mass: f64, inertia_com: mat33, com: vec3) -> spmat:
    """Spatial inertia about o [kg, kg m, kg m^2].

    mass [kg]; inertia_com: rotational inertia about the CoM in world axes
    [kg m^2]; com: CoM position relative to o [m].
    I_o = [[Ic + m cx cx^T, m cx], [m cx^T, m 1]] with cx = skew(com).
    """
    cx = wp.skew(com)
    mcx = mass * cx
    return spatial_matrix_from_blocks(
        inertia_com - mcx * cx, mcx, wp.transpose(mcx), wp.diag(vec3(mass, mass, mass))
    )


@wp.func
def outer6(a: spvec, b: spvec) -> spmat:
    """Outer product a b^T of two 6-vectors."""
    m = spmat()
    for i in range(6):
        for j in range(6):
            m[i, j] = a[i] * b[j]
    return m


@wp.func
def force_at_point(point: vec3, force: vec3) -> spvec:
    """Spatial force about o of a force [N] applied at ``point`` (relative to o) [m]."""
    return spatial_vector(wp.cross(point, force), force)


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
def spd_inverse(a: spmat, n: int) -> spmat:
    """Inverse of the symmetric positive-definite top-left n x n block of ``a`` (n <= 6).

    Gauss-Jordan elimination without pivoting (stable for SPD matrices); the
    rest of the returned matrix is zero.
    """
    inv = spmat()
    for i in range(n):
        inv[i, i] = ONE
    for k in range(n):
        p = ONE / a[k, k]
        for j in range(n):
            a[k, j] = a[k, j] * p
            inv[k, j] = inv[k, j] * p
        for i in range(n):
            if i != k:
                f = a[i, k]
                for j in range(n):
                    a[i, j] = a[i, j] - f * a[k, j]
                    inv[i, j] = inv[i, j] - f * inv[k, j]
    return inv
