"""Walking-controller functions against independent references (finite differences, closed forms)."""

import numpy as np
import pytest
import warp as wp

import warpwalk as ww
from support.quaternions import qmul, quat_exp, rotvec
from support.walk_stepper import WalkStepper
from warpwalk.poses import axis_angle_quat, standing_pose
from warpwalk import walk as W
from warpwalk.balls import NO_BALLS, ball_arrays
from warpwalk.controller import PARAM_NAMES
from warpwalk.controller_arrays import load_controller
from warpwalk.dynamics import quat_rotate
from support import controller_probe as P
from warpwalk.kernels.controller import (
    apparent_gravity,
    combiner_weights,
    ipm_step_offset,
    pd_torque,
    swing_blend,
)
from warpwalk.kernels.walk_types import CommandArrays
from warpwalk.launch import launch
from warpwalk.liquid import LiquidSchedule, liquid_arrays
from warpwalk.model import JOINT_NV
from warpwalk.runtime import DEVICE
from warpwalk.schedule import schedule_arrays
from warpwalk.state import State, make_data
from warpwalk.walk_buffers import make_controller_data, make_controller_state, make_metrics

f64 = wp.float64
G = 9.81


@pytest.fixture(scope="module")
def ctrl(model):
    return load_controller(model)


def _rotate(quat, v):
    w, u = quat[..., :1], quat[..., 1:]
    t = 2 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def perturbed(model, q, dof, eps):
    """q moved by eps along velocity DOF ``dof`` (ball joints: child-frame rotation)."""
    q = q.copy()
    ds, qs = model.body_qd_start.numpy(), model.body_q_start.numpy()
    b = int(np.searchsorted(ds, dof, side="right") - 1)
    k, s = dof - ds[b], qs[b]
    if model.joint_types[b] == "ball":
        q[s : s + 4] = qmul(q[s : s + 4], axis_angle_quat(np.eye(3)[k], eps))
    else:
        q[s + k] += eps
    return q


def walking_pose(model, rng):
    """A standing pose with every joint bent a little: a generic configuration."""
    q = standing_pose(model)
    for d in range(6, model.nv):
        q = perturbed(model, q, d, rng.uniform(-0.25, 0.25))
    return q


def run_probe(model, ctrl, q, stage, stance, level=0.0, force=(0.0, 0.0, 0.0), torques=None, params=None, qd=None):
    """Run one controller stage at (q, qd (default 0)); returns (tau (nv,), stance-hip/pelvis vector, joint
    torques (nb, 3), ground normal force per contact point (ncp,))."""
    state = State(model, q[None], None if qd is None else qd[None])
    data = make_data(model, 1)
    cmds = [W.CommandSchedule()]
    cs, cd = make_controller_state(model, ctrl, state, cmds), make_controller_data(model, 1)
    if torques is not None:
        cd.joint_torque.assign(torques[None])
    hip = wp.zeros(1, dtype=wp.vec3d, device=DEVICE)
    arrays = ctrl.candidates(params=params[None] if params is not None else None)
    launch(P.probe_stage, 1, [model.arrays, liquid_arrays([LiquidSchedule.make(level=level)]), ball_arrays([NO_BALLS], [0.0]),
                              arrays, schedule_arrays(cmds, CommandArrays), cs, cd, state.arrays, data, stage, stance,
                              wp.vec3d(*force), hip])  # fmt: skip
    return data.tau.numpy()[0], hip.numpy()[0], cd.joint_torque.numpy()[0], data.contact_normal_force.numpy()[0]


def stance_leg_dofs(model, stance):
    side = "l" if stance == 0 else "r"
    ds = model.body_qd_start.numpy()
    out = []
    for b in ("UpperLeg", "LowerLeg", "Foot", "Toes"):
        i = model.body_index(side + b)
        n = JOINT_NV[model.joint_types[i]]
        out += list(range(ds[i], ds[i] + n))
    return out


@pytest.mark.parametrize("level", [0.0, 0.6])
@pytest.mark.parametrize("stance", [0, 1])
def test_gravity_compensation_is_gradient_of_weight_minus_buoyancy(model, ctrl, stance, level):
    # tau_k = dU/dq_k with U = sum_i m_i g y_i - B_i y_bi (buoyancy B_i at its centre, fixed in body i),
    # for every joint off the stance leg; the stance leg gets none
    q = walking_pose(model, np.random.default_rng(stance))
    q[1] += 0.0 if level == 0 else -0.1
    tau, _, _, _ = run_probe(model, ctrl, q, P.STAGE_GRAVITY, stance, level=level)
    _, _, bf, bt = ww.liquid_wrench(model, q, np.zeros(model.nv), level, 1000.0, 1.0)
    B = bf[0, :, 1]
    safe = np.where(B > 0, B, 1.0)
    lever = np.stack([bt[0, :, 2] / safe, np.zeros(model.nb), -bt[0, :, 0] / safe], -1) * (B > 0)[:, None]
    mass = model.body_mass.numpy()
    fk0 = ww.forward_kinematics(model, q)

    def potential(qq):
        fk = ww.forward_kinematics(model, qq)
        # the buoyancy centre moves with its body: rotate its offset by the change of body orientation
        centres = []
        for i in range(model.nb):
            q_rel = qmul(fk["quat"][0, i], fk0["quat"][0, i] * np.array([1, -1, -1, -1]))
            centres.append(fk["pos"][0, i] + _rotate(q_rel, lever[i]))
        return (mass * G * fk["pos"][0, :, 1]).sum() - (B * np.array(centres)[:, 1]).sum()

    skip = set(stance_leg_dofs(model, stance))
    assert (tau[sorted(skip)] == 0).all() and (tau[:6] == 0).all()
    eps = 1e-6
    for d in range(6, model.nv):
        if d in skip:
            continue
        fd = (potential(perturbed(model, q, d, eps)) - potential(perturbed(model, q, d, -eps))) / (2 * eps)
        assert tau[d] == pytest.approx(fd, rel=1e-6, abs=1e-6), model.dof_names[d]
    if level > 0:
        assert (B > 0).sum() >= 4  # the legs were really immersed


