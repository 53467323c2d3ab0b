"""How close a Gauss-Legendre rule along a capsule's cylinder, with the ring integrals in closed form, comes
to the surface-element drag (issue 17's "fewer points where the result is the same"), wet and partly wet.

The seed's drag on a surface patch is A max(0, n.v) v (times -1/2 rho C_d mu). On the cylinder's lateral
surface, at axial position s, every point of the ring has n.v = d.V(s) with V(s) the velocity of the ring's
centre (d . (omega x d) = 0), so over any arc of the ring the integrals of max(0, d.V) times 1, d and d d^T
are closed forms (arc_moments); the ring's wet arc, where its height is below the level, is one arc.
Only the axial integral needs a rule. It is smooth except where |V_perp(s)| is smallest (a near-kink) and
where the ring starts or stops crossing the surface (a square-root edge), so the rule is applied on each
piece between those points. This compares, for the Bip's leg and arm cylinders under random gait-like
motions (centre speed up to 1.5 m/s, angular speed up to 6 rad/s), the force and the moment about the body
origin of

- the model's elements (element_size 0.03 m: 11 rings of 11 patches on a shank; a patch that the surface
  crosses counts the immersed fraction of its vertical extent, as in kernels/drag.py),
- the Gauss-Legendre rule with k points on each piece and the exact ring integrals,

against elements 8 times finer (the reference), as the largest error over the samples relative to the
same motion's drag on the cylinder fully wet (force |F|, moment |T| + |F| L), fully wet and with the level
crossing the cylinder's axis at a random tilt:

    python benchmarks/drag_quadrature.py [--samples 300]
"""

from __future__ import annotations

import argparse

import numpy as np

from warpwalk.character import load_character_config
from warpwalk.surface import shape_elements

RULES = (1, 2, 3, 4, 6)  # Gauss-Legendre points per piece


def element_sums(el, vc: np.ndarray, omega: np.ndarray, up: np.ndarray, depth: float):
    """Force-like and moment-like sums of A frac max(0, n.v) v over patches ``el`` = (pos, normal, area,
    half_size), v = vc + omega x pos, frac the immersed fraction below ``depth`` along ``up`` (body frame)."""
    pos, normal, area, half = el
    v = vc + np.cross(omega, pos)
    height = pos @ up
    extent = half * np.sqrt(np.maximum(0.0, 1.0 - (normal @ up) ** 2))
    frac = np.clip((depth - height) / np.maximum(2.0 * extent, 1e-300) + 0.5, 0.0, 1.0)
    frac = np.where(height - half >= depth, 0.0, np.where(height + half <= depth, 1.0, frac))
    a = area * frac * np.maximum(0.0, np.einsum("ij,ij->i", normal, v))
    f = a[:, None] * v
    return f.sum(0), np.cross(pos, f).sum(0)


def arc_moments(t1: float, t2: float):
    """Integrals over theta in [t1, t2] of cos(theta) times 1, (cos, sin) and (cos^2, cos sin, sin^2)."""
    s1, s2, c1, c2 = np.sin(t1), np.sin(t2), np.cos(t1), np.cos(t2)
    m0 = s2 - s1
    m1 = np.array([0.5 * (t2 - t1) + 0.25 * (np.sin(2 * t2) - np.sin(2 * t1)), 0.5 * (s2**2 - s1**2)])
    m2 = np.array([(s2 - s2**3 / 3) - (s1 - s1**3 / 3), -(c2**3 - c1**3) / 3, (s2**3 - s1**3) / 3])
    return m0, m1, m2


def ring_sums(c, axis, radius, vc, omega, up, depth):
    """The sums per unit length of the ring of ``radius`` centred at c (axis: unit), exactly: over the
    facing half of the ring (theta = angle from V_perp within +-pi/2) minus its dry arc."""
    big_v = vc + np.cross(omega, c)
    perp = big_v - (big_v @ axis) * axis
    q = np.linalg.norm(perp)
    if q == 0.0:
        return np.zeros(3), np.zeros(3)
    f1 = perp / q
    f2 = np.cross(axis, f1)
    m0, m1, m2 = arc_moments(-0.5 * np.pi, 0.5 * np.pi)
    up_perp = up - (up @ axis) * axis
    u = np.linalg.norm(up_perp)
    rise = depth - up @ c  # the level above the ring's centre
    if u * radius <= rise:
        pass  # wholly wet
    elif -u * radius >= rise:
        return np.zeros(3), np.zeros(3)  # wholly dry
    else:  # dry where cos(angle from up_perp) > rise / (u r): an arc of half-width w about up_perp's angle
        w = np.arccos(np.clip(rise / (u * radius), -1.0, 1.0))
        centre = np.arctan2(up_perp @ f2, up_perp @ f1)
        for shift in (-2 * np.pi, 0.0, 2 * np.pi):
            lo, hi = max(centre - w + shift, -0.5 * np.pi), min(centre + w + shift, 0.5 * np.pi)
            if lo < hi:
                d0, d1, d2 = arc_moments(lo, hi)
                m0, m1, m2 = m0 - d0, m1 - d1, m2 - d2
    g0 = q * m0  # integral of max(0, d.V) over the wet arc
    g1 = q * (m1[0] * f1 + m1[1] * f2)  # of max(0, d.V) d
    g2 = q * (m2[0] * np.outer(f1, f1) + m2[1] * (np.outer(f1, f2) + np.outer(f2, f1)) + m2[2] * np.outer(f2, f2))
    f = radius * (g0 * big_v + radius * np.cross(omega, g1))
    t = np.cross(c, f) + radius * (radius * np.cross(g1, big_v) + radius**2 * (g0 * omega - g2 @ omega))
    return f, t


