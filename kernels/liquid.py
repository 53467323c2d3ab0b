"""Liquid forces (SPEC sections 5 and 5b): drag (drag.py: surface elements; cylinder_drag.py: a
capsule's cylinder by exact ring integrals along a Gauss-Legendre rule; sphere_drag.py: a sphere by
closed forms and rings about the flow), buoyancy and added mass
(buoyancy.py) of every shape, summed per body.

The liquid fills y < level with density rho [kg/m^3], a viscosity and a drag
coefficient C_d; it is not disturbed by the character. Liquid parameters are
piecewise-linear schedules in time, one per candidate or shared (index
cid % rows), and each row names its drag model:

- the seed's (DRAG_SEED): viscosity = ratio mu to water's, drag coefficient C_d mu;
- Reynolds-number drag (DRAG_REYNOLDS): viscosity = dynamic viscosity eta [Pa s],
  drag coefficient C_d(Re) of the shape's correlation times the row's C_d entry
  (1: the published correlation), with Re = rho |v| D / eta from the local speed |v|
  (of the element group's centre, the cylinder ring's or the sphere's, see body_drag_sum) and the shape's characteristic
  length D (sphere or capsule diameter, a box's smallest edge: group_length).

With no liquid (level <= 0) nothing is computed.
"""

import warp as wp

from .buoyancy import shape_added_inertia, shape_buoyancy_moments
from .codes import DRAG_REYNOLDS, SHAPE_CAPSULE, SHAPE_SPHERE
from .cylinder_drag import cylinder_drag_sums
from .drag import drag_sums_wrench, element_drag_sums, reynolds_scale
from .sphere_drag import sphere_drag_sums
from .spatial import HALF, ONE, ZERO, f64, force_at_point, point_velocity, spatial_vector, spmat, spvec, vec3
from .types import DataArrays, ModelArrays

wp.set_module_options({"enable_backward": False})


@wp.func
def body_drag_sum(
    cid: int, model: ModelArrays, data: DataArrays, i: int, origin: vec3, level: f64, drag_model: int, re_scale: f64
) -> spvec:
    """Integral over body ``i``'s wet surface of max(0, n.v) v dA, as a spatial force about o [m^5/s^2,
    m^4/s^2]; times -1/2 rho C_d mu it is the body's drag (with DRAG_REYNOLDS the integrand carries C_d(Re):
    times -1/2 rho C_d). Its surface elements, its capsules' cylinders and its spheres give the sums S0, S1, S2 of
    a, a r, a r r^T (a = max(0, n.v) dA, body frame), and with v = v_c + omega x r:
    F = S0 v_c + omega x S1, T = S1 x v_c + (tr(S2) 1 - S2) omega."""
    pos = data.body_pos[cid, i]
    rot = data.body_rot[cid, i]
    twist = data.body_twist[cid, i]
    omega = wp.quat_rotate_inv(rot, wp.spatial_top(twist))
    vc = wp.quat_rotate_inv(rot, point_velocity(twist, pos - origin))
    up = wp.quat_rotate_inv(rot, vec3(ZERO, ONE, ZERO))
    depth = level - pos[1]  # of the surface above the CoM
    sums = element_drag_sums(model, i, vc, omega, up, depth, drag_model, re_scale)
    s = model.body_shape_start[i]
    s_end = s + model.body_shape_count[i]
    while s < s_end:
        if model.shape_type[s] == SHAPE_CAPSULE:
            sums = sums + cylinder_drag_sums(
                model.shape_a[s], model.shape_b[s], model.shape_radius[s], vc, omega, up, depth, drag_model, re_scale
            )
        elif model.shape_type[s] == SHAPE_SPHERE:
            sums = sums + sphere_drag_sums(model.shape_a[s], model.shape_radius[s], vc, omega, up, depth, drag_model, re_scale)
        s += 1
    w = drag_sums_wrench(sums, vc, omega)
    f_world = wp.quat_rotate(rot, wp.spatial_bottom(w))
    return spatial_vector(wp.quat_rotate(rot, wp.spatial_top(w)) + wp.cross(pos - origin, f_world), f_world)


@wp.func
def eval_liquid_forces(
    cid: int, model: ModelArrays, data: DataArrays, origin: vec3, liquid: wp.vec4d, drag_model: int, added_mass: int
):
    """Drag and buoyancy of candidate ``cid`` in ``liquid`` = (level, density, viscosity, C_d) with
    ``drag_model`` (DRAG_SEED or DRAG_REYNOLDS), and its added mass if ``added_mass`` is not 0.

    Writes data.body_drag and data.body_buoyancy (spatial forces about o) and
    adds both to data.body_fext; writes data.added_mass_on and, when it is 1,
    data.body_added_inertia. Needs eval_kinematics first.
    """
    nb = model.body_parent.shape[0]
    level = liquid[0]
    for i in range(nb):
        data.body_drag[cid, i] = spvec()
        data.body_buoyancy[cid, i] = spvec()
    data.added_mass_on[cid] = 0
    if level <= ZERO:
        return
    density = liquid[1]
    g = -model.gravity
    if added_mass != 0:
        data.added_mass_on[cid] = 1
        for i in range(nb):
            data.body_added_inertia[cid, i] = spmat()
    for s in range(model.shape_body.shape[0]):
        m = shape_buoyancy_moments(cid, model, data, s, level)
        if m[0] > ZERO:
            b = model.shape_body[s]
            centre = vec3(m[1], m[2], m[3]) / m[0]
            lift = force_at_point(centre - origin, (density * m[0]) * g)
            data.body_buoyancy[cid, b] = data.body_buoyancy[cid, b] + lift
            if added_mass != 0:
                ia = shape_added_inertia(cid, model, data, s, m[0], centre - origin, density)
                data.body_added_inertia[cid, b] = data.body_added_inertia[cid, b] + ia
    k = -HALF * density * liquid[2] * liquid[3]  # element drag: k A frac max(0, n.v) v
    re_scale = ZERO
    if drag_model == DRAG_REYNOLDS:
        k = -HALF * density * liquid[3]  # element drag: k C_d(Re) A frac max(0, n.v) v
        re_scale = reynolds_scale(density, liquid[2])
    for i in range(nb):
        if data.body_pos[cid, i][1] - model.body_bound_radius[i] < level:
            data.body_drag[cid, i] = k * body_drag_sum(cid, model, data, i, origin, level, drag_model, re_scale)
        data.body_fext[cid, i] = data.body_fext[cid, i] + data.body_drag[cid, i] + data.body_buoyancy[cid, i]