@pytest.mark.parametrize("stance", [0, 1])
def test_drag_compensation_is_minus_the_drag_generalized_force(model, ctrl, stance):
    # tau_k = -(sum_i F_i . dx_i/dq_k + T_i . dtheta_i/dq_k): the joint torques that hold each body's drag
    # (force F_i at its CoM x_i, torque T_i about it), times the compensated fraction, for every joint
    # off the stance leg, by finite differences of the bodies' positions and orientations
    rng = np.random.default_rng(10 + stance)
    q = walking_pose(model, rng)
    q[1] -= 0.1
    qd = rng.normal(0.0, 0.8, model.nv)
    level, k = 1.2, 0.7
    params = ctrl.params.copy()
    params[PARAM_NAMES.index("liquid.drag_compensation")] = 0.0
    base, _, _, _ = run_probe(model, ctrl, q, P.STAGE_GRAVITY, stance, level=level, params=params, qd=qd)
    params[PARAM_NAMES.index("liquid.drag_compensation")] = k
    tau, _, _, _ = run_probe(model, ctrl, q, P.STAGE_GRAVITY, stance, level=level, params=params, qd=qd)
    fd_, td_, _, _ = ww.liquid_wrench(model, q, qd, level, 1000.0, 1.0)
    F, T = fd_[0], td_[0]
    assert np.abs(F).sum() > 10.0  # the moving limbs really feel drag
    skip = set(stance_leg_dofs(model, stance))
    eps = 1e-6
    for d in range(6, model.nv):
        if d in skip:
            assert tau[d] == base[d]
            continue
        fp, fm = (ww.forward_kinematics(model, perturbed(model, q, d, s)) for s in (eps, -eps))
        dx = (fp["pos"][0] - fm["pos"][0]) / (2 * eps)
        dth = rotvec(qmul(fp["quat"][0], fm["quat"][0] * np.array([1, -1, -1, -1]))) / (2 * eps)
        expected = -k * ((F * dx).sum() + (T * dth).sum())
        assert tau[d] - base[d] == pytest.approx(expected, rel=1e-6, abs=1e-6), model.dof_names[d]


@pytest.mark.parametrize("halving, pitch_gain", [(0.0, 0.0), (0.1, 1.0), (0.25, 0.6)])
def test_drag_terms_follow_the_sagittal_drag(ctrl, halving, pitch_gain):
    # step width factor 1 / (1 + s^4), s = |a_z| / (g_eff * liquid.narrowing_drag), and pelvis pitch turn
    # liquid.pelvis_drag_pitch * atan(a_z / g_eff), a_z the drag per unit mass along the character frame's z
    # (its heading about the vertical): the coronal drag does neither
    rng = np.random.default_rng(7)
    n = 64
    yaw = rng.uniform(-np.pi, np.pi, n)
    drag = np.stack([rng.normal(0, 1.5, n), np.zeros(n), rng.normal(0, 1.5, n)], 1)
    drag[:8] = rng.normal(0, 1.5, (8, 1)) * np.stack([np.cos(yaw[:8]), np.zeros(8), -np.sin(yaw[:8])], 1)  # coronal only
    g = rng.uniform(5.0, 9.81, n)
    yaw[8], drag[8] = 0.0, [0.3, 0.0, -g[8] * halving]  # the drag that halves the width
    heading = np.stack([np.zeros(n), np.sin(yaw / 2), np.zeros(n), np.cos(yaw / 2)], 1)  # x y z w
    params = ctrl.params.copy()
    params[PARAM_NAMES.index("liquid.narrowing_drag")] = halving
    params[PARAM_NAMES.index("liquid.pelvis_drag_pitch")] = pitch_gain
    narrowing, pitch = (wp.zeros(n, dtype=f64, device=DEVICE) for _ in range(2))
    args = [ctrl.candidates(params=params[None]), wp.array(heading, dtype=wp.quatd, device=DEVICE),
            wp.array(drag, dtype=wp.vec3d, device=DEVICE), wp.array(g, dtype=f64, device=DEVICE), narrowing, pitch]  # fmt: skip
    wp.launch(P.probe_drag_terms, dim=n, inputs=args, device=DEVICE)
    forward = np.stack([np.sin(yaw), np.zeros(n), np.cos(yaw)], 1)  # the character frame's z in the world
    a_z = (drag * forward).sum(1)
    expected = np.ones(n) if halving == 0 else 1.0 / (1.0 + (np.abs(a_z) / (g * halving)) ** 4)
    np.testing.assert_allclose(narrowing.numpy(), expected, rtol=1e-12)
    np.testing.assert_allclose(pitch.numpy(), pitch_gain * np.arctan(a_z / g), rtol=1e-12, atol=1e-15)
    if halving > 0:
        assert np.all(narrowing.numpy()[:8] == 1.0) and narrowing.numpy()[8] == pytest.approx(0.5, rel=1e-12)
        assert narrowing.numpy().min() < 0.1  # the cases reach narrow steps
        assert np.all(np.abs(pitch.numpy()[:8]) < 1e-15) and pitch.numpy()[8] < -0.02  # back, against the drag


