"""USD export (SPEC section 8): validators, stage metadata, animation, shape placement, liquid, errors."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, UsdShade, UsdValidation

import warpwalk as ww
from support.quaternions import rotate
from support.recordings import BALL_RADIUS, MODES, make_recording
from warpwalk import usd_export
from warpwalk.state import BALL_PARKED
from warpwalk.usd_export import export_usd

@pytest.fixture(scope="module")
def recording(model):
    return make_recording(model, levels=(0.2, 0.8))


@pytest.fixture(scope="module", params=MODES, ids=lambda m: f"{m[0][1:]}-{m[1]}")
def stage(request, model, recording, tmp_path_factory):
    """The stage opened from the written file, for every extension and shape mode."""
    ext, shapes = request.param
    return written_stage(model, recording, tmp_path_factory.mktemp("usd") / f"walk{ext}", shapes=shapes)


def written_stage(model, recording, path, **options):
    """Export to ``path`` and open the file."""
    return Usd.Stage.Open(str(export_usd(model, recording, path, **options)))


def validation_errors(stage) -> list[str]:
    """Every issue (errors, warnings, infos) that all registered UsdValidation validators report."""
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    return [f"{e.GetName()}: {e.GetMessage()}" for e in UsdValidation.ValidationContext(validators).Validate(stage)]


def test_all_validators_pass(stage):
    errors = validation_errors(stage)
    assert errors == [], "\n".join(errors)


def test_validators_catch_a_bad_stage():
    stage = Usd.Stage.CreateInMemory()  # no upAxis, metersPerUnit or defaultPrim
    UsdGeom.Xform.Define(stage, "/World")
    errors = validation_errors(stage)
    assert any("upAxis" in e for e in errors) and any("defaultPrim" in e for e in errors), errors


def test_stage_metadata(stage, recording):
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetTimeCodesPerSecond() == stage.GetFramesPerSecond() == recording.fps
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, recording.frames - 1)
    assert stage.GetDefaultPrim().GetPath() == "/World" and stage.GetDefaultPrim().IsA(UsdGeom.Xform)
    # time code k <-> recording.time[k]
    codes = np.arange(recording.frames)
    np.testing.assert_allclose(recording.time, recording.time[0] + codes / stage.GetTimeCodesPerSecond(), atol=1e-12)


def assert_animated(stage, path, pos, quat):
    """The Xform at ``path`` has translate = pos[k] and orient = quat[k] (w, x, y, z) at time code k, all k."""
    xform = UsdGeom.Xform(stage.GetPrimAtPath(path))
    assert xform, path
    translate, orient = xform.GetOrderedXformOps()
    assert translate.GetOpName() == "xformOp:translate" and orient.GetOpName() == "xformOp:orient"
    assert translate.GetTimeSamples() == orient.GetTimeSamples() == list(range(len(pos)))
    got_p = np.array([translate.Get(k) for k in range(len(pos))])
    got_q = np.array([[q.GetReal(), *q.GetImaginary()] for q in (orient.Get(k) for k in range(len(pos)))])
    np.testing.assert_allclose(got_p, pos, atol=1e-12)
    np.testing.assert_allclose(got_q, quat, atol=1e-12)


def test_body_animation(stage, model, recording):
    assert np.ptp(recording.body_pos[:, 0, 1]) > 0.1  # the pelvis really moves
    for b, name in enumerate(model.body_names):
        assert_animated(stage, f"/World/Character/{name}", recording.body_pos[:, b], recording.body_quat[:, b])


def test_ball_animation(stage, recording):
    for k, radius in enumerate(BALL_RADIUS):
        assert_animated(stage, f"/World/Balls/ball_{k}", recording.ball_pos[:, k], recording.ball_quat[:, k])
        (sphere,) = stage.GetPrimAtPath(f"/World/Balls/ball_{k}").GetChildren()
        np.testing.assert_allclose(UsdGeom.Boundable(sphere).GetExtentAttr().Get(), [[-radius] * 3, [radius] * 3])


def test_ball_waits_invisible_until_its_launch(model, tmp_path):
    # before its launch a ball is parked far away: hidden in the file, held at its launch point, and
    # left out of the ground's size
    rec = make_recording(model)
    rec.ball_pos[:10, 1] = BALL_PARKED
    stage = written_stage(model, rec, tmp_path / "balls.usda")
    ball = stage.GetPrimAtPath("/World/Balls/ball_1")
    visibility = UsdGeom.Imageable(ball).GetVisibilityAttr()
    assert [visibility.Get(k) for k in (0, 9, 10, rec.frames - 1)] == ["invisible", "invisible", "inherited", "inherited"]
    assert UsdGeom.Imageable(stage.GetPrimAtPath("/World/Balls/ball_0")).GetVisibilityAttr().Get(0) == "inherited"
    translate = ball.GetAttribute("xformOp:translate")
    for k in (0, 9):
        np.testing.assert_allclose(translate.Get(k), rec.ball_pos[10, 1])
    lo, hi = np.array(UsdGeom.Mesh(stage.GetPrimAtPath("/World/Ground")).GetExtentAttr().Get())
    assert np.abs(np.concatenate([lo, hi])).max() < 10.0


def key_points(shape):
    """(points in the gprim's own space, the same points in the body frame [m]) of the export's local convention:
    sphere centre at the origin; capsule p1 -> p2 along +z; box = the cube [-1, 1]^3."""
    if shape.type == "sphere":
        return [(0, 0, 0)], [shape.center]
    if shape.type == "capsule":
        half = np.linalg.norm(np.subtract(shape.p2, shape.p1)) / 2
        return [(0, 0, -half), (0, 0, half)], [shape.p1, shape.p2]
    return [(-1, -1, -1), (1, 1, 1), (1, -1, -1)], [shape.corner_min, shape.corner_max,
                                                   (shape.corner_max[0], *shape.corner_min[1:])]  # fmt: skip


def shape_prims(stage, model):
    """(prim, ShapeConfig, body index) of every character shape, in model order."""
    count: dict[int, int] = {}
    out = []
    for b, shape in model.shapes:
        k = count[b] = count.get(b, -1) + 1
        prim = stage.GetPrimAtPath(f"/World/Character/{model.body_names[b]}/{shape.type}{k}")
        assert prim, (model.body_names[b], shape)
        out.append((prim, shape, b))
    return out


@pytest.mark.parametrize("frame", [0, 60])
def test_shape_world_placement(stage, model, recording, frame):
    cache = UsdGeom.XformCache(Usd.TimeCode(frame))
    for prim, shape, b in shape_prims(stage, model):
        local, body_pts = key_points(shape)
        to_world = cache.GetLocalToWorldTransform(prim)
        got = np.array([to_world.Transform(Gf.Vec3d(*p)) for p in local])
        want = recording.body_pos[frame, b] + rotate(recording.body_quat[frame, b], np.asarray(body_pts, float))
        np.testing.assert_allclose(got, want, atol=1e-9, err_msg=str(prim.GetPath()))


def test_implicit_geometry(model, recording, tmp_path):
    stage = written_stage(model, recording, tmp_path / "w.usda")
    for prim, shape, _ in shape_prims(stage, model):
        if shape.type == "sphere":
            assert UsdGeom.Sphere(prim).GetRadiusAttr().Get() == shape.radius
        elif shape.type == "capsule":
            capsule = UsdGeom.Capsule(prim)
            length = np.linalg.norm(np.subtract(shape.p2, shape.p1))
            assert capsule.GetAxisAttr().Get() == "Z" and capsule.GetRadiusAttr().Get() == shape.radius
            assert capsule.GetHeightAttr().Get() == pytest.approx(length)
        else:
            assert UsdGeom.Cube(prim).GetSizeAttr().Get() == 2.0


def surface_distance(shape, p):
    """Distance of local points p (n, 3) from the shape's local surface (sphere, capsule along z, cube [-1, 1]^3)."""
    if shape.type == "box":
        return np.abs(np.abs(p).max(1) - 1)
    half = np.linalg.norm(np.subtract(shape.p2, shape.p1)) / 2 if shape.type == "capsule" else 0.0
    axis = np.c_[np.zeros((len(p), 2)), np.clip(p[:, 2], -half, half)]
    return np.abs(np.linalg.norm(p - axis, axis=1) - shape.radius)


def test_mesh_geometry_closed_outward(model, recording, tmp_path):
    stage = written_stage(model, recording, tmp_path / "w.usdc", shapes="mesh")
    for prim, shape, _ in shape_prims(stage, model):
        mesh = UsdGeom.Mesh(prim)
        assert mesh, prim.GetPath()
        p = np.array(mesh.GetPointsAttr().Get(), float)
        counts, idx = mesh.GetFaceVertexCountsAttr().Get(), np.array(mesh.GetFaceVertexIndicesAttr().Get())
        normals = np.array(mesh.GetNormalsAttr().Get(), float)
        faces = np.split(idx, np.cumsum(counts)[:-1])
        assert surface_distance(shape, p).max() < 1e-6
        np.testing.assert_allclose(mesh.GetExtentAttr().Get(), [p.min(0), p.max(0)], atol=1e-6)
        # closed and consistently wound: every directed edge once, and its reverse once
        edges = [(f[i], f[(i + 1) % len(f)]) for f in faces for i in range(len(f))]
        assert len(set(edges)) == len(edges) and {(b, a) for a, b in edges} == set(edges)
        interpolation = mesh.GetNormalsInterpolation()
        assert interpolation in ("faceVarying", "vertex")
        corner_normals = normals if interpolation == "faceVarying" else normals[idx]
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1, atol=1e-6)
        start = 0
        for f in faces:
            q = p[f]
            newell = np.cross(q, np.roll(q, -1, axis=0)).sum(0)  # area-weighted face normal, right-handed winding
            assert newell @ q.mean(0) > 0, prim.GetPath()  # convex, origin inside: outward
            assert np.all(corner_normals[start : start + len(f)] @ newell > 0)
            start += len(f)