def gauss_sums(p1, p2, radius, vc, omega, up, depth, k: int):
    """Gauss-Legendre rule with k points along the cylinder p1-p2 of the exact ring sums, on each piece between
    the point where |V_perp(s)| is smallest and those where a ring starts or stops crossing the surface."""
    x, w = np.polynomial.legendre.leggauss(k)
    length = np.linalg.norm(p2 - p1)
    axis = (p2 - p1) / length
    proj = np.eye(3) - np.outer(axis, axis)
    p0, p1v = proj @ (vc + np.cross(omega, p1)), proj @ np.cross(omega, axis)  # V_perp(s) = p0 + s p1v
    cuts = [-(p0 @ p1v) / (p1v @ p1v)] if p1v @ p1v > 0.0 else []
    ua, ur = up @ axis, radius * np.linalg.norm(proj @ up)
    if ua != 0.0:  # the ring's centre height up.p1 + s ua; it crosses the surface while |depth - height| < ur
        cuts += [(depth - up @ p1 - ur) / ua, (depth - up @ p1 + ur) / ua]
    cuts = [0.0, *sorted(s for s in cuts if 0.0 < s < length), length]
    f, t = np.zeros(3), np.zeros(3)
    for a, b in zip(cuts[:-1], cuts[1:]):
        for xi, wi in zip(x, w):
            fi, ti = ring_sums(p1 + (a + 0.5 * (1.0 + xi) * (b - a)) * axis, axis, radius, vc, omega, up, depth)
            f, t = f + 0.5 * (b - a) * wi * fi, t + 0.5 * (b - a) * wi * ti
    return f, t


def cylinder_elements(shape, size: float):
    """The lateral patches of a capsule's cylinder (shape_elements puts them first): pos, normal, area, half_size."""
    el = shape_elements(shape, size)
    length = float(np.linalg.norm(np.subtract(shape.p2, shape.p1)))
    n = max(1, int(np.ceil(length / size))) * max(3, int(np.ceil(2 * np.pi * shape.radius / size)))
    return el.pos[:n], el.normal[:n], el.area[:n], el.half_size[:n]


def random_case(rng, p1, p2, wet: bool):
    """A gait-like motion and, partly wet, a random up direction and a level crossing the cylinder's axis."""
    vc = rng.normal(size=3) * 0.6
    vc *= min(1.0, 1.5 / np.linalg.norm(vc))
    omega = rng.normal(size=3) * 2.5
    omega *= min(1.0, 6.0 / np.linalg.norm(omega))
    up = rng.normal(size=3)
    up /= np.linalg.norm(up)
    depth = np.inf if wet else float(up @ (p1 + rng.uniform(0.1, 0.9) * (p2 - p1)))
    return vc, omega, up, depth


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=300)
    args = ap.parse_args()
    cfg = load_character_config()
    size = cfg.liquid.element_size
    rng = np.random.default_rng(0)
    print(f"largest error against elements of {size / 8} m over {args.samples} motions (force, moment), "
          "relative to the same motion's drag fully wet")
    print("| cylinder | wet | its elements | elements (" + f"{size} m) | " + " | ".join(f"GL {k}" for k in RULES) + " |")
    print("|---|---|---:|---:|" + "---:|" * len(RULES))
    seen = set()
    for body in cfg.body:
        for s in body.shapes:
            key = (s.type, getattr(s, "p1", None), getattr(s, "p2", None), getattr(s, "radius", None))
            if s.type != "capsule" or key in seen:
                continue
            seen.add(key)
            p1, p2 = np.asarray(s.p1, float), np.asarray(s.p2, float)
            model_el, fine_el = cylinder_elements(s, size), cylinder_elements(s, size / 8)
            for wet in (True, False):
                worst = np.zeros((1 + len(RULES), 2))
                for _ in range(args.samples):
                    vc, omega, up, depth = random_case(rng, p1, p2, wet)
                    ref = element_sums(fine_el, vc, omega, up, depth)
                    got = [element_sums(model_el, vc, omega, up, depth)]
                    got += [gauss_sums(p1, p2, s.radius, vc, omega, up, depth, k) for k in RULES]
                    full = element_sums(fine_el, vc, omega, up, np.inf)  # the scale: the same motion fully wet
                    scale = np.linalg.norm(full[1]) + np.linalg.norm(full[0]) * np.linalg.norm(p2 - p1)
                    for j, (f, t) in enumerate(got):
                        worst[j] = np.maximum(worst[j], [np.linalg.norm(f - ref[0]) / np.linalg.norm(full[0]),
                                                         np.linalg.norm(t - ref[1]) / scale])  # fmt: skip
                cells = " | ".join(f"{a:.2%}, {b:.2%}" for a, b in worst)
                print(f"| {body.name} (L {np.linalg.norm(p2 - p1):.2f} m, r {s.radius} m) | {'all' if wet else 'partly'} | "
                      f"{len(model_el[2])} | {cells} |")  # fmt: skip


if __name__ == "__main__":
    main()