def test_virtual_force_is_weighted_chain_jacobian(model, ctrl):
    # tau_k = d(F . W)/dq_k with the stance foot held still, W = P_4 + (1/M) sum_i (P_{i-1} - P_i) M_i
    stance, force = 0, np.array([30.0, 0.0, 45.0])
    q = walking_pose(model, np.random.default_rng(7))
    params = ctrl.params.copy()
    params[PARAM_NAMES.index("virtual_force.max_ankle_torque")] = 1e9
    tau, hip, _, _ = run_probe(model, ctrl, q, P.STAGE_VIRTUAL_FORCE, stance, force=tuple(force), params=params)
    names = ["torso", "pelvis", "lUpperLeg", "lLowerLeg", "lFoot"]
    idx = [model.body_index(n) for n in names]
    mass = model.body_mass.numpy()
    par, ap = model.body_parent.numpy(), model.body_anchor_parent.numpy()

    def chain_point(qq):
        fk = ww.forward_kinematics(model, qq)
        pos, quat = fk["pos"][0], fk["quat"][0]
        anchors = [pos[par[b]] + _rotate(quat[par[b]], ap[b]) for b in (idx[0], idx[2], idx[3], idx[4])]
        pts = [pos[idx[0]], *anchors]  # P_0 torso CoM, P_1 back, P_2 hip, P_3 knee, P_4 ankle
        members = mass[[idx[0], idx[1], idx[2], idx[3]]]
        w = pts[4] + sum((pts[i - 1] - pts[i]) * members[i - 1] for i in range(1, 5)) / members.sum()
        foot = idx[4]
        return _rotate(quat[foot] * np.array([1, -1, -1, -1]), w - pos[foot])  # in the stance foot's frame

    fk = ww.forward_kinematics(model, q)
    foot_rot = fk["quat"][0, idx[4]]
    ds = model.body_qd_start.numpy()
    dofs = list(range(ds[idx[0]], ds[idx[0]] + 3)) + stance_leg_dofs(model, stance)[:6]
    hip_dofs = list(range(ds[idx[2]], ds[idx[2]] + 3))
    thigh_rot = fk["quat"][0, idx[2]]
    eps = 1e-6
    for d in dofs:
        fd = force @ _rotate(foot_rot, (chain_point(perturbed(model, q, d, eps)) - chain_point(perturbed(model, q, d, -eps))) / (2 * eps))
        got = _rotate(thigh_rot, np.eye(3)[d - hip_dofs[0]]) @ hip if d in hip_dofs else tau[d]
        assert got == pytest.approx(fd, rel=1e-6, abs=1e-7), model.dof_names[d]


@pytest.mark.parametrize("sink", [0.0, 0.004], ids=["feet-in-air", "both-feet-loaded"])
def test_stance_hip_rule_gives_pelvis_its_pd_torque(model, ctrl, sink):
    """Net torque on the pelvis from its joints (each applies -T to it) = the pelvis PD torque; the
    makeup torque goes to the stance and swing hips in the ratio of the feet's ground forces
    (all to the stance hip when no foot touches)."""
    rng = np.random.default_rng(3)
    q = walking_pose(model, rng)
    if sink:  # standing, pressed into the ground, turned from the heading: both feet bear load
        q = standing_pose(model)
        q[1] -= sink
        q[3:7] = qmul(axis_angle_quat([0.0, 1.0, 0.0], 0.1), q[3:7])
    else:
        q[1] += 0.3
    torques = np.random.default_rng(4).normal(size=(model.nb, 3)) * 20
    params = ctrl.params.copy()
    params[PARAM_NAMES.index("stance_hip.damping")] = 0.0
    params[PARAM_NAMES.index("stance_hip.max_twist")] = 1e9
    contact_body = model.contact_body.numpy()
    for stance in (0, 1):
        _, t_pelvis, after, fn = run_probe(model, ctrl, q, P.STAGE_STANCE_HIP, stance, torques=torques, params=params)
        children = [i for i in range(model.nb) if model.body_parent.numpy()[i] == 0]
        np.testing.assert_allclose(-after[children].sum(0), t_pelvis, atol=1e-9)
        assert np.abs(t_pelvis).max() > 1.0  # the tilted pelvis really asks for a torque
        sides = ("l", "r") if stance == 0 else ("r", "l")
        hips = [model.body_index(f"{s}UpperLeg") for s in sides]
        feet = [[model.body_index(f"{s}Foot"), model.body_index(f"{s}Toes")] for s in sides]
        load = [fn[np.isin(contact_body, f)].sum() for f in feet]
        ratio = load[0] / sum(load) if sum(load) > 0 else 1.0
        assert (0.2 < ratio < 0.8) if sink else ratio == 1.0
        makeup = -t_pelvis - torques[children].sum(0)
        np.testing.assert_allclose(after[hips[0]] - torques[hips[0]], ratio * makeup, atol=1e-9)
        np.testing.assert_allclose(after[hips[1]] - torques[hips[1]], (1 - ratio) * makeup, atol=1e-9)
        other = [i for i in range(1, model.nb) if i not in hips]
        np.testing.assert_array_equal(after[other], torques[other])  # only the hips change


