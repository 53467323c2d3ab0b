"""Walking-controller formulas (SPEC section 6), one ``@wp.func`` each.

Generalized Biped Walking Control (Coros, Beaudoin, van de Panne 2010) as
modified by the seed paper. Conventions: world y up; the character frame
is the world rotated about y to the pelvis heading (z forward, x left); a
joint torque is the torque on the joint's child body (the parent gets the
opposite), in world axes [N m].
"""

import warp as wp

from .spatial import HALF, ONE, ZERO, f64, quat, quat_rotvec, vec3

wp.set_module_options({"enable_backward": False})

MIN_GRAVITY_FRACTION = wp.constant(f64(0.2))  # apparent gravity floor, as a fraction of g
LEG_REACH = wp.constant(f64(0.993))  # farthest IK ankle target, as a fraction of the leg's full length
KNEE_MIN_BEND = wp.constant(f64(1.0e-6))  # nearest IK ankle target beyond |r1 - r2| [m]


@wp.func
def hermite(s: f64, v0: f64, v1: f64, m0: f64, m1: f64, h: f64) -> f64:
    """Cubic Hermite segment at s in [0, 1]: values v0, v1 and slopes m0, m1 [per unit phase] over length h."""
    s2 = s * s
    s3 = s2 * s
    return (
        (f64(2.0) * s3 - f64(3.0) * s2 + ONE) * v0
        + (s3 - f64(2.0) * s2 + s) * h * m0
        + (f64(3.0) * s2 - f64(2.0) * s3) * v1
        + (s3 - s2) * h * m1
    )


@wp.func
def catmull_rom_slope(
    phases: wp.array3d(dtype=f64), values: wp.array3d(dtype=f64), row: int, c: int, k: int, n: int
) -> f64:
    """Catmull-Rom slope at knot k: centred difference inside, half the chord slope at the ends."""
    if k == 0:
        return HALF * (values[row, c, 1] - values[row, c, 0]) / (phases[row, c, 1] - phases[row, c, 0])
    if k == n - 1:
        return HALF * (values[row, c, k] - values[row, c, k - 1]) / (phases[row, c, k] - phases[row, c, k - 1])
    return (values[row, c, k + 1] - values[row, c, k - 1]) / (phases[row, c, k + 1] - phases[row, c, k - 1])


@wp.func
def catmull_rom(phase: f64, phases: wp.array3d(dtype=f64), values: wp.array3d(dtype=f64), row: int, c: int, n: int) -> f64:
    """Curve ``c`` of ``row`` at ``phase``: non-uniform Catmull-Rom spline through its n knots
    (interpolates them, C1); constant beyond the first and last knot."""
    if n == 1 or phase <= phases[row, c, 0]:
        return values[row, c, 0]
    if phase >= phases[row, c, n - 1]:
        return values[row, c, n - 1]
    i = int(0)
    while phases[row, c, i + 1] <= phase:
        i = i + 1
    h = phases[row, c, i + 1] - phases[row, c, i]
    s = (phase - phases[row, c, i]) / h
    m0 = catmull_rom_slope(phases, values, row, c, i, n)
    m1 = catmull_rom_slope(phases, values, row, c, i + 1, n)
    return hermite(s, values[row, c, i], values[row, c, i + 1], m0, m1, h)


@wp.func
def uniform_curve(phase: f64, values: wp.array2d(dtype=f64), row: int, offset: int, n: int) -> f64:
    """Catmull-Rom through n knots at phases k / (n - 1) stored in values[row, offset + k]."""
    x = wp.clamp(phase, ZERO, ONE) * f64(n - 1)
    i = wp.min(int(x), n - 2)
    s = x - f64(i)
    v0 = values[row, offset + i]
    v1 = values[row, offset + i + 1]
    # slopes per unit of x (knot spacing 1): centred inside, half chord at the ends
    m0 = HALF * (v1 - v0)
    if i > 0:
        m0 = HALF * (v1 - values[row, offset + i - 1])
    m1 = HALF * (v1 - v0)
    if i + 2 < n:
        m1 = HALF * (values[row, offset + i + 2] - v0)
    return hermite(s, v0, v1, m0, m1, ONE)


@wp.func
def ipm_step_offset(v: f64, h: f64, g: f64) -> f64:
    """Inverted-pendulum step offset d = v sqrt(h/g + v^2 / (4 g^2)) [m] (SPEC 6.7) for COM speed v [m/s]
    and COM height h above the stance foot [m]."""
    return v * wp.sqrt(h / g + v * v / (f64(4.0) * g * g))


@wp.func
def apparent_gravity(g: f64, lift: f64, mass: f64) -> f64:
    """Gravity felt by a body of ``mass`` [kg] with buoyancy ``lift`` [N]: g - lift / mass [m/s^2], floored
    at 0.2 g so the IPM formula stays defined when the character (nearly) floats."""
    return wp.max(g - lift / mass, MIN_GRAVITY_FRACTION * g)


