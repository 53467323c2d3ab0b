"""Probe: several candidates per Warp thread as the lanes of Warp vector types (register-resident lanes).

Three kernels, each checked bit-identical to its one-candidate-per-thread form, one launch thread,
process CPU time per candidate (best of 3):

- chain: a dependent 6x6 float64 chain y = M x + b, x = y / (1 + 1e-3 |y_0|), kept in registers
  (the shape of ../shared/probes/lanes_probe.py, whose interleaved form gave 2.25x);
- hinge: the ABA reverse step of a hinge (u = I^A S, D = S^T u, W = u / D, I^A - W u^T, p^A + W g
  + I^a c) for 15 bodies, the articulated inertias read from and written to arrays as in eval_aba;
- drag: body_drag_sum's element sums (kernels/liquid.py, the seed's model; the capsules' rings left out) for the Bip's bodies in
  a standing pose with random velocities, the lanes' sums in one clang vector-extension loop per
  element group wholly below the level (kernels' func_native), other groups per lane.

Lanes are ``wp.types.vector(L, float64)`` per scalar; lane-parallel matrices are
``wp.types.matrix((rows, L), float64)``, one row per scalar. Run: python benchmarks/lanes_vector.py
[--lanes 4] [--candidates 1024]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import warp as wp
from lanes_aba import lanes_module

SOURCE = '''
import warp as wp
from warpwalk.kernels.drag import element_immersion
from warpwalk.kernels.liquid import body_drag_sum
from warpwalk.kernels.spatial import ONE, ZERO, f64, point_velocity, spatial_vector, spmat, spvec, sub_outer6, vec3
from warpwalk.kernels.types import DataArrays, ModelArrays

wp.set_module_options({"enable_backward": False})
L = @L@
LANES = wp.constant(L)
LV = wp.types.vector(length=L, dtype=f64)
LB = wp.types.vector(length=L, dtype=wp.int32)
LM3 = wp.types.matrix(shape=(3, L), dtype=f64)
LM6 = wp.types.matrix(shape=(6, L), dtype=f64)
LM10 = wp.types.matrix(shape=(10, L), dtype=f64)
LM36 = wp.types.matrix(shape=(36, L), dtype=f64)
V10 = wp.types.vector(length=10, dtype=f64)
NB = wp.constant(15)


@wp.func
def chain_step(m: spmat, x: spvec, b: spvec) -> spvec:
    y = m * x + b
    return y / (ONE + wp.abs(y[0]) * f64(1.0e-3))


@wp.kernel
def chain_one(ms: wp.array(dtype=spmat), xs: wp.array(dtype=spvec), b: spvec, steps: int):
    i = wp.tid()
    m = ms[i]
    x = xs[i]
    for k in range(steps):
        x = chain_step(m, x, b)
    xs[i] = x


@wp.func
def lane_matvec(m: LM36, v: LM6) -> LM6:
    """Lanes of spmat * spvec in Warp's order (r = col_0 v_0, r += col_c v_c)."""
    out = LM6()
    for r in range(6):
        acc = wp.cw_mul(m[r * 6], v[0])
        for c in range(1, 6):
            acc = acc + wp.cw_mul(m[r * 6 + c], v[c])
        out[r] = acc
    return out


@wp.func
def lane_dot(a: LM6, b: LM6) -> LV:
    """Lanes of wp.dot of two spvec (ret = 0, ret += a_k b_k)."""
    acc = LV()
    for k in range(6):
        acc = acc + wp.cw_mul(a[k], b[k])
    return acc


@wp.kernel
def chain_lanes(ms: wp.array(dtype=LM36), xs: wp.array(dtype=LM6), b: spvec, steps: int):
    t = wp.tid()
    m = ms[t]
    x = xs[t]
    for k in range(steps):
        y = lane_matvec(m, x)
        for r in range(6):
            y[r] = y[r] + LV(b[r])
        d = LV()
        for l in range(LANES):
            d[l] = ONE + wp.abs(y[0, l]) * f64(1.0e-3)
        for r in range(6):
            x[r] = wp.cw_div(y[r], d)
    xs[t] = x


@wp.func
def hinge_step(ia: spmat, pa: spvec, s: spvec, tau: f64, c: spvec):
    u = ia * s
    g = tau - wp.dot(s, pa)
    w = u / wp.dot(s, u)
    ia = sub_outer6(ia, w, u)
    return ia, pa + w * g + ia * c