def test_stance_hip_damping_and_twist_bound(model, ctrl):
    """On top of the SIMBICON torque: Cartwheel's damping c |w| w (w: pelvis minus thigh angular
    velocity, its direction kept and its size capped at max_velocity in the vector, not in |w|), then
    the twist part (thigh y axis) bounded by max_twist."""
    rng = np.random.default_rng(5)
    q = walking_pose(model, rng)
    q[1] += 0.3
    qd = rng.normal(size=model.nv) * 5.0
    torques = np.random.default_rng(6).normal(size=(model.nb, 3)) * 20
    hip = model.body_index("lUpperLeg")  # stance hip at left stance
    fk = ww.forward_kinematics(model, q, qd)
    w = fk["omega"][0, 0] - fk["omega"][0, hip]
    w_rot = fk["quat"][0, hip]  # thigh orientation (w, x, y, z)

    def hip_torque(damping, max_twist):
        params = ctrl.params.copy()
        params[PARAM_NAMES.index("stance_hip.damping")] = damping
        params[PARAM_NAMES.index("stance_hip.max_twist")] = max_twist
        return run_probe(model, ctrl, q, P.STAGE_STANCE_HIP, 0, torques=torques, params=params, qd=qd)[2][hip]

    plain = hip_torque(0.0, 1e9)
    speed, vmax = np.linalg.norm(w), ctrl.config.stance_hip.max_velocity
    assert speed > vmax  # the cap is exercised
    np.testing.assert_allclose(hip_torque(40.0, 1e9) - plain, 40.0 * speed * w * vmax / speed, rtol=1e-10, atol=1e-9)
    conj = w_rot * np.array([1, -1, -1, -1])
    local = quat_rotate(conj, plain)
    assert abs(local[1]) > 2.0
    bounded = quat_rotate(w_rot, np.array([local[0], np.clip(local[1], -2.0, 2.0), local[2]]))
    np.testing.assert_allclose(hip_torque(0.0, 2.0), bounded, rtol=1e-10, atol=1e-9)


def _leg_ik(model, hip, targets, normal=(1.0, 0.0, 0.0)):
    th, sh, ft = model.body_index("rUpperLeg"), model.body_index("rLowerLeg"), model.body_index("rFoot")
    n = len(targets)
    rot, ang = wp.zeros(n, dtype=wp.quatd, device=DEVICE), wp.zeros(n, dtype=wp.float64, device=DEVICE)
    vec = [wp.array(np.tile(x, (n, 1)) if np.ndim(x) == 1 else x, dtype=wp.vec3d, device=DEVICE) for x in (hip, targets, normal)]
    wp.launch(P.probe_leg_ik, dim=n, inputs=[model.arrays, th, sh, ft, *vec, rot, ang], device=DEVICE)
    return rot.numpy()[:, [3, 0, 1, 2]], ang.numpy()


def _ankle_after_ik(model, q, rot, angle):
    th, sh, ft = model.body_index("rUpperLeg"), model.body_index("rLowerLeg"), model.body_index("rFoot")
    qs = model.body_q_start.numpy()
    qq = q.copy()
    qq[qs[th] : qs[th] + 4] = qmul(q[3:7] * np.array([1, -1, -1, -1]), rot)  # thigh relative to the pelvis
    qq[qs[sh]] = angle
    fk = ww.forward_kinematics(model, qq)
    return fk["pos"][0, sh] + _rotate(fk["quat"][0, sh], model.body_anchor_parent.numpy()[ft])


def test_leg_ik_reaches_targets_and_clamps(model):
    q = standing_pose(model)
    fk = ww.forward_kinematics(model, q)
    th = model.body_index("rUpperLeg")
    hip = fk["pos"][0, 0] + _rotate(fk["quat"][0, 0], model.body_anchor_parent.numpy()[th])
    rng = np.random.default_rng(5)
    reach = 0.47 + np.linalg.norm([0.46, 0.01])
    dirs = rng.normal(size=(20, 3)) * [0.3, 0.2, 0.4] + [0, -1, 0]
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    targets = hip + dirs * rng.uniform(0.35, 0.9, (20, 1))
    rot, ang = _leg_ik(model, hip, targets)
    for i in range(20):
        assert np.linalg.norm(_ankle_after_ik(model, q, rot[i], ang[i]) - targets[i]) < 1e-9
        assert ang[i] > 0  # the knee bends forward
    far = hip + dirs[:5] * 1.5 * reach
    rot, ang = _leg_ik(model, hip, far)
    for i in range(5):
        ankle = _ankle_after_ik(model, q, rot[i], ang[i])
        assert np.linalg.norm(ankle - hip) == pytest.approx(0.993 * reach, rel=1e-6)
        np.testing.assert_allclose((ankle - hip) / np.linalg.norm(ankle - hip), dirs[i], atol=1e-9)


