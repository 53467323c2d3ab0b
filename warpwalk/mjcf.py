"""MuJoCo MJCF export of a character (SPEC section 9, ``warpwalk mjcf``).

The MJCF nests bodies in warpwalk's depth-first order, puts each body frame at
its centre of mass (inertial pos 0, principal axes), and writes joints with
the same types and order, so ``nq``/``nv`` and the qpos/qvel layout are
identical to warpwalk's: free root, ball joints, hinges, and universal joints
as two hinges in one body (first axis_parent, then axis_child, which MuJoCo
applies in that order in the body frame). Gravity points along -y; the
ground is a plane with normal +y. Geoms collide with the ground only (no
self-collision), friction from the character file. Ball-joint limits are not
exported (MuJoCo limits a ball joint by one cone angle only); hinge limits are.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .files import atomic_write_text
from .model import Model


def _v(x) -> str:
    return " ".join(f"{float(a):.12g}" for a in x)


def mjcf_string(model: Model) -> str:
    """The character as an MJCF document."""
    cfg = model.config
    joints = {j.child: j for j in cfg.joint}
    bodies = {b.name: b for b in cfg.body}
    root = ET.Element("mujoco", model=cfg.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", timestep=f"{cfg.timestep:.12g}", gravity=_v(cfg.gravity))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(
        world, "geom", name="ground", type="plane", size="0 0 1", zaxis="0 1 0", contype="0", conaffinity="1",
        friction="1 0.005 0.0001",
    )  # fmt: skip
    elems = {}
    for i, name in enumerate(model.body_names):
        b = bodies[name]
        if i == 0:
            e = ET.SubElement(world, "body", name=name, pos=_v(cfg.root_position))
            ET.SubElement(e, "freejoint", name="root")
        else:
            j = joints[name]
            pos = np.subtract(j.pos_in_parent, j.pos_in_child)
            e = ET.SubElement(elems[j.parent], "body", name=name, pos=_v(pos))
            anchor = _v(j.pos_in_child)
            if j.type == "ball":
                ET.SubElement(e, "joint", name=j.name, type="ball", pos=anchor)
            elif j.type == "hinge":
                ET.SubElement(
                    e, "joint", name=j.name, type="hinge", pos=anchor, axis=_v(j.axis), range=_v(j.limits)
                )
            else:
                for k, ax in enumerate((j.axis_parent, j.axis_child)):
                    ET.SubElement(
                        e, "joint", name=f"{j.name}_{k}", type="hinge", pos=anchor, axis=_v(ax),
                        range=_v(j.limits[2 * k : 2 * k + 2]),
                    )  # fmt: skip
        elems[name] = e
        ET.SubElement(e, "inertial", pos="0 0 0", mass=f"{b.mass:.12g}", diaginertia=_v(b.principal_inertia))
        for s in b.shapes:
            common = dict(contype="1", conaffinity="0", friction=f"{b.friction:.12g} 0.005 0.0001")
            if s.type == "sphere":
                ET.SubElement(e, "geom", type="sphere", pos=_v(s.center), size=f"{s.radius:.12g}", **common)
            elif s.type == "capsule":
                ET.SubElement(e, "geom", type="capsule", fromto=_v((*s.p1, *s.p2)), size=f"{s.radius:.12g}", **common)
            else:
                lo, hi = np.asarray(s.corner_min), np.asarray(s.corner_max)
                ET.SubElement(e, "geom", type="box", pos=_v((lo + hi) / 2), size=_v((hi - lo) / 2), **common)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def export_mjcf(model: Model, path: str | Path) -> Path:
    """Write the character's MJCF to ``path`` (atomically); returns the path."""
    atomic_write_text(path, mjcf_string(model))
    return Path(path)
