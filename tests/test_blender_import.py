"""A real DCC import: Blender 4.2 (the PyPI ``bpy`` wheel, 'dcc' extra) reads the exported USD with its animation.

Blender runs in a subprocess (``sys.executable``) so that it neither shares the
process with usd-core's ``pxr`` nor leaves its state to the other tests; it
prints what it imported as one JSON line.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from pxr import Usd

from support.quaternions import rotate
from support.recordings import make_recording
from warpwalk.usd_export import export_usd

if importlib.util.find_spec("bpy") is None:
    if os.environ.get("WARPWALK_REQUIRE_DCC"):  # set by .ci/run: there the import test must run
        raise ImportError("WARPWALK_REQUIRE_DCC is set but bpy is not installed (pip install -e '.[dcc]')")
    pytest.skip("Blender import needs bpy (the 'dcc' extra: bpy 4.2 on Python 3.11)", allow_module_level=True)

# Blender imports a Y-up stage rotated +90 degrees about x: (x, y, z)_usd -> (x, -z, y)_blender (checked empirically)
Y_UP_TO_Z_UP = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])

BLENDER_SCRIPT = """
import json, sys
import bpy

def imported(path, frames, bodies):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert bpy.ops.wm.usd_import(filepath=path) == {"FINISHED"}
    scene, objects = bpy.context.scene, bpy.data.objects
    poses = []
    for f in frames:
        scene.frame_set(f)
        poses.append({b: [list(row) for row in objects[b].matrix_world] for b in bodies if b in objects})
    materials = {o.name: [o.parent.name if o.parent else None, [s.material.name if s.material else None
                 for s in o.material_slots]] for o in objects if o.type == "MESH"}
    return {"frame_range": [scene.frame_start, scene.frame_end], "objects": [o.name for o in objects],
            "poses": poses, "materials": materials}

args = json.loads(sys.argv[1])
print("RESULT " + json.dumps({p: imported(p, args["frames"], args["bodies"]) for p in args["files"]}))
"""


@pytest.fixture(scope="module")
def scenes(model, tmp_path_factory):
    """(recording, frames checked, {shapes mode: (file, what Blender imported)}) for both shape modes."""
    recording = make_recording(model, levels=(0.2, 0.8))
    frames = [10, recording.frames - 1]
    out = tmp_path_factory.mktemp("blender")
    files = {m: str(export_usd(model, recording, out / f"walk_{m}.usdc", shapes=m)) for m in ("implicit", "mesh")}
    args = json.dumps({"files": list(files.values()), "frames": frames, "bodies": model.body_names})
    run = subprocess.run([sys.executable, "-c", BLENDER_SCRIPT, args], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    (line,) = [s for s in run.stdout.splitlines() if s.startswith("RESULT ")]
    result = json.loads(line.removeprefix("RESULT "))
    return recording, frames, {mode: (path, result[path]) for mode, path in files.items()}


@pytest.fixture(params=["implicit", "mesh"])
def scene(request, scenes):
    recording, frames, imported = scenes
    path, blender = imported[request.param]
    return recording, frames, path, blender


def test_every_body_is_an_object(scene, model):
    *_, blender = scene
    assert set(model.body_names) <= set(blender["objects"])
    assert {"Ground", "Liquid"} <= set(blender["objects"])


def test_frame_range_is_the_stage_time_codes(scene):
    _, _, path, blender = scene
    stage = Usd.Stage.Open(path)
    assert blender["frame_range"] == [stage.GetStartTimeCode(), stage.GetEndTimeCode()]


def quat_matrix(q):
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    return rotate(np.broadcast_to(q, (3, 4)), np.eye(3)).T


def test_body_world_poses_match_the_recording(scene, model):
    recording, frames, _, blender = scene
    foot = model.body_index("lFoot")
    assert np.linalg.norm(np.subtract(*recording.body_pos[frames, foot])) > 0.01  # the foot moves in between
    for k, poses in zip(frames, blender["poses"]):
        for b, name in enumerate(model.body_names):
            m = np.array(poses[name])
            np.testing.assert_allclose(m[:3, 3], Y_UP_TO_Z_UP @ recording.body_pos[k, b], atol=1e-3, err_msg=name)
            want = Y_UP_TO_Z_UP @ quat_matrix(recording.body_quat[k, b])
            np.testing.assert_allclose(m[:3, :3], want, atol=1e-4, err_msg=name)


def test_mesh_shapes_keep_their_materials(scenes, model):
    _, blender = scenes[2]["mesh"]
    side = {"l": "BodyLeft", "r": "BodyRight"}  # lFoot, rFoot, ...; pelvis, torso, head: BodyCenter
    parents = [parent for parent, _ in blender["materials"].values()]
    assert sum(p in model.body_names for p in parents) == len(model.shapes)
    for name, (parent, materials) in blender["materials"].items():
        if parent in model.body_names:
            want = side.get(parent[0], "BodyCenter")
        else:  # the balls' spheres, Ground, Liquid
            want = "Ball" if parent and parent.startswith("ball_") else name
        assert materials == [want], (name, parent)