def _curve(phases, values, query):
    k = len(phases)
    pw = wp.array(np.asarray(phases, float)[None, None], dtype=wp.float64, device=DEVICE)
    vw = wp.array(np.asarray(values, float)[None, None], dtype=wp.float64, device=DEVICE)
    out = wp.zeros(len(query), dtype=wp.float64, device=DEVICE)
    wp.launch(P.probe_curve, dim=len(query), inputs=[pw, vw, k, wp.array(np.asarray(query, float), dtype=wp.float64,
                                                                         device=DEVICE), out], device=DEVICE)  # fmt: skip
    return out.numpy()


def test_catmull_rom_interpolates_and_is_c1():
    rng = np.random.default_rng(6)
    phases = np.array([0.1, 0.3, 0.45, 0.6, 0.8, 0.9]) + rng.uniform(-0.02, 0.02, 6)  # non-uniform spacing
    values = rng.normal(size=6)
    np.testing.assert_allclose(_curve(phases, values, phases), values, atol=1e-14)
    np.testing.assert_allclose(_curve(phases, values, [0.0, 0.01, 0.99, 1.0]), [values[0]] * 2 + [values[-1]] * 2)
    h = 1e-7  # the one-sided difference errs by about h |f''| / 2 < 1e-4 here
    for p in phases[1:-1]:  # one-sided slopes agree at interior knots; curvature may jump (C1, not C2)
        left = (_curve(phases, values, [p])[0] - _curve(phases, values, [p - h])[0]) / h
        right = (_curve(phases, values, [p + h])[0] - _curve(phases, values, [p])[0]) / h
        assert left == pytest.approx(right, abs=1e-4)
    assert _curve([0.3], [1.5], [0.0, 0.7])[0] == 1.5  # a single knot is a constant


@pytest.mark.parametrize("v", [0.1, 0.5, 1.0, 2.0])
@pytest.mark.parametrize("h", [0.6, 1.0])
def test_ipm_step_offset_conserves_pendulum_energy(v, h):
    # the pendulum that comes to rest upright: 1/2 v^2 + g h = g L with L = sqrt(h^2 + d^2)
    d = float(ipm_step_offset(f64(v), f64(h), f64(G)))
    assert 0.5 * v * v + G * h == pytest.approx(G * np.hypot(h, d), rel=1e-12)
    assert float(ipm_step_offset(f64(-v), f64(h), f64(G))) == pytest.approx(-d)


def test_apparent_gravity_is_weight_minus_buoyancy_per_mass():
    m = 70.0
    assert float(apparent_gravity(f64(G), f64(0.0), f64(m))) == G
    assert float(apparent_gravity(f64(G), f64(223.0), f64(m))) == pytest.approx(G - 223.0 / m, rel=1e-15)
    assert float(apparent_gravity(f64(G), f64(m * G), f64(m))) == pytest.approx(0.2 * G)  # floating: floored


def test_combiner_weights():
    w = lambda vd, a, b: np.array(combiner_weights(f64(vd), f64(a), f64(b)))  # noqa: E731
    np.testing.assert_allclose(w(0.3, 0.3, 0.7), [1.0, 0.0])  # f = f1 at Vd = V1 (the seed prints them swapped)
    np.testing.assert_allclose(w(0.7, 0.3, 0.7), [0.0, 1.0])
    np.testing.assert_allclose(w(0.5, 0.3, 0.7), [0.5, 0.5])
    for vd in (0.35, 0.45, 0.6):
        a = w(vd, 0.3, 0.7)
        assert a.sum() == pytest.approx(1.0) and a[0] > 0 and a[1] > 0
        np.testing.assert_allclose(w(vd, 0.7, 0.3), a[::-1])  # symmetric in the two sets
        assert (a[0] > a[1]) == (abs(vd - 0.3) < abs(vd - 0.7))  # the nearer set weighs more
        expected = (vd - 0.7) ** 2 / ((vd - 0.3) ** 2 + (vd - 0.7) ** 2)
        assert a[0] == pytest.approx(expected)
    np.testing.assert_allclose(w(0.1, 0.3, 0.7), [1.0, 0.0])  # nearest outside the range
    np.testing.assert_allclose(w(1.2, 0.3, 0.7), [0.0, 1.0])