@wp.func
def swing_blend(phase: f64, start: vec3, target: vec3) -> vec3:
    """Swing-foot interpolation P_f = (1 - s) p_init + s p_target with s = 1 - (1 - phi)^2.

    A second-order law like the seed's (1 - phi^2, phi^2), mirrored in time as in
    Cartwheel-3D: ds/dphi = 0 at phi = 1, so the foot arrives with no horizontal speed
    instead of twice its mean speed, which is what made the seed's stance foot slide.
    """
    s = ONE - (ONE - phase) * (ONE - phase)
    return (ONE - s) * start + s * target


@wp.func
def heading_of(q: quat) -> quat:
    """Rotation about the vertical (y) part of q: twist of a swing-twist decomposition about y."""
    t = quat(ZERO, q[1], ZERO, q[3])
    n = wp.length(t)
    if n < f64(1.0e-12):
        return quat(ZERO, ZERO, ZERO, ONE)
    return t / n


@wp.func
def pd_torque(
    rot_child: quat, q_current: quat, q_target: quat, omega_rel: vec3, omega_rel_target: vec3, kp: f64, kd: f64
) -> vec3:  # fmt: skip
    """PD torque on the child [N m, world] (SPEC 6.3): kp (rotation from current to target) + kd (omega_target - omega).

    q_current, q_target: child orientation in the target frame; the error
    rotation q_current^-1 q_target is in the child frame, mapped to world by
    ``rot_child``. omega_rel, omega_rel_target: angular velocity relative to the frame [rad/s], world.
    """
    err = quat_rotvec(wp.quat_inverse(q_current) * q_target)
    return kp * wp.quat_rotate(rot_child, err) + kd * (omega_rel_target - omega_rel)


@wp.func
def scale_torque(torque: vec3, rot_child: quat, scale: vec3) -> vec3:
    """Scale a world torque per axis of the child frame (Cartwheel's axis scaling)."""
    t = wp.quat_rotate_inv(rot_child, torque)
    return wp.quat_rotate(rot_child, vec3(t[0] * scale[0], t[1] * scale[1], t[2] * scale[2]))


@wp.func
def two_link_knee(hip: vec3, target: vec3, normal: vec3, r1: f64, r2: f64):
    """Knee position and reachable ankle target of a two-link leg (thigh r1, shank r2 [m]) from the
    hip toward an ankle target, the leg in the plane whose normal is ``normal`` (knee axis), the
    knee on the side of d x n. Targets beyond LEG_REACH (r1 + r2) (or nearer than |r1 - r2|) are
    moved along the hip-target line to that distance.
    """
    line = target - hip
    dist = wp.length(line)
    d1 = line / dist
    r = wp.clamp(dist, wp.abs(r1 - r2) + KNEE_MIN_BEND, LEG_REACH * (r1 + r2))
    a = (r1 * r1 - r2 * r2 + r * r) / (f64(2.0) * r)
    h = wp.sqrt(wp.max(r1 * r1 - a * a, ZERO))
    n = wp.normalize(normal - wp.dot(normal, d1) * d1)
    return hip + a * d1 + h * wp.cross(d1, n), hip + r * d1


@wp.func
def frame_rotation(u_world: vec3, n_world: vec3, u_local: vec3, n_local: vec3) -> quat:
    """Rotation taking the local pair (u, n) to the world pair (u, n): u exactly, n as close as possible."""
    a1 = wp.normalize(u_local)
    a2 = wp.normalize(n_local - wp.dot(n_local, a1) * a1)
    b1 = wp.normalize(u_world)
    b2 = wp.normalize(n_world - wp.dot(n_world, b1) * b1)
    ma = wp.mat33d(a1[0], a2[0], wp.cross(a1, a2)[0], a1[1], a2[1], wp.cross(a1, a2)[1], a1[2], a2[2], wp.cross(a1, a2)[2])
    b3 = wp.cross(b1, b2)
    mb = wp.mat33d(b1[0], b2[0], b3[0], b1[1], b2[1], b3[1], b1[2], b2[2], b3[2])
    return wp.normalize(wp.quat_from_matrix(mb * wp.transpose(ma)))


@wp.func
def signed_angle(a: vec3, b: vec3, axis: vec3) -> f64:
    """Angle from a to b about ``axis`` [rad]."""
    return wp.atan2(wp.dot(wp.cross(a, b), axis), wp.dot(a, b))


@wp.func
def combiner_weights(vd: f64, v1: f64, v2: f64) -> wp.vec2d:
    """State-combiner weights (w1, w2) of trajectories f1 (speed v1) and f2 (v2) at speed vd (SPEC 6.11):
    w1 = (vd - v2)^2 / ((vd - v1)^2 + (vd - v2)^2), w2 = (vd - v1)^2 / (same); nearest outside [v1, v2]."""
    lo = wp.min(v1, v2)
    hi = wp.max(v1, v2)
    if vd <= lo or vd >= hi:
        if wp.abs(vd - v1) <= wp.abs(vd - v2):
            return wp.vec2d(ONE, ZERO)
        return wp.vec2d(ZERO, ONE)
    e1 = (vd - v1) * (vd - v1)
    e2 = (vd - v2) * (vd - v2)
    return wp.vec2d(e2 / (e1 + e2), e1 / (e1 + e2))
