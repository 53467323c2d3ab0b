"""Ground contact: contact spheres of the character against the plane y = 0.

Every collision shape is reduced to contact spheres in its body frame:
a sphere is one, a capsule its two end spheres, a box its corner and edge
points (radius 0). The contact point is the sphere's lowest point.

Normal: penalty spring-damper F_n = max(0, k_n d - c_n v_n), d = depth [m],
v_n = normal velocity [m/s]; it never pulls.
Tangential: an anchored spring-damper. Each point in contact keeps its
extension u = p - anchor (tangent plane), integrated from the velocity of the
body's material point at the contact (so a rolling sphere does not stretch
it): F_t = -k_t u - c_t v_t. While |F_t| <= mu F_n the point sticks; beyond,
F_t is clamped onto the cone and the anchor follows (u is reset so the spring
gives exactly the clamped force): Coulomb sliding. The anchor's travel is
summed per point in ``contact_slide`` [m], weighted by min(1, F_n / slide_load) so a
point that only brushes the ground (a flapping toe) does not count as a sliding foot.
"""

import warp as wp

from .spatial import ONE, ZERO, f64, force_at_point, point_velocity, vec3
from .types import DataArrays, ModelArrays, StateArrays

wp.set_module_options({"enable_backward": False})


@wp.func
def eval_ground_contacts(cid: int, model: ModelArrays, state: StateArrays, data: DataArrays, origin: vec3):
    """Add ground contact forces of candidate ``cid`` to data.body_fext (spatial, about o).

    Reads the kinematics in ``data``; updates state.contact_disp and
    state.contact_slide; writes data.contact_normal_force [N]. Bodies whose
    bounding sphere is above the ground skip their points; the others test
    each point's height in the body frame before computing its motion.
    """
    up = vec3(ZERO, f64(1.0), ZERO)
    dt = model.timestep
    for b in range(model.body_parent.shape[0]):
        j = model.body_contact_start[b]
        j_end = j + model.body_contact_count[b]
        pos = data.body_pos[cid, b]
        rot = data.body_rot[cid, b]
        near = pos[1] < model.body_bound_radius[b]
        up_b = up
        if near:
            up_b = wp.quat_rotate_inv(rot, up)
        while j < j_end:
            u = vec3(ZERO, ZERO, ZERO)
            fn = ZERO
            if near and pos[1] + wp.dot(up_b, model.contact_pos[j]) < model.contact_radius[j]:
                p = pos + wp.quat_rotate(rot, model.contact_pos[j]) - model.contact_radius[j] * up
                depth = -p[1]
                v = point_velocity(data.body_twist[cid, b], p - origin)
                fn = wp.max(model.contact_kn * depth - model.contact_cn * v[1], ZERO)
                vt = vec3(v[0], ZERO, v[2])
                u = state.contact_disp[cid, j] + vt * dt
                ft = -model.contact_kt * u - model.contact_ct * vt
                cone = model.contact_mu[j] * fn
                mag = wp.length(ft)
                if mag > cone:
                    ft = ft * (cone / mag)
                    u_slid = -(ft + model.contact_ct * vt) / model.contact_kt
                    weight = wp.min(ONE, fn / model.contact_slide_load)
                    state.contact_slide[cid, j] = state.contact_slide[cid, j] + weight * wp.length(u_slid - u)
                    u = u_slid
                data.body_fext[cid, b] = data.body_fext[cid, b] + force_at_point(p - origin, ft + fn * up)
            state.contact_disp[cid, j] = u
            data.contact_normal_force[cid, j] = fn
            j += 1