class Learner:
    """Drive end_of_step_learning with synthetic per-knot observations (one candidate)."""

    def __init__(self, model, ctrl, speed=0.7):
        self.state = State(model, model.q_rest[None])
        self.cmds = [W.CommandSchedule.make(speed=speed)]
        self.cs = make_controller_state(model, ctrl, self.state, self.cmds)
        self.metrics = make_metrics(1)
        self.args = [ctrl.arrays, schedule_arrays(self.cmds, CommandArrays), self.cs, self.metrics]
        self.speed = speed

    def step(self, sagittal_multiplier, coronal=None, mean_speed=None):
        obs = np.zeros((1, 20))
        obs[0, :10] = np.asarray(sagittal_multiplier) * self.speed
        obs[0, 10:] = 0.0 if coronal is None else coronal
        self.cs.obs_sum.assign(obs)
        self.cs.obs_count.assign(np.ones((1, 10)))
        dur = 0.6
        self.cs.step_duration.assign(np.array([dur]))
        self.cs.step_speed_sum.assign(np.array([(self.speed if mean_speed is None else mean_speed) * dur]))
        launch(P.probe_learning, 1, [*self.args, 1])  # a step inside the metrics window

    @property
    def curve(self):
        return self.cs.curve_sagittal.numpy()[0]


def test_velocity_curve_update_is_bounded_and_rescaled(model, ctrl):
    lr = Learner(model, ctrl)
    k = np.arange(10)
    shape = 1.0 + 0.3 * np.sin(2 * np.pi * k / 9)  # mean 1 over the knots: no rescaling
    lr.step(shape)
    var = np.abs(shape - 1.0).sum() / 20  # mean variation over sagittal + coronal knots
    np.testing.assert_allclose(lr.curve - 1.0, np.clip(shape - 1.0, -var, var), atol=1e-12)
    assert lr.cs.unstable.numpy()[0] == 0


def learning_rule(curve, obs_multiplier, coronal_curve, coronal_obs, vd, vc, prev_coronal):
    """numpy statement of SPEC 6.10 (stable step): move each knot toward its observation by at most
    the mean variation, rescale the sagittal curve by desired / observed mean, shift the coronal one."""
    var = (np.abs(obs_multiplier - curve).sum() + np.abs(coronal_obs - coronal_curve).sum()) / 20
    curve = curve + np.clip(obs_multiplier - curve, -var, var)
    curve = curve * (1.0 / obs_multiplier.mean())
    coronal = coronal_curve + np.clip(coronal_obs - coronal_curve, -var, var)
    return curve, coronal + vc - 0.5 * (coronal_obs.mean() + prev_coronal), var


def test_velocity_curve_follows_the_rule_and_converges(model, ctrl):
    # a walker whose speed over the step has a fixed shape: the curve converges to a fixed point,
    # step by step as the numpy statement of the rule predicts
    lr = Learner(model, ctrl)
    k = np.arange(10)
    observed = 1.1 + 0.2 * np.cos(2 * np.pi * k / 9)
    curve, coronal, prev = np.ones(10), np.zeros(10), 0.0
    for _ in range(40):
        lr.step(observed)
        curve, coronal, var = learning_rule(curve, observed, coronal, np.zeros(10), 1.0, 0.0, prev)
        np.testing.assert_allclose(lr.curve, curve, atol=1e-12)
        assert lr.cs.unstable.numpy()[0] == 0
    before = lr.curve.copy()
    lr.step(observed)
    assert np.abs(lr.curve - before).max() < 1e-9  # converged: the rule has reached its fixed point
    assert np.abs(lr.curve - 1.0).max() > 0.01  # ... and it has learned something


def test_unstable_steps_reset_the_curves(model, ctrl):
    lr = Learner(model, ctrl)
    lr.step(np.full(10, 1.1))
    assert not np.allclose(lr.curve, 1.0)
    wild = np.where(np.arange(10) % 2 == 0, 3.0, -1.0)  # variation far above the threshold
    for n in range(1, 7):
        lr.step(wild)
        assert lr.cs.unstable.numpy()[0] == 1
        if n <= 5:
            assert not np.allclose(lr.curve, 1.0)
    np.testing.assert_allclose(lr.curve, 1.0)  # more than 5 unstable in a row: back to V_d
    assert lr.metrics.unstable_steps.numpy()[0] == 6


def test_instability_threshold_is_high_until_five_stable_steps_in_a_row(model, ctrl):
    """walk.toml: threshold_start 0.8 until 5 stable steps in a row (at the start and again after
    every unstable step), then threshold 0.4. Each step here varies by 0.6 from the curves."""
    lr = Learner(model, ctrl)
    stance = lr.cs.stance.numpy()[0]

    def step_varying(var, sign):
        # sagittal knots +-2 var off the curve, the coronal curve met: mean variation var over the 20 knots
        coronal = lr.cs.curve_coronal.numpy()[0, 10 * stance : 10 * stance + 10]
        lr.step(lr.curve + sign * np.where(np.arange(10) % 2 == 0, 2 * var, -2 * var), coronal=coronal)
        return int(lr.cs.unstable.numpy()[0])

    outcomes = [step_varying(0.6, (-1) ** n) for n in range(13)]
    # stable x5 (threshold 0.8), unstable (0.4), stable x5 (0.8 is back), unstable, stable
    assert outcomes == [0] * 5 + [1] + [0] * 5 + [1, 0]
    assert step_varying(0.3, 1) == 0 and step_varying(0.85, 1) == 1  # 2 stable in a row: 0.8 applies


