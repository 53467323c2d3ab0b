"""How close a Gauss-Legendre rule along a capsule's cylinder, with the ring integral in closed form, comes
to the surface-element drag (issue 17's "fewer points where the result is the same"), fully wet.

The seed's drag on a surface patch is A max(0, n.v) v (times -1/2 rho C_d mu). On the cylinder's lateral
surface, at axial position s, every point of the ring has n.v = d.V(s) with V(s) the velocity of the ring's
centre (d . (omega x d) = 0), so the ring integrals are closed forms in |V_perp(s)| (module functions below)
and only the axial integral, smooth where V_perp does not vanish, needs a quadrature. This compares, for
the Bip's leg and arm cylinders under random gait-like motions (centre speed up to 1.5 m/s, angular
speed up to 6 rad/s), the force and the moment about the body origin of

- the model's elements (element_size 0.03 m: 11 rings of 11 patches on a shank),
- the Gauss-Legendre rule with k points along the axis and the exact ring integrals, on each side of the
  point where |V_perp(s)| is smallest when it lies inside the span (there |V_perp| has a near-kink, and
  one rule over the whole span converges slowly: 1.2-1.5 % off with 6 points),

against elements 8 times finer (the reference), as the largest relative error over the samples (the
moment's relative to |T| + |F| L):

    python benchmarks/drag_quadrature.py [--samples 200]

Partly wet spans (the level crossing a cylinder) are not covered here: there the immersed arc of each
ring would enter the closed forms too.
"""

from __future__ import annotations

import argparse

import numpy as np

from warpwalk.character import load_character_config
from warpwalk.surface import shape_elements


def element_sums(pos: np.ndarray, normal: np.ndarray, area: np.ndarray, vc: np.ndarray, omega: np.ndarray):
    """Force-like and moment-like sums of A max(0, n.v) v over patches, v = vc + omega x pos (body frame)."""
    v = vc + np.cross(omega, pos)
    a = area * np.maximum(0.0, np.einsum("ij,ij->i", normal, v))
    f = a[:, None] * v
    return f.sum(0), np.cross(pos, f).sum(0)


def ring_sums(c: np.ndarray, axis: np.ndarray, radius: float, vc: np.ndarray, omega: np.ndarray):
    """The same sums per unit length of the ring of ``radius`` centred at c, exactly (axis: unit)."""
    big_v = vc + np.cross(omega, c)
    perp = big_v - (big_v @ axis) * axis
    q = np.linalg.norm(perp)
    if q == 0.0:
        return np.zeros(3), np.zeros(3)
    e1 = perp / q
    e2 = np.cross(axis, e1)
    half_d = 0.5 * np.pi * perp  # integral of max(0, d.V) d over the ring's angle
    dd = q * (4.0 / 3.0 * np.outer(e1, e1) + 2.0 / 3.0 * np.outer(e2, e2))  # of max(0, d.V) d d^T
    f = radius * (2.0 * q * big_v + radius * np.cross(omega, half_d))
    t = np.cross(c, f) + radius * (radius * np.cross(half_d, big_v) + radius**2 * (2.0 * q * omega - dd @ omega))
    return f, t


def gauss_sums(p1: np.ndarray, p2: np.ndarray, radius: float, vc: np.ndarray, omega: np.ndarray, k: int):
    """Gauss-Legendre rule with k points along the cylinder p1-p2 of the exact ring sums, on each side of
    the point where |V_perp(s)| is smallest when that lies inside (the integrand's near-kink): 2k points then."""
    x, w = np.polynomial.legendre.leggauss(k)
    length = np.linalg.norm(p2 - p1)
    axis = (p2 - p1) / length
    proj = np.eye(3) - np.outer(axis, axis)
    p0, p1v = proj @ (vc + np.cross(omega, p1)), proj @ np.cross(omega, axis)  # V_perp(s) = p0 + s p1v
    s_min = -(p0 @ p1v) / (p1v @ p1v) if p1v @ p1v > 0.0 else -1.0
    cuts = [0.0, s_min, length] if 0.0 < s_min < length else [0.0, length]
    f, t = np.zeros(3), np.zeros(3)
    for a, b in zip(cuts[:-1], cuts[1:]):
        for xi, wi in zip(x, w):
            fi, ti = ring_sums(p1 + (a + 0.5 * (1.0 + xi) * (b - a)) * axis, axis, radius, vc, omega)
            f, t = f + 0.5 * (b - a) * wi * fi, t + 0.5 * (b - a) * wi * ti
    return f, t


def cylinder_elements(shape, size: float):
    """The lateral patches of a capsule's cylinder (shape_elements puts them first)."""
    el = shape_elements(shape, size)
    length = float(np.linalg.norm(np.subtract(shape.p2, shape.p1)))
    n = max(1, int(np.ceil(length / size))) * max(3, int(np.ceil(2 * np.pi * shape.radius / size)))
    return el.pos[:n], el.normal[:n], el.area[:n]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    args = ap.parse_args()
    cfg = load_character_config()
    size = cfg.liquid.element_size
    rng = np.random.default_rng(0)
    rules = (1, 2, 3, 4, 6)
    print(f"largest relative error against elements of {size / 8} m over {args.samples} motions (force, moment)")
    print("| cylinder | its elements | elements (" + f"{size} m) | " + " | ".join(f"GL {k}" for k in rules) + " |")
    print("|---|---:|---:|" + "---:|" * len(rules))
    seen = set()
    for body in cfg.body:
        for s in body.shapes:
            key = (s.type, getattr(s, "p1", None), getattr(s, "p2", None), getattr(s, "radius", None))
            if s.type != "capsule" or key in seen:
                continue
            seen.add(key)
            p1, p2 = np.asarray(s.p1, float), np.asarray(s.p2, float)
            model_el, fine_el = cylinder_elements(s, size), cylinder_elements(s, size / 8)
            worst = np.zeros((1 + len(rules), 2))
            for _ in range(args.samples):
                vc = rng.normal(size=3) * 0.6
                vc *= min(1.0, 1.5 / np.linalg.norm(vc))
                omega = rng.normal(size=3) * 2.5
                omega *= min(1.0, 6.0 / np.linalg.norm(omega))
                ref = element_sums(*fine_el, vc, omega)
                got = [element_sums(*model_el, vc, omega)] + [gauss_sums(p1, p2, s.radius, vc, omega, k) for k in rules]
                for j, (f, t) in enumerate(got):
                    scale = np.linalg.norm(ref[1]) + np.linalg.norm(ref[0]) * np.linalg.norm(p2 - p1)  # moment scale
                    worst[j] = np.maximum(worst[j], [np.linalg.norm(f - ref[0]) / np.linalg.norm(ref[0]),
                                                     np.linalg.norm(t - ref[1]) / scale])  # fmt: skip
            cells = " | ".join(f"{a:.2%}, {b:.2%}" for a, b in worst)
            print(f"| {body.name} (L {np.linalg.norm(p2 - p1):.2f} m, r {s.radius} m) | {len(model_el[2])} | {cells} |")


if __name__ == "__main__":
    main()
