"""Scene exporters (GLB, MJCF, USD), the dispatcher and `tabletop export`, on a real composed scene."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from scene_gen.export import FORMATS, export_glb, export_mjcf, export_scene, export_usd, infer_format
from scene_gen.export._common import parse_node_name, rigid_properties
from scene_gen.export.cli import register_export
from toolkit.contracts import Scene, save
from toolkit.errors import ConfigError, FormatError, OutputError, ToolkitError
from toolkit.taxonomy import class_name


@pytest.fixture(scope="module")
def coacd_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("coacd")


@pytest.fixture(scope="module")
def scene(coacd_cache) -> Scene:
    """A composed scene settled in MuJoCo with the same CoACD hulls the MJCF export uses."""
    from scene_gen.assets.collision import DecompositionCache
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.scenes.build import build_scene

    cfg = resolve_generate_config("vanilla", None, ("physics.collision=fast",))
    return build_scene("id0", 123, cfg, cache=DecompositionCache(coacd_cache)).scene


@pytest.fixture(scope="module")
def mjcf_path(scene, coacd_cache, tmp_path_factory) -> Path:
    return export_mjcf(scene, tmp_path_factory.mktemp("mjcf") / "scene.xml", cache=coacd_cache)


def _tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _quat_angle(q1: np.ndarray, q2: np.ndarray) -> float:
    return 2.0 * float(np.arccos(np.clip(abs(np.dot(q1 / np.linalg.norm(q1), q2 / np.linalg.norm(q2))), 0.0, 1.0)))


def _mat_quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).reshape(9))
    return q


# --------------------------------------------------------------------------------------------- GLB


def test_glb_reloads_with_the_same_instances_and_world_vertices(scene, tmp_path):
    import trimesh

    path = export_glb(scene, tmp_path / "scene.glb")
    loaded = trimesh.load(path, force="scene")
    names = list(loaded.graph.nodes_geometry)
    parsed = [parse_node_name(n) for n in names]
    assert None not in parsed
    assert Counter((i, c) for _, i, c in parsed) == Counter((e.instance_id, e.class_id) for e in scene.elements)
    for name, (index, _, _) in zip(names, parsed, strict=True):
        element = scene.elements[index]
        assert name == f"e{index:03d}_inst{element.instance_id}_cls{element.class_id}"  # the documented format
        transform, geom = loaded.graph[name]
        mesh = loaded.geometry[geom]
        world = mesh.vertices @ transform[:3, :3].T + transform[:3, 3]
        np.testing.assert_allclose(world, element.world_vertices(), atol=1e-5)
        assert mesh.metadata["instance_id"] == element.instance_id
        assert mesh.metadata["class_id"] == element.class_id
        assert mesh.metadata["class_name"] == class_name(element.class_id)
        np.testing.assert_array_equal(mesh.visual.vertex_colors[:, :3], element.asset.vertex_colors)


def test_glb_is_byte_deterministic(scene, tmp_path):
    a = export_glb(scene, tmp_path / "a.glb").read_bytes()
    b = export_glb(scene, tmp_path / "b.glb").read_bytes()
    assert a == b and len(a) > 1000


# -------------------------------------------------------------------------------------------- MJCF


def test_mjcf_loads_from_another_cwd_with_scene_poses_names_and_labels(scene, mjcf_path, tmp_path, monkeypatch):
    import mujoco

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    assert (mjcf_path.parent / "scene_assets").is_dir()
    # a relative path to the XML from yet another folder also resolves the meshes
    monkeypatch.chdir(mjcf_path.parent.parent)
    mujoco.MjModel.from_xml_path(str(mjcf_path.relative_to(mjcf_path.parent.parent)))

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert model.nbody == 1 + len(scene.elements)
    expected = [f"bg{i}_{class_name(e.class_id)}" for i, e in enumerate(scene.background)]
    expected += [f"obj{e.instance_id}_{class_name(e.class_id)}" for e in scene.objects]
    assert [model.body(b).name for b in range(1, model.nbody)] == expected
    for b, element in enumerate(scene.elements, start=1):
        assert tuple(model.body_user[b]) == (element.instance_id, element.class_id)
        name = model.body(b).name
        assert tuple(model.numeric(f"{name}:ids").data) == (element.instance_id, element.class_id)
        T = element.T_world_from_object
        np.testing.assert_allclose(data.xpos[b], T[:3, 3], atol=1e-3)
        assert _quat_angle(data.xquat[b], _mat_quat(T[:3, :3])) < 1e-4
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
        collision = [g for g in geoms if model.geom_group[g] == 3]
        visual = [g for g in geoms if model.geom_group[g] == 1]
        assert collision and len(visual) == 1 and len(geoms) == len(collision) + 1
        assert all(model.geom_contype[g] == 1 and model.geom_conaffinity[g] == 1 for g in collision)
        assert model.geom_contype[visual[0]] == 0 and model.geom_conaffinity[visual[0]] == 0
        props = rigid_properties(element)
        assert model.geom_friction[collision[0], 0] == pytest.approx(props.friction)
        if element.instance_id == 0:
            assert model.body_jntnum[b] == 0  # static background
        else:
            assert model.body_jntnum[b] == 1 and model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_FREE
            assert model.body_mass[b] == pytest.approx(props.mass, rel=1e-4)
            np.testing.assert_allclose(data.xipos[b], T[:3, :3] @ props.com + T[:3, 3], atol=1e-5)


def test_mjcf_settled_scene_stays_at_rest_on_the_table(scene, mjcf_path):
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    start_pos, start_quat = data.xpos.copy(), data.xquat.copy()
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    first = 1 + len(scene.background)
    for b in range(first, model.nbody):
        moved = data.xpos[b] - start_pos[b]
        assert abs(moved[2]) < 2e-3, (model.body(b).name, moved)
        assert np.linalg.norm(moved[:2]) < 5e-3, (model.body(b).name, moved)
        assert _quat_angle(data.xquat[b], start_quat[b]) < 0.02, model.body(b).name
        assert data.xpos[b][2] > scene.table_top_height - 2e-3
        assert np.linalg.norm(data.cvel[b]) < 0.05  # settled, not bouncing
    assert data.ncon > 0  # the objects are held up by contacts with the table


def test_mjcf_is_byte_deterministic_and_independent_of_the_folder(scene, mjcf_path, coacd_cache, tmp_path):
    first = _tree_bytes(mjcf_path.parent)
    again = export_mjcf(scene, mjcf_path, cache=coacd_cache)
    assert _tree_bytes(again.parent) == first
    other = export_mjcf(scene, tmp_path / "x" / "scene.xml", cache=coacd_cache)
    assert _tree_bytes(other.parent) == first
    assert not any(".tmp-" in name for name in first)


# --------------------------------------------------------------------------------------------- USD


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_usd_reopens_with_labels_world_points_and_physics(scene, tmp_path, suffix):
    from pxr import Usd, UsdGeom, UsdPhysics

    path = export_usd(scene, tmp_path / f"scene{suffix}")
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetPath() == "/World"
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == len(scene.elements)
    seen = Counter()
    for prim in meshes:
        index = prim.GetAttribute("tabletop:element_index").Get()
        element = scene.elements[index]
        seen[(prim.GetAttribute("tabletop:instance_id").Get(), prim.GetAttribute("tabletop:class_id").Get())] += 1
        assert prim.GetAttribute("tabletop:instance_id").Get() == element.instance_id
        assert prim.GetAttribute("tabletop:class_id").Get() == element.class_id
        assert prim.GetAttribute("tabletop:class_name").Get() == class_name(element.class_id)
        assert prim.GetAttribute("semantic:Semantics:params:semanticType").Get() == "class"
        assert prim.GetAttribute("semantic:Semantics:params:semanticData").Get() == class_name(element.class_id)
        assert "SemanticsAPI:Semantics" in prim.GetMetadata("apiSchemas").ApplyOperations([])
        T = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
        points = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), np.float64)
        np.testing.assert_allclose(points @ T[:3, :3].T + T[:3, 3], element.world_vertices(), atol=1e-6)
        np.testing.assert_array_equal(np.array(UsdGeom.Mesh(prim).GetFaceVertexIndicesAttr().Get()),
                                      element.asset.faces.reshape(-1))
        colors = np.array(UsdGeom.PrimvarsAPI(prim).GetPrimvar("displayColor").Get())
        np.testing.assert_allclose(colors * 255.0, element.asset.vertex_colors, atol=1e-3)
        assert prim.HasAPI(UsdPhysics.CollisionAPI)
        assert UsdPhysics.MeshCollisionAPI(prim).GetApproximationAttr().Get() == "convexDecomposition"
        is_object = element.instance_id >= 1
        assert prim.HasAPI(UsdPhysics.RigidBodyAPI) == is_object
        assert prim.HasAPI(UsdPhysics.MassAPI) == is_object
        if is_object:
            mass = UsdPhysics.MassAPI(prim).GetMassAttr().Get()
            assert mass == pytest.approx(rigid_properties(element).mass, rel=1e-6)
    assert seen == Counter((e.instance_id, e.class_id) for e in scene.elements)
    physics = [p for p in stage.Traverse() if p.IsA(UsdPhysics.Scene)]
    assert len(physics) == 1
    ps = UsdPhysics.Scene(physics[0])
    assert tuple(ps.GetGravityDirectionAttr().Get()) == (0.0, 0.0, -1.0)
    assert ps.GetGravityMagnitudeAttr().Get() == pytest.approx(9.81)


@pytest.mark.parametrize("suffix", [".usda", ".usdc"])
def test_usd_is_byte_deterministic(scene, tmp_path, suffix):
    a = export_usd(scene, tmp_path / f"a{suffix}").read_bytes()
    b = export_usd(scene, tmp_path / f"b{suffix}").read_bytes()
    assert a == b


# -------------------------------------------------------------------------------- dispatcher and CLI


def test_format_is_inferred_from_the_suffix_and_bad_formats_are_refused(scene, tmp_path):
    assert infer_format("x.usdc") == "usd" and infer_format("x.XML") == "mjcf" and infer_format("x.glb") == "glb"
    assert set(FORMATS) == {"usd", "mjcf", "glb"}
    out = export_scene(scene, tmp_path / "s.glb")
    assert out.is_file()
    with pytest.raises(ConfigError, match=r"s\.obj"):
        export_scene(scene, tmp_path / "s.obj")
    with pytest.raises(ConfigError, match="unknown export format 'fbx'"):
        export_scene(scene, tmp_path / "s.glb", fmt="fbx")
    with pytest.raises(ConfigError, match="suffix"):
        export_scene(scene, tmp_path / "s.xml", fmt="usd")
    with pytest.raises(ConfigError, match="preset"):
        export_scene(scene, tmp_path / "s.xml", preset="nope")
    assert not (tmp_path / "s.xml").exists() and not (tmp_path / "s_assets").exists()


def _cli(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="tabletop")
    register_export(parser.add_subparsers(dest="command"))
    return parser.parse_args(argv)


def test_cli_exports_a_scene_file_and_a_sidecar_folder(scene, tmp_path, capsys):
    save(scene, tmp_path / "id0.npz")
    args = _cli(["export", str(tmp_path / "id0.npz"), "--format", "glb", "--out", str(tmp_path / "o" / "s.glb")])
    assert args.func(args) == 0
    assert (tmp_path / "o" / "s.glb").read_bytes() == export_glb(scene, tmp_path / "ref.glb").read_bytes()
    side = tmp_path / "sidecar"
    side.mkdir()
    save(scene, side / "scene.npz")
    args = _cli(["export", str(side), "--out", str(tmp_path / "o" / "s.usda")])
    assert args.func(args) == 0
    assert (tmp_path / "o" / "s.usda").read_bytes() == export_usd(scene, tmp_path / "ref.usda").read_bytes()
    assert "wrote" in capsys.readouterr().out


def test_cli_errors_are_one_line_and_name_the_file(scene, tmp_path):
    from toolkit.contracts import MeshAsset

    save(scene, tmp_path / "id0.npz")
    asset = scene.objects[0].asset
    save(MeshAsset(asset.name, asset.class_id, asset.vertices, asset.faces, asset.vertex_colors), tmp_path / "mesh.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    (tmp_path / "a_file").write_text("x")
    cases = [
        (["export", str(tmp_path / "mesh.npz"), "--out", str(tmp_path / "o.glb")], FormatError, "mesh.npz"),
        (["export", str(tmp_path / "junk.npz"), "--out", str(tmp_path / "o.glb")], FormatError, "junk.npz"),
        (["export", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "o.glb")], FormatError, "missing.npz"),
        (["export", str(tmp_path), "--out", str(tmp_path / "o.glb")], FormatError, "scene.npz"),
        (["export", str(tmp_path / "id0.npz"), "--out", str(tmp_path / "o.fbx")], ConfigError, "o.fbx"),
        (["export", str(tmp_path / "id0.npz"), "--out", str(tmp_path / "a_file" / "o.glb")], OutputError, "a_file"),
    ]
    for argv, error, name in cases:
        args = _cli(argv)
        with pytest.raises(error) as info:
            args.func(args)
        assert isinstance(info.value, ToolkitError)
        message = str(info.value)
        assert name in message and "\n" not in message, message
    assert not (tmp_path / "o.glb").exists()
