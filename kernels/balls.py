"""Thrown balls (SPEC section 4): free rigid spheres that hit the character and the ground.

A ball waits (inactive, not simulated) until its launch time, then appears
at an offset from the pelvis (character frame) with a launch velocity
(character frame). Contacts are penalty spring-dampers, F_n = max(0, k d - c v_n) with the ball's k and c,
with Coulomb friction on the sliding velocity (regularized below 1 cm/s):
ball against every collision shape of the character (sphere, capsule, box;
the opposite force goes to the body at the contact point) and against the
ground. In a liquid with Reynolds-number drag (kernels/liquid.py) a ball under
the surface feels buoyancy (its exact spherical cap), drag
-1/2 rho C_d(Re) pi r^2 f |v| v with the sphere correlation (f: immersed
fraction of its volume) and, when the liquid's added mass is on, carries
1/2 rho V_immersed with it (implicit: it divides the step's impulse with the
ball's mass); with the seed's drag model balls stay dry, as in the seed.
Balls integrate with the same semi-implicit Euler as the character.
"""

import warp as wp

from .buoyancy import sphere_cap_volume
from .codes import CORRELATION_SPHERE, DRAG_REYNOLDS, SHAPE_CAPSULE, SHAPE_SPHERE
from .drag import drag_coefficient, reynolds_scale
from .spatial import HALF, ONE, PI, ZERO, f64, force_at_point, point_velocity, quat, quat_integrate, vec3
from .types import BallArrays, DataArrays, ModelArrays, StateArrays

wp.set_module_options({"enable_backward": False})

FRICTION_SLIP_SPEED = wp.constant(f64(0.01))  # sliding speed below which Coulomb friction is scaled down [m/s]
SOLID_SPHERE_INERTIA = wp.constant(f64(0.4))  # I = 0.4 m r^2 of a uniform ball

@wp.func
def closest_on_shape(model: ModelArrays, s: int, p_local: vec3) -> vec3:
    """Closest point of shape s's core (sphere centre, capsule segment, box) to p_local, body frame."""
    st = model.shape_type[s]
    a = model.shape_a[s]
    if st == SHAPE_SPHERE:
        return a
    if st == SHAPE_CAPSULE:
        b = model.shape_b[s]
        ab = b - a
        t = wp.clamp(wp.dot(p_local - a, ab) / wp.dot(ab, ab), ZERO, ONE)
        return a + t * ab
    lo = model.shape_a[s]
    hi = model.shape_b[s]
    return vec3(wp.clamp(p_local[0], lo[0], hi[0]), wp.clamp(p_local[1], lo[1], hi[1]), wp.clamp(p_local[2], lo[2], hi[2]))


@wp.func
def contact_force(depth: f64, normal: vec3, v_rel: vec3, kn: f64, cn: f64, mu: f64) -> vec3:
    """Penalty normal force plus Coulomb friction on the sliding velocity v_rel (of the pushed body
    relative to the other) [N], pushing along ``normal``."""
    vn = wp.dot(v_rel, normal)
    fn = wp.max(kn * depth - cn * vn, ZERO)
    vt = v_rel - vn * normal
    speed = wp.length(vt)
    ft = vec3(ZERO, ZERO, ZERO)
    if speed > ZERO:
        ft = -(mu * fn * wp.min(ONE, speed / FRICTION_SLIP_SPEED) / speed) * vt
    return fn * normal + ft


@wp.func
def ball_liquid_force(center: vec3, velocity: vec3, radius: f64, liquid: wp.vec4d, gravity: vec3) -> wp.vec4d:
    """Buoyancy plus Reynolds-number drag on a ball [N] in ``liquid`` = (level, density, viscosity [Pa s],
    C_d scale), as (F_x, F_y, F_z, V_immersed [m^3])."""
    depth = wp.clamp(liquid[0] - (center[1] - radius), ZERO, f64(2.0) * radius)
    immersed = sphere_cap_volume(radius, depth)
    if immersed <= ZERO:
        return wp.vec4d(ZERO, ZERO, ZERO, ZERO)
    density = liquid[1]
    speed = wp.length(velocity)
    re = reynolds_scale(density, liquid[2]) * f64(2.0) * radius * speed
    frac = immersed / (f64(4.0) / f64(3.0) * PI * radius * radius * radius)
    k = HALF * density * liquid[3] * drag_coefficient(CORRELATION_SPHERE, re) * PI * radius * radius * frac * speed
    f = -(density * immersed) * gravity - k * velocity
    return wp.vec4d(f[0], f[1], f[2], immersed)