@wp.kernel
def hinge_one(ia: wp.array2d(dtype=spmat), pa: wp.array2d(dtype=spvec), s: wp.array2d(dtype=spvec),
              c: wp.array2d(dtype=spvec), tau: wp.array2d(dtype=f64), steps: int):  # fmt: skip
    cid = wp.tid()
    for k in range(steps):
        for ii in range(NB - 1):
            i = NB - 1 - ii
            a, p = hinge_step(ia[cid, i], pa[cid, i], s[cid, i], tau[cid, i], c[cid, i])
            ia[cid, i - 1] = ia[cid, i - 1] * f64(0.5) + a
            pa[cid, i - 1] = pa[cid, i - 1] * f64(0.5) + p


@wp.kernel
def hinge_lanes(ia: wp.array2d(dtype=LM36), pa: wp.array2d(dtype=LM6), s: wp.array2d(dtype=LM6),
                c: wp.array2d(dtype=LM6), tau: wp.array2d(dtype=LV), steps: int):  # fmt: skip
    t = wp.tid()
    for k in range(steps):
        for ii in range(NB - 1):
            i = NB - 1 - ii
            m = ia[t, i]
            sv = s[t, i]
            u = lane_matvec(m, sv)
            g = tau[t, i] - lane_dot(sv, pa[t, i])
            d = lane_dot(sv, u)
            w = LM6()
            for r in range(6):
                w[r] = wp.cw_div(u[r], d)
            for r in range(6):
                for q in range(6):
                    m[r * 6 + q] = m[r * 6 + q] - wp.cw_mul(w[r], u[q])
            mc = lane_matvec(m, c[t, i])
            p = LM6()
            for r in range(6):
                p[r] = pa[t, i][r] + wp.cw_mul(w[r], g) + mc[r]
            ia[t, i - 1] = ia[t, i - 1] * f64(0.5) + m
            pa[t, i - 1] = pa[t, i - 1] * f64(0.5) + p


@wp.func_native("""
typedef double d4 __attribute__((vector_size(8 * @L@)));
typedef long long m4 __attribute__((vector_size(8 * @L@)));
d4 v[6], s[10];
m4 in;
const d4 zero = {};
for (int l = 0; l < @L@; ++l) {
    for (int k = 0; k < 6; ++k) v[k][l] = vw.data[k][l];
    for (int k = 0; k < 10; ++k) s[k][l] = acc.data[k][l];
    in[l] = inside.c[l] ? -1 : 0;
}
for (int e = e0; e < e1; ++e) {
    const double* el = wp::address(elems, e, 0);
    d4 vn = zero;
    for (int k = 0; k < 6; ++k) vn = vn + el[k] * v[k];
    d4 a = ((vn > zero) & in) ? el[9] * vn : zero;
    const double r0 = el[6], r1 = el[7], r2 = el[8];
    d4 tx = a * r0, ty = a * r1, tz = a * r2;
    s[0] = s[0] + a; s[1] = s[1] + tx; s[2] = s[2] + ty; s[3] = s[3] + tz;
    s[4] = s[4] + tx * r0; s[5] = s[5] + ty * r1; s[6] = s[6] + tz * r2;
    s[7] = s[7] + tx * r1; s[8] = s[8] + tx * r2; s[9] = s[9] + ty * r2;
}
auto out = acc;
for (int l = 0; l < @L@; ++l) for (int k = 0; k < 10; ++k) out.data[k][l] = s[k][l];
return out;
""")
def wet_group_lanes(elems: wp.array2d(dtype=f64), e0: int, e1: int, vw: LM6, inside: LB, acc: LM10) -> LM10: ...


