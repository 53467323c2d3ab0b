"""Probe: articulated-body dynamics of L candidates interleaved per Warp thread (lanes).

The tree passes of one candidate are long chains of dependent float64 operations; a core with
several FMA pipes idles on them. Here the body loops of ``kernels/tree.py``'s eval_aba run, for
each body, the same body of L candidates in a row (``for lane in range(L)``, unrolled), so the
core has L independent chains in flight. Kinematics runs per candidate as in the product. The
probe checks that qdd is bit-identical to eval_aba's and prints candidate-steps/s for L = 1, 2, 4
(one launch thread, the Bip in its standing pose with random velocities, frozen state: each step
recomputes kinematics and ABA from the same q, qd).

Run: python benchmarks/lanes_aba.py [--candidates 1024] [--steps 200]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import warp as wp

import warpwalk as ww
from warpwalk.kernels import dynamics_api
from warpwalk.poses import standing_pose
from warpwalk.runtime import DEVICE
from warpwalk.state import State, make_data

SOURCE = '''
import warp as wp
from warpwalk.kernels.codes import JOINT_BALL
from warpwalk.kernels.joints import joint_dof_count
from warpwalk.kernels.spatial import ZERO, f64, spd_solve6, spatial_vector, vec3
from warpwalk.kernels.tree import axes_articulate, ball_articulate, body_inertia, eval_kinematics, gravity_base_acceleration
from warpwalk.kernels.types import DataArrays, ModelArrays, StateArrays

wp.set_module_options({"enable_backward": False})
LANES = wp.constant(@L@)


@wp.func
def aba_lanes(cid0: int, model: ModelArrays, tau: wp.array2d(dtype=f64), data: DataArrays, qdd_out: wp.array2d(dtype=f64)):
    nb = model.body_parent.shape[0]
    a0 = gravity_base_acceleration(model.gravity)
    for i in range(nb):
        for lane in range(LANES):
            cid = cid0 + lane
            origin = data.body_pos[cid, 0]
            inertia = body_inertia(cid, model, data, i, origin)
            v = data.body_twist[cid, i]
            data.body_art_inertia[cid, i] = inertia
            data.body_art_bias[cid, i] = wp.spatial_cross_dual(v, inertia * v) - data.body_fext[cid, i]
    for ii in range(nb - 1):
        i = nb - 1 - ii
        ds = model.body_qd_start[i]
        jt = model.body_jtype[i]
        p = model.body_parent[i]
        for lane in range(LANES):
            cid = cid0 + lane
            ia = data.body_art_inertia[cid, i]
            pa = data.body_art_bias[cid, i]
            if jt == JOINT_BALL:
                rot = data.body_rot[cid, i]
                r = data.body_pos[cid, i] + wp.quat_rotate(rot, model.body_anchor_child[i]) - data.body_pos[cid, 0]
                tau_w = wp.quat_rotate(rot, vec3(tau[cid, ds], tau[cid, ds + 1], tau[cid, ds + 2]))
                ia, pa = ball_articulate(cid, ia, pa, r, tau_w, data, ds)
            else:
                ia, pa = axes_articulate(cid, ia, pa, tau, data, ds, joint_dof_count(jt))
            data.body_art_inertia[cid, p] = data.body_art_inertia[cid, p] + ia
            data.body_art_bias[cid, p] = data.body_art_bias[cid, p] + pa + ia * data.body_bias[cid, i]
    for lane in range(LANES):
        cid = cid0 + lane
        a_in = a0 + data.body_bias[cid, 0]
        rot = data.body_rot[cid, 0]
        g = spatial_vector(wp.quat_rotate(rot, vec3(tau[cid, 3], tau[cid, 4], tau[cid, 5])), vec3(tau[cid, 0], tau[cid, 1], tau[cid, 2]))
        a = spd_solve6(data.body_art_inertia[cid, 0], g - data.body_art_bias[cid, 0])
        rel = a - a_in
        w = wp.quat_rotate_inv(rot, wp.spatial_top(rel))
        for k in range(3):
            qdd_out[cid, k] = rel[3 + k]
            qdd_out[cid, 3 + k] = w[k]
        data.body_acc[cid, 0] = a
    for i in range(1, nb):
        ds = model.body_qd_start[i]
        jt = model.body_jtype[i]
        n = joint_dof_count(jt)
        for lane in range(LANES):
            cid = cid0 + lane
            a = data.body_acc[cid, model.body_parent[i]] + data.body_bias[cid, i]
            if jt == JOINT_BALL:
                x = vec3(ZERO, ZERO, ZERO)
                for k in range(3):
                    x[k] = data.dof_aba_y[cid, ds + k] - wp.dot(data.dof_aba_w[cid, ds + k], a)
                x = wp.quat_rotate_inv(data.body_rot[cid, i], x)
                for k in range(3):
                    qdd_out[cid, ds + k] = x[k]
            else:
                for k in range(n):
                    qdd_out[cid, ds + k] = data.dof_aba_y[cid, ds + k] - wp.dot(data.dof_aba_w[cid, ds + k], a)
            for k in range(n):
                a = a + data.dof_motion[cid, ds + k] * qdd_out[cid, ds + k]
            data.body_acc[cid, i] = a


@wp.kernel
def kin_aba(model: ModelArrays, state: StateArrays, data: DataArrays, nsteps: int):
    cid0 = wp.tid() * LANES
    for s in range(nsteps):
        for lane in range(LANES):
            eval_kinematics(cid0 + lane, model, state.q, state.qd, data)
        aba_lanes(cid0, model, data.tau, data, data.qdd)


@wp.kernel
def kin_only(model: ModelArrays, state: StateArrays, data: DataArrays, nsteps: int):
    cid0 = wp.tid() * LANES
    for s in range(nsteps):
        for lane in range(LANES):
            eval_kinematics(cid0 + lane, model, state.q, state.qd, data)
'''


def lanes_module(lanes: int, where: Path, source: str = SOURCE, stem: str = "lanes_probe"):
    """The probe kernels of ``source`` for ``lanes`` candidates per thread (its @L@), as an imported module."""
    path = where / f"{stem}_{lanes}.py"
    path.write_text(source.replace("@L@", str(lanes)))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = mod
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--candidates", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    model = ww.load_character()
    n = a.candidates
    rng = np.random.default_rng(0)
    q0 = np.tile(standing_pose(model), (n, 1))
    state = State(model, q0, rng.standard_normal((n, model.nv)))
    data = make_data(model, n)
    data.tau.assign(rng.standard_normal((n, model.nv)) * 10.0)
    ref = wp.zeros_like(data.qdd)
    wp.launch(dynamics_api.compute_forward_dynamics, n, [model.arrays, state.q, state.qd, data.tau, data, ref, 0], device=DEVICE)
    ref = ref.numpy().copy()
    with tempfile.TemporaryDirectory() as tmp:
        mods = {lanes: lanes_module(lanes, Path(tmp)) for lanes in (1, 2, 4)}
        for lanes, mod in mods.items():
            data.qdd.zero_()
            wp.launch(mod.kin_aba, n // lanes, [model.arrays, state.arrays, data, 1], device=DEVICE)
            same = np.array_equal(data.qdd.numpy(), ref)
            rates = {}
            for name in ("kin_only", "kin_aba"):
                best = np.inf
                for _ in range(a.repeat):
                    t = time.perf_counter()
                    wp.launch(getattr(mod, name), n // lanes, [model.arrays, state.arrays, data, a.steps], device=DEVICE)
                    wp.synchronize()
                    best = min(best, time.perf_counter() - t)
                rates[name] = best / (n * a.steps) * 1e6
            print(f"L = {lanes}: kinematics {rates['kin_only']:.3f} us, kinematics + ABA {rates['kin_aba']:.3f} us, "
                  f"ABA {rates['kin_aba'] - rates['kin_only']:.3f} us per candidate-step (one thread); "
                  f"qdd bit-identical to eval_aba: {same}")


if __name__ == "__main__":
    main()