@wp.func
def eval_balls(
    cid: int, model: ModelArrays, balls: BallArrays, state: StateArrays, data: DataArrays, origin: vec3,
    liquid: wp.vec4d, drag_model: int, added_mass: int,
):  # fmt: skip
    """Launch due balls, add ball-character forces to data.body_fext, add the liquid's forces on the balls
    (``liquid`` = (level, density, viscosity, C_d) with ``drag_model``, ``added_mass`` of kernels/liquid.py),
    and advance the balls by dt."""
    nballs = state.ball_pos.shape[1]
    row = cid % balls.ball_launch_time.shape[0]
    t = state.time[cid]
    dt = model.timestep
    kn = balls.ball_stiffness[row]
    cn = balls.ball_damping[row]
    up = vec3(ZERO, ONE, ZERO)
    heading = data.body_rot[cid, 0]
    heading = wp.normalize(quat(ZERO, heading[1], ZERO, heading[3]))
    for k in range(nballs):
        launch = balls.ball_launch_time[row, k]
        if t < launch:
            continue
        if t - dt < launch:
            state.ball_pos[cid, k] = origin + wp.quat_rotate(heading, balls.ball_launch_offset[row, k])
            state.ball_vel[cid, k] = wp.quat_rotate(heading, balls.ball_launch_velocity[row, k])
            state.ball_omega[cid, k] = vec3(ZERO, ZERO, ZERO)
            state.ball_rot[cid, k] = quat(ZERO, ZERO, ZERO, ONE)
        p = state.ball_pos[cid, k]
        v = state.ball_vel[cid, k]
        w = state.ball_omega[cid, k]
        r = balls.ball_radius[row]
        m = balls.ball_mass[row]
        force = m * model.gravity
        torque = vec3(ZERO, ZERO, ZERO)
        # ground
        depth = r - p[1]
        if depth > ZERO:
            f = contact_force(depth, up, v + wp.cross(w, -r * up), kn, cn, balls.ball_friction[row])
            force = force + f
            torque = torque + wp.cross(-r * up, f)
        # character shapes
        for s in range(model.shape_body.shape[0]):
            b = model.shape_body[s]
            rot = data.body_rot[cid, b]
            pos = data.body_pos[cid, b]
            q = pos + wp.quat_rotate(rot, closest_on_shape(model, s, wp.quat_rotate_inv(rot, p - pos)))
            gap = p - q
            dist = wp.length(gap)
            depth = r + model.shape_radius[s] - dist
            if depth > ZERO and dist > f64(1.0e-9):
                n = gap / dist  # from the shape to the ball
                surface = q + model.shape_radius[s] * n
                v_body = point_velocity(data.body_twist[cid, b], surface - origin)
                v_ball = v + wp.cross(w, -r * n)
                f = contact_force(depth, n, v_ball - v_body, kn, cn, balls.ball_friction[row])
                force = force + f
                torque = torque + wp.cross(-r * n, f)
                data.body_fext[cid, b] = data.body_fext[cid, b] - force_at_point(surface - origin, f)
        carried = m  # the ball's mass plus the liquid's added mass [kg]
        if drag_model == DRAG_REYNOLDS:
            lf = ball_liquid_force(p, v, r, liquid, model.gravity)
            force = force + vec3(lf[0], lf[1], lf[2])
            if added_mass != 0:
                carried = m + HALF * liquid[1] * lf[3]
        inertia = SOLID_SPHERE_INERTIA * m * r * r
        v = v + (dt / carried) * force
        w = w + (dt / inertia) * torque
        state.ball_vel[cid, k] = v
        state.ball_omega[cid, k] = w
        state.ball_pos[cid, k] = p + dt * v
        rb = state.ball_rot[cid, k]
        state.ball_rot[cid, k] = quat_integrate(rb, wp.quat_rotate_inv(rb, w), dt)