def test_ipm_offset_is_bounded(model, ctrl):
    lr, bound = Learner(model, ctrl), ctrl.config.learning.delta_max
    for _ in range(50):
        lr.step(np.ones(10), mean_speed=0.0)  # far too slow, every step
    assert lr.cs.delta.numpy()[0] == pytest.approx(-bound)
    for _ in range(100):
        lr.step(np.ones(10), mean_speed=3.0)
    assert lr.cs.delta.numpy()[0] == pytest.approx(bound)


def test_ipm_offset_follows_a_rate_bounded_pd_on_the_step_speed_error(model, ctrl):
    # numpy statement of the update: Delta -= kp e + kd (e - e_prev), each change within +-delta_rate,
    # Delta within +-delta_max; e = V_d - the step's mean speed
    lr, cfg = Learner(model, ctrl), ctrl.config.learning
    speeds = [0.0, 0.1, 0.35, 0.6, 0.69, 0.75, 0.9, 1.4, 0.72, 0.7, 0.2]
    delta, prev, changes = 0.0, 0.0, []
    for v in speeds:
        lr.step(np.ones(10), mean_speed=v)
        e = lr.speed - v
        change = np.clip(-cfg.delta_kp * e - cfg.delta_kd * (e - prev), -cfg.delta_rate, cfg.delta_rate)
        delta, prev = float(np.clip(delta + change, -cfg.delta_max, cfg.delta_max)), e
        changes.append(abs(change) == cfg.delta_rate)
        assert lr.cs.delta.numpy()[0] == pytest.approx(delta, abs=1e-15)
    assert 0 < sum(changes) < len(speeds)  # both sides of the rate bound were exercised


def test_standing_still_the_variation_is_the_coronal_curves(model, ctrl):
    # at V_d = 0 the sagittal curve (multipliers of V_d) is not learned: the mean variation is the
    # coronal curve's alone, over its 10 knots
    lr = Learner(model, ctrl, speed=0.0)
    k = np.arange(10)
    coronal = 0.3 * np.sin(2 * np.pi * k / 9)  # mean 0: no shift
    lr.step(np.ones(10), coronal=coronal)
    var = np.abs(coronal).mean()
    stance = lr.cs.stance.numpy()[0]
    learned = lr.cs.curve_coronal.numpy()[0, 10 * stance : 10 * stance + 10]
    np.testing.assert_allclose(learned, np.clip(coronal, -var, var), atol=1e-12)
    np.testing.assert_allclose(lr.curve, 1.0)  # the sagittal curve untouched


def test_swing_blend_starts_at_the_start_and_lands_without_speed():
    """P_f = (1 - s) p_init + s p_target, s = 1 - (1 - phi)^2: from the start at phi = 0, at the target
    at phi = 1 with ds/dphi = 0 there (the foot lands without horizontal speed), twice the mean rate at 0."""
    start, target = np.array([0.1, 0.05, -0.2]), np.array([-0.05, 0.0, 0.35])
    blend = lambda phi: np.array(swing_blend(f64(phi), wp.vec3d(*start), wp.vec3d(*target)))  # noqa: E731
    np.testing.assert_allclose(blend(0.0), start, atol=1e-15)
    np.testing.assert_allclose(blend(1.0), target, atol=1e-15)
    for phi in (0.2, 0.5, 0.9):
        s = 1 - (1 - phi) ** 2
        np.testing.assert_allclose(blend(phi), (1 - s) * start + s * target, atol=1e-15)
    h = 1e-6
    np.testing.assert_allclose((blend(1.0) - blend(1.0 - h)) / h, 0.0, atol=1e-5)
    np.testing.assert_allclose((blend(h) - blend(0.0)) / h, 2 * (target - start), rtol=1e-5)