def test_materials_and_colours(stage, model):
    side = {"l": "BodyLeft", "r": "BodyRight"}  # lFoot, rFoot, ...; pelvis, torso, head: BodyCenter
    for prim, _, b in shape_prims(stage, model) + [(stage.GetPrimAtPath("/World/Ground"), None, None)]:
        assert prim.HasAPI(UsdShade.MaterialBindingAPI)
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        want = "Ground" if b is None else side.get(model.body_names[b][0], "BodyCenter")
        assert material.GetPath() == f"/World/Looks/{want}", prim.GetPath()
        assert len(UsdGeom.Gprim(prim).GetDisplayColorAttr().Get()) == 1
    liquid, _ = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/Liquid")).ComputeBoundMaterial()
    shader = UsdShade.Shader(stage.GetPrimAtPath(liquid.GetPath().AppendChild("PreviewSurface")))
    assert shader.GetIdAttr().Get() == "UsdPreviewSurface"
    assert shader.GetInput("opacity").Get() == pytest.approx(usd_export.LIQUID_OPACITY)


def liquid_translate(stage):
    (op,) = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Liquid")).GetOrderedXformOps()
    return op


def test_liquid_level_ramp_is_sampled(stage, recording):
    op = liquid_translate(stage)
    assert op.GetTimeSamples() == list(range(recording.frames))
    np.testing.assert_allclose([op.Get(k)[1] for k in range(recording.frames)], recording.liquid_level, atol=1e-12)
    assert recording.liquid_level[0] == 0.2 and recording.liquid_level[-1] == 0.8
    assert UsdGeom.Imageable(stage.GetPrimAtPath("/World/Liquid")).ComputeVisibility() == UsdGeom.Tokens.inherited