@wp.func
def drag_sum_lanes(cid0: int, model: ModelArrays, data: DataArrays, elems: wp.array2d(dtype=f64), i: int, level: f64,
                   out: wp.array2d(dtype=spvec)):  # fmt: skip
    vw = LM6()
    up = LM3()
    depth = LV()
    for l in range(LANES):
        cid = cid0 + l
        pos = data.body_pos[cid, i]
        rot = data.body_rot[cid, i]
        twist = data.body_twist[cid, i]
        vc = wp.quat_rotate_inv(rot, point_velocity(twist, pos - data.body_pos[cid, 0]))
        omega = wp.quat_rotate_inv(rot, wp.spatial_top(twist))
        u = wp.quat_rotate_inv(rot, vec3(ZERO, ONE, ZERO))
        for k in range(3):
            vw[k, l] = vc[k]
            vw[k + 3, l] = omega[k]
            up[k, l] = u[k]
        depth[l] = level - pos[1]
    acc = LM10()
    g = model.body_group_start[i]
    while g < model.body_group_start[i] + model.body_group_count[i]:
        reach = model.group_reach[g]
        inside = LB()
        any_in = int(0)
        any_dry = int(0)
        for l in range(LANES):
            hg = wp.dot(vec3(up[0, l], up[1, l], up[2, l]), model.group_center[g])
            if hg - reach < depth[l]:
                inside[l] = 1
                any_in = 1
                if not (hg + reach <= depth[l]):
                    any_dry = 1
        e0 = model.group_elem_start[g]
        e1 = e0 + model.group_elem_count[g]
        if any_dry == 0:
            if any_in != 0:
                acc = wet_group_lanes(elems, e0, e1, vw, inside, acc)
        else:
            for l in range(LANES):
                if inside[l] != 0:
                    u = vec3(up[0, l], up[1, l], up[2, l])
                    wet = wp.dot(u, model.group_center[g]) + reach <= depth[l]
                    w6 = spatial_vector(vec3(vw[0, l], vw[1, l], vw[2, l]), vec3(vw[3, l], vw[4, l], vw[5, l]))
                    for e in range(e0, e1):
                        el = model.elements[e]
                        vn = wp.dot(el.line, w6)
                        if vn > ZERO:
                            r = el.pos
                            a = el.area * vn
                            if not wet:
                                a = a * element_immersion(wp.dot(u, r), el.half_size, wp.dot(u, wp.spatial_top(el.line)), depth[l])
                            tx = a * r[0]
                            ty = a * r[1]
                            tz = a * r[2]
                            terms = V10(a, tx, ty, tz, tx * r[0], ty * r[1], tz * r[2], tx * r[1], tx * r[2], ty * r[2])
                            for k in range(10):
                                acc[k, l] = acc[k, l] + terms[k]
        g += 1
    for l in range(LANES):
        cid = cid0 + l
        pos = data.body_pos[cid, i]
        rot = data.body_rot[cid, i]
        vc = vec3(vw[0, l], vw[1, l], vw[2, l])
        omega = vec3(vw[3, l], vw[4, l], vw[5, l])
        s1 = vec3(acc[1, l], acc[2, l], acc[3, l])
        force = acc[0, l] * vc + wp.cross(omega, s1)
        s2w = vec3(
            acc[4, l] * omega[0] + acc[7, l] * omega[1] + acc[8, l] * omega[2],
            acc[7, l] * omega[0] + acc[5, l] * omega[1] + acc[9, l] * omega[2],
            acc[8, l] * omega[0] + acc[9, l] * omega[1] + acc[6, l] * omega[2],
        )
        torque = wp.cross(s1, vc) + (acc[4, l] + acc[5, l] + acc[6, l]) * omega - s2w
        f_world = wp.quat_rotate(rot, force)
        out[cid, i] = spatial_vector(wp.quat_rotate(rot, torque) + wp.cross(pos - data.body_pos[cid, 0], f_world), f_world)


@wp.kernel
def drag_one(model: ModelArrays, data: DataArrays, level: f64, steps: int, out: wp.array2d(dtype=spvec)):
    cid = wp.tid()
    for k in range(steps):
        for i in range(model.body_parent.shape[0]):
            out[cid, i] = body_drag_sum(cid, model, data, i, data.body_pos[cid, 0], level, 0, ZERO)


@wp.kernel
def drag_lanes(model: ModelArrays, data: DataArrays, elems: wp.array2d(dtype=f64), level: f64, steps: int,
               out: wp.array2d(dtype=spvec)):  # fmt: skip
    cid0 = wp.tid() * LANES
    for k in range(steps):
        for i in range(model.body_parent.shape[0]):
            drag_sum_lanes(cid0, model, data, elems, i, level, out)