def test_pd_torque_is_minus_the_gradient_of_its_spring_energy():
    """PD toward a target orientation (frame = world): the kp part is minus the gradient of
    U = kp/2 |rotvec(q^-1 q_target)|^2 for world rotations of the child (finite differences); the kd
    part drives the relative angular velocity toward its target."""
    rng = np.random.default_rng(3)
    kp, kd = 300.0, 30.0

    def unit(v):
        return v / np.linalg.norm(v)

    def energy(q, target):  # (w, x, y, z)
        return 0.5 * kp * (np.linalg.norm(rotvec(qmul(q * [1, -1, -1, -1], target)))) ** 2

    def warp_quat(q):
        return wp.quatd(*q[[1, 2, 3, 0]])

    checked = 0
    while checked < 10:
        q, target = unit(rng.normal(size=4)), unit(rng.normal(size=4))
        if abs(qmul(q * [1, -1, -1, -1], target)[0]) < 0.2:  # keep the error below ~2.7 rad (away from pi)
            continue
        checked += 1
        w, w_target = rng.normal(size=3), rng.normal(size=3)
        tq = lambda ww, wt: np.array(pd_torque(warp_quat(q), warp_quat(q), warp_quat(target), wp.vec3d(*ww),  # noqa: E731
                                               wp.vec3d(*wt), f64(kp), f64(kd)))  # fmt: skip
        spring = tq(np.zeros(3), np.zeros(3))
        h = 1e-6
        grad = [(energy(qmul(quat_exp(h * e), q), target) - energy(qmul(quat_exp(-h * e), q), target)) / (2 * h)
                for e in np.eye(3)]  # fmt: skip
        np.testing.assert_allclose(spring, -np.array(grad), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(tq(w, w_target) - spring, kd * (w_target - w), rtol=1e-12, atol=1e-12)


def test_stance_swaps_on_swing_foot_contact_after_half_a_step(model, ctrl):
    """SPEC 6.1 as stated in the README: the stance swaps at a control step iff the phase before it
    was past 0.5 and the swing foot (and toes) had more than 20 N of ground force, or the phase had
    reached 1; the new step starts at phase dt / T. Checked at every control step of 3 s of walking."""
    walker = WalkStepper(model, ctrl, [W.CommandSchedule.make(speed=0.7)], LiquidSchedule.make(level=0.0))
    cb, names = model.contact_body.numpy(), model.body_names
    feet = [np.isin(cb, [names.index(f"{s}Foot"), names.index(f"{s}Toes")]) for s in "lr"]  # contact points per side
    step_time = float(ctrl.params[PARAM_NAMES.index("step_time")])
    phase, stance, swaps = walker.cs.phase.numpy()[0], walker.cs.stance.numpy()[0], 0
    for _ in range(int(3.0 / model.timestep)):
        walker.step()
        swing_force = walker.data.contact_normal_force.numpy()[0][feet[1 - stance]].sum()
        new_stance, new_phase = walker.cs.stance.numpy()[0], walker.cs.phase.numpy()[0]
        expected = (phase > 0.5 and swing_force > 20.0) or phase >= 1.0
        assert (new_stance != stance) == expected, (phase, swing_force)
        if expected:
            assert new_phase == pytest.approx(model.timestep / step_time, rel=1e-12)
            swaps += 1
        phase, stance = new_phase, new_stance
    assert swaps >= 4  # a step about every 0.54 s


def test_targets_compose_components_in_order_and_mirror_by_stance(model, ctrl):
    """compute_targets at the first control step (phase 0, left stance): the swing shoulder's target
    is R_x(0.25) R_z(1.5) R_x(0.4) (walk.toml: its components in file order, the z one negated at left
    stance: -1.5 -> 1.5), on the right upper arm; the stance shoulder's mirrors it on the left arm."""
    walker = WalkStepper(model, ctrl, [W.CommandSchedule.make(speed=0.7)], LiquidSchedule.make(level=0.0))
    walker.step()
    target = walker.cdata.body_target.numpy()[0][:, [3, 0, 1, 2]]  # Warp (x, y, z, w) -> (w, x, y, z)
    rot = axis_angle_quat
    x, z = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    swing = qmul(rot(x, 0.25), qmul(rot(z, 1.5), rot(x, 0.4)))
    stance = qmul(rot(x, -0.25), qmul(rot(z, -1.5), rot(x, 0.4)))  # STANCE_Shoulder: z +1.5 reversed at left stance
    for body, expected in (("rUpperArm", swing), ("lUpperArm", stance)):
        got = target[model.body_index(body)]
        assert min(np.abs(got - expected).max(), np.abs(got + expected).max()) < 1e-12, body


def test_torque_demand_is_the_largest_asked_torque_over_its_limit(ctrl):
    """cd.demand = max_k |tau_k| / tau_max_k over the actuated DOFs, from the torques the controller asks
    for: on a character whose limits never clamp and without joint-limit torques, data.tau after the step
    is exactly what was asked; the metrics integrate it, and the time above 1, over the walk."""
    model = ww.load_character()  # a private model: its limits are changed below
    tmax = model.dof_tau_max.numpy().copy()  # CPU arrays share memory with numpy
    model.dof_tau_max.assign(tmax * 1e6)
    model.arrays.limit_stiffness, model.arrays.limit_damping = 0.0, 0.0
    walker = WalkStepper(model, ctrl, [W.CommandSchedule.make(speed=0.7)], LiquidSchedule.make(level=0.5))
    expected_sum, dt = 0.0, model.timestep
    for _ in range(400):
        walker.step()
        tau = walker.data.tau.numpy()[0, 6:]
        demand = walker.cdata.demand.numpy()[0]
        assert demand == np.max(np.abs(tau) / (tmax[6:] * 1e6))
        expected_sum += demand * dt
    m = walker.metrics
    assert m.torque_demand.numpy()[0] == pytest.approx(expected_sum, rel=1e-12)
    assert m.saturated_time.numpy()[0] == 0.0  # a million times the limits: never above


def test_saturated_time_counts_the_steps_above_the_limits(ctrl):
    model = ww.load_character()  # a private model with weaker actuators, so that some steps ask for more
    model.dof_tau_max.assign(model.dof_tau_max.numpy() * 0.2)
    walker = WalkStepper(model, ctrl, [W.CommandSchedule.make(speed=0.7)], LiquidSchedule.make(level=0.5))
    above = 0
    for _ in range(1200):
        walker.step()
        above += walker.cdata.demand.numpy()[0] > 1.0
    assert 0 < above < 1200
    assert walker.metrics.saturated_time.numpy()[0] == pytest.approx(above * model.timestep, rel=1e-9)