@pytest.mark.parametrize("level, visibility", [(0.5, UsdGeom.Tokens.inherited), (0.0, UsdGeom.Tokens.invisible)])
def test_constant_liquid_level_not_animated(model, tmp_path, level, visibility):
    stage = written_stage(model, make_recording(model, (level, level), balls=False), tmp_path / "w.usda")
    op = liquid_translate(stage)
    assert op.GetNumTimeSamples() == 0 and op.Get() == Gf.Vec3d(0, level, 0)
    assert UsdGeom.Imageable(stage.GetPrimAtPath("/World/Liquid")).ComputeVisibility() == visibility
    assert not stage.GetPrimAtPath("/World/Balls")


def test_ground_under_the_motion(stage, recording):
    lo, hi = np.array(UsdGeom.Mesh(stage.GetPrimAtPath("/World/Ground")).GetExtentAttr().Get())
    xyz = recording.body_pos.reshape(-1, 3)
    assert lo[1] == hi[1] == 0
    assert np.all(lo[[0, 2]] < xyz[:, [0, 2]].min(0)) and np.all(hi[[0, 2]] > xyz[:, [0, 2]].max(0))


def test_custom_layer_data(stage, model, recording):
    data = stage.GetRootLayer().customLayerData
    assert data["warpwalk_version"] == ww.__version__
    assert data["fps"] == recording.fps and data["frames"] == recording.frames
    assert list(data["bodies"]) == model.body_names and data["start_time_s"] == recording.time[0]
    assert data["speed"] == 1.25 and data["level"] == 0.5 and data["name"] == "walk"
    assert list(data["parameters"]) == [0.0, 1.0, 2.0]
    assert data["liquid"] == {"density": 1000.0, "viscosity": 1e-3}


def test_unstorable_metadata_is_an_error(model, recording, tmp_path):
    bad = make_recording(model)
    bad.metadata["matrix"] = np.eye(2)
    with pytest.raises(TypeError, match="cannot be stored"):
        export_usd(model, bad, tmp_path / "w.usda")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["walk.obj", "walk", "walk.usd.json"])
def test_unknown_extension(model, recording, tmp_path, name):
    with pytest.raises(ww.UserError) as e:
        export_usd(model, recording, tmp_path / name)
    msg = str(e.value)
    assert "\n" not in msg and name in msg and all(x in msg for x in (".usda", ".usdc", ".usdz"))
    assert list(tmp_path.iterdir()) == []


def test_missing_directory(model, recording, tmp_path):
    with pytest.raises(ww.UserError, match="does not exist"):
        export_usd(model, recording, tmp_path / "no" / "walk.usdc")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("ext", [".usda", ".usdz"])
def test_failure_mid_write_leaves_old_file(model, recording, tmp_path, monkeypatch, ext):
    target = tmp_path / f"walk{ext}"
    target.write_bytes(b"old")

    def fail(*args):
        raise RuntimeError("disk full")

    monkeypatch.setattr(usd_export.Sdf.Layer, "Export", fail)
    with pytest.raises(RuntimeError, match="disk full"):
        export_usd(model, recording, target)
    assert list(tmp_path.iterdir()) == [target] and target.read_bytes() == b"old"