'''


def to_lanes(x: np.ndarray, lanes: int, per_body: bool = False) -> np.ndarray:
    """(N, [B,] ...) per candidate -> (N / lanes, [B,] k, lanes): one lane-parallel row per scalar."""
    lead = x.shape[:2] if per_body else x.shape[:1]
    y = x.reshape(lead[0] // lanes, lanes, *lead[1:], -1)
    return np.moveaxis(y, 1, -1).copy()


def timed(kernel, dim: int, make_args, repeat: int) -> tuple[float, list]:
    """Best-of-``repeat`` CPU seconds of one launch (fresh arguments each time) and the last arguments."""
    best, args = np.inf, None
    for _ in range(repeat):
        args = make_args()
        t = time.process_time()
        wp.launch(kernel, dim, args, device="cpu")
        wp.synchronize()
        best = min(best, time.process_time() - t)
    return best, args


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lanes", type=int, default=4)
    ap.add_argument("--candidates", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    import warpwalk as ww
    from warpwalk.kernels.spatial import spmat, spvec
    from warpwalk.poses import standing_pose
    from warpwalk.runtime import DEVICE
    from warpwalk.state import State, make_data

    L, n, rng = a.lanes, a.candidates - a.candidates % a.lanes, np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        mod = lanes_module(L, Path(tmp), SOURCE, "lanes_vector")
        LM6, LM36, LV = mod.LM6, mod.LM36, mod.LV
        rows = []
        # chain
        m = rng.standard_normal((n, 6, 6)) * 0.2
        b, steps = spvec(*([0.1] * 6)), 2000
        one = lambda: [wp.array(m, dtype=spmat), wp.array(np.ones((n, 6)), dtype=spvec), b, steps]  # noqa: E731
        lan = lambda: [wp.array(to_lanes(m, L), dtype=LM36), wp.array(np.ones((n // L, 6, L)), dtype=LM6), b, steps]  # noqa: E731
        t1, r1 = timed(mod.chain_one, n, one, a.repeat)
        t2, r2 = timed(mod.chain_lanes, n // L, lan, a.repeat)
        same = np.array_equal(r1[1].numpy(), np.moveaxis(r2[1].numpy(), -1, 1).reshape(n, 6))
        rows.append(("chain (2000 steps)", t1 / n * 1e6, t2 / n * 1e6, same))
        # hinge
        nb = 15
        ia = rng.standard_normal((n, nb, 6, 6))
        ia = ia @ np.swapaxes(ia, -1, -2) + 6.0 * np.eye(6)
        pa, s, c, tau = (rng.standard_normal((n, nb, 6)) for _ in range(4))
        tau = tau[..., 0]
        steps = 50
        one = lambda: [wp.array(ia, dtype=spmat), wp.array(pa, dtype=spvec), wp.array(s, dtype=spvec), wp.array(c, dtype=spvec),  # noqa: E731
                       wp.array(tau, dtype=wp.float64), steps]  # fmt: skip
        lan = lambda: [wp.array(to_lanes(ia, L, True), dtype=LM36), wp.array(to_lanes(pa, L, True), dtype=LM6), wp.array(to_lanes(s, L, True), dtype=LM6),  # noqa: E731
                       wp.array(to_lanes(c, L, True), dtype=LM6), wp.array(to_lanes(tau, L, True)[..., 0, :], dtype=LV), steps]  # fmt: skip
        t1, r1 = timed(mod.hinge_one, n, one, a.repeat)
        t2, r2 = timed(mod.hinge_lanes, n // L, lan, a.repeat)
        same = np.array_equal(r1[1].numpy(), np.moveaxis(r2[1].numpy(), -1, 1).reshape(n, nb, 6))
        rows.append(("ABA hinge step (15 bodies x 50)", t1 / n * 1e6, t2 / n * 1e6, same))
        # drag
        model = ww.load_character()
        model.arrays.body_shape_count = wp.zeros_like(model.arrays.body_shape_count)  # the element sums only
        q0 = np.tile(standing_pose(model), (n, 1))
        q0[:, 1] += rng.uniform(-0.2, 0.2, n)
        state = State(model, q0, rng.standard_normal((n, model.nv)) * 0.7)
        data = make_data(model, n)
        from warpwalk.kernels.dynamics_api import compute_body_kinematics

        wp.launch(compute_body_kinematics, n, [model.arrays, state.q, state.qd, data, 0], device=DEVICE)
        e = model.arrays.elements.numpy()
        flat = np.zeros((len(e), 12))
        flat[:, 0:6], flat[:, 6:9], flat[:, 9], flat[:, 10] = e["line"], e["pos"], e["area"], e["half_size"]
        elems = wp.array(flat, dtype=wp.float64)
        for level in (0.5, 1.6):
            out = lambda: [wp.zeros((n, model.nb), dtype=spvec)]  # noqa: E731
            t1, r1 = timed(mod.drag_one, n, lambda: [model.arrays, data, level, 20, *out()], a.repeat)
            t2, r2 = timed(mod.drag_lanes, n // L, lambda: [model.arrays, data, elems, level, 20, *out()], a.repeat)
            rows.append((f"drag sums, level {level} m (x 20)", t1 / n * 1e6, t2 / n * 1e6, np.array_equal(r1[-1].numpy(), r2[-1].numpy())))
    print(f"lanes L = {L}, {n} candidates, one thread, us of CPU time per candidate (best of {a.repeat}):")
    print(f"  {'kernel':34s} {'one per thread':>15s} {'lanes':>9s} {'speed-up':>9s}  bit-identical")
    for name, t1, t2, same in rows:
        print(f"  {name:34s} {t1:15.3f} {t2:9.3f} {t1 / t2:9.2f}  {same}")


if __name__ == "__main__":
    main()
