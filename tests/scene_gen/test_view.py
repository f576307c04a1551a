"""`tabletop view`: rerun recordings of generated scenes, read back headless with rerun.chunk.RrdReader.

Every check compares the recording with an independent reading of the dataset: the Scene contract
(scene.npz), scene.json and the TO-Scene .npz read with numpy.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rrd_readback import read_rrd, vecs

from scene_gen.dataset.view_cli import element_entity
from toolkit.cli.main import main
from toolkit.contracts import Scene, load

SCENE = "id0"


# ----------------------------------------------------------------------------------------- helpers




def image(entities, path: str, component: str, dtype, channels: int = 1) -> np.ndarray:
    fmt = entities[path][f"{component}:format"][0].as_py()
    buf = np.frombuffer(np.asarray(entities[path][f"{component}:buffer"].values), dtype)
    shape = (fmt["height"], fmt["width"]) + ((channels,) if channels > 1 else ())
    return buf.reshape(shape)


def camera_of(entities, path: str):
    """(T_world_from_camera, K, width, height) read back from a camera entity (rerun matrices are column-major)."""
    c = entities[path]
    T = np.eye(4)
    T[:3, :3] = vecs(c["Transform3D:mat3x3"], 9)[0].reshape(3, 3).T
    T[:3, 3] = vecs(c["Transform3D:translation"], 3)[0]
    K = vecs(c["Pinhole:image_from_camera"], 9)[0].reshape(3, 3).T
    w, h = vecs(c["Pinhole:resolution"], 2)[0].astype(int)
    return T, K, int(w), int(h)


def rgba_to_rgb(packed) -> np.ndarray:
    p = np.asarray(packed).astype(np.uint32)
    return np.stack([(p >> 24) & 255, (p >> 16) & 255, (p >> 8) & 255], axis=1).astype(np.uint8)


def cameras_under(entities) -> list[str]:
    return sorted(p for p in entities if re.fullmatch(r"/world/cameras/[^/]+", p))


def sidecar(root: Path, scene: str = SCENE) -> Path:
    return next(root.glob(f"sidecar/TO-*/{scene}"))


def cloud_file(root: Path, scene: str = SCENE) -> Path:
    return next(root.glob(f"TO-*/*/{scene}.npz"))


def view(*args: str) -> int:
    return main(["view", *map(str, args)])


def rerun_cli() -> list[str]:
    exe = Path(sys.executable).with_name("rerun")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "rerun"]


@pytest.fixture(scope="module")
def recording(small_dataset, tmp_path_factory) -> Path:
    """The full recording of scene id0 (every view re-rendered)."""
    out = tmp_path_factory.mktemp("view") / "nested" / f"{SCENE}.rrd"
    assert view(small_dataset, "--scene", SCENE, "--save", out) == 0
    return out


@pytest.fixture(scope="module")
def entities(recording):
    return read_rrd(recording)


# ----------------------------------------------------------------------------------------- acceptance


def test_recording_lists_every_entity_and_verifies(recording, entities, small_dataset, tmp_path):
    side = sidecar(small_dataset)
    scene = load(Scene, side / "scene.npz")
    record = json.loads((side / "scene.json").read_text())

    meshes = sorted(p for p in entities if p.startswith("/world/meshes/"))
    assert len(meshes) == len(scene.elements) > 1
    assert meshes == sorted(f"/world/meshes/{element_entity(i, e)}" for i, e in enumerate(scene.elements))
    for p in meshes:
        assert {"Mesh3D:vertex_positions", "Mesh3D:triangle_indices", "Mesh3D:vertex_colors"} <= set(entities[p])

    cams = cameras_under(entities)
    assert [c.rsplit("/", 1)[1] for c in cams] == [c["name"] for c in record["cameras"]]
    assert len(cams) == record["config"]["sensor"]["num_views"] == 6
    for c in cams:
        assert {"Transform3D:mat3x3", "Transform3D:translation", "Pinhole:image_from_camera",
                "Pinhole:resolution", "Pinhole:camera_xyz"} <= set(entities[c])
        assert "Image:buffer" in entities[f"{c}/rgb"]
        assert "DepthImage:buffer" in entities[f"{c}/depth"]
        assert "SegmentationImage:buffer" in entities[f"{c}/instance"]

    n = len(np.load(cloud_file(small_dataset))["xyz"])
    for p in ("/world/cloud/class", "/world/cloud/instance"):
        assert {"Points3D:positions", "Points3D:class_ids"} <= set(entities[p])
        assert len(vecs(entities[p]["Points3D:positions"], 3)) == n
    assert "Points3D:colors" in entities["/world/cloud/rgb"]
    assert {"Boxes3D:centers", "Boxes3D:half_sizes", "Boxes3D:class_ids"} <= set(entities["/world/bboxes"])
    assert "AnnotationContext:context" in entities["/world"]
    assert not list(recording.parent.glob("*.tmp-*"))

    env = {"XDG_CONFIG_HOME": str(tmp_path / "cfg"), "XDG_DATA_HOME": str(tmp_path / "data"),
           "HOME": str(tmp_path), "PATH": "/usr/bin:/bin"}
    done = subprocess.run([*rerun_cli(), "rrd", "verify", str(recording)], capture_output=True, text=True,
                          timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    assert "1 file verified without error" in done.stdout + done.stderr


def test_meshes_are_the_scene_elements_in_the_world_frame(entities, small_dataset):
    scene = load(Scene, sidecar(small_dataset) / "scene.npz")
    for i, element in enumerate(scene.elements):
        c = entities[f"/world/meshes/{element_entity(i, element)}"]
        T = element.T_world_from_object
        expected = element.asset.vertices @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(vecs(c["Mesh3D:vertex_positions"], 3), expected, atol=1e-5)
        np.testing.assert_array_equal(vecs(c["Mesh3D:triangle_indices"], 3), element.asset.faces)
        np.testing.assert_array_equal(rgba_to_rgb(c["Mesh3D:vertex_colors"]), element.asset.vertex_colors)


def test_cameras_are_the_recorded_poses_and_their_depth_and_instances_agree_with_the_cloud(entities, small_dataset):
    """Project the TO-Scene cloud into every logged camera: about half its points land on a depth pixel
    within 1 cm of their own depth (the rest are occluded or noisy), and there the instance image names the
    point's instance. The same depth under the next camera's pose agrees almost nowhere."""
    record = json.loads((sidecar(small_dataset) / "scene.json").read_text())
    npz = np.load(cloud_file(small_dataset))
    xyz, instance = npz["xyz"].astype(np.float64), npz["instance_label"]
    k = record["intrinsics"]
    names = [c["name"] for c in record["cameras"]]

    def agreement(T, K, w, h, depth, inst=None):
        pc = (xyz - T[:3, 3]) @ T[:3, :3]  # camera frame: R^T (p - t)
        z = pc[:, 2]
        ok = z > 0.05
        zs = np.where(ok, z, 1.0)
        u = np.rint(K[0, 0] * pc[:, 0] / zs + K[0, 2]).astype(int)
        v = np.rint(K[1, 1] * pc[:, 1] / zs + K[1, 2]).astype(int)
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        d = np.zeros_like(z)
        d[ok] = depth[v[ok], u[ok]]
        ok &= d > 0
        near = ok & (np.abs(d - z) < 0.01)
        same = None if inst is None else float(np.mean(inst[v[near], u[near]] == instance[near]))
        median = float(np.median(np.abs(d - z)[near])) if near.any() else np.nan  # none agree under a wrong pose
        return near.sum() / max(ok.sum(), 1), same, median

    for i, cam in enumerate(record["cameras"]):
        path = f"/world/cameras/{cam['name']}"
        T, K, w, h = camera_of(entities, path)
        np.testing.assert_allclose(T, np.asarray(cam["T_world_from_camera"]), atol=1e-6)
        np.testing.assert_allclose(K, [[k["fx"], 0, k["cx"]], [0, k["fy"], k["cy"]], [0, 0, 1]], rtol=1e-6)
        assert (w, h) == (k["width"], k["height"]) == (424, 240)
        depth = image(entities, f"{path}/depth", "DepthImage", np.float32)
        inst = image(entities, f"{path}/instance", "SegmentationImage", np.uint16)
        rgb = image(entities, f"{path}/rgb", "Image", np.uint8, 3)
        assert depth.shape == inst.shape == rgb.shape[:2] == (h, w) and rgb.std() > 5
        near, same, median = agreement(T, K, w, h, depth, inst)
        assert near > 0.25, (cam["name"], near)
        assert same > 0.95, (cam["name"], same)
        assert median < 0.005, (cam["name"], median)
        T_next = camera_of(entities, f"/world/cameras/{names[(i + 1) % len(names)]}")[0]
        wrong, _, _ = agreement(T_next, K, w, h, depth)
        assert wrong < 0.1, (cam["name"], wrong)


def test_views_are_deterministic_and_limited_by_max_views(entities, small_dataset, tmp_path):
    out = tmp_path / "two.rrd"
    assert view(small_dataset, "--scene", SCENE, "--save", out, "--max-views", "2") == 0
    two = read_rrd(out)
    cams = cameras_under(two)
    assert len(cams) == 6
    with_images = [c for c in cams if f"{c}/depth" in two]
    assert with_images == cams[:2]
    for c in with_images:
        for child, comp in (("rgb", "Image"), ("depth", "DepthImage"), ("instance", "SegmentationImage")):
            a = np.asarray(two[f"{c}/{child}"][f"{comp}:buffer"].values)
            b = np.asarray(entities[f"{c}/{child}"][f"{comp}:buffer"].values)
            np.testing.assert_array_equal(a, b)  # re-rendered twice, same bytes

    out = tmp_path / "none.rrd"
    assert view(sidecar(small_dataset), "--save", out, "--no-views") == 0
    none = read_rrd(out)
    assert len(cameras_under(none)) == 6
    assert not [p for p in none if re.fullmatch(r"/world/cameras/[^/]+/(rgb|depth|instance)", p)]
    assert sorted(p for p in none if p.startswith("/world/meshes/")) == sorted(
        p for p in entities if p.startswith("/world/meshes/"))


def test_scene_json_path_and_numeric_scene_id_resolve_to_the_same_scene(small_dataset, tmp_path):
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    assert view(sidecar(small_dataset) / "scene.json", "--save", a, "--no-views") == 0
    assert view(small_dataset, "--scene", "0", "--save", b, "--no-views") == 0
    ea, eb = read_rrd(a), read_rrd(b)
    assert sorted(ea) == sorted(eb)
    assert len([p for p in ea if p.startswith("/world/meshes/")]) == len(load(Scene, sidecar(small_dataset) / "scene.npz").elements)


def test_a_toscene_npz_gives_its_cloud_and_boxes_only(small_dataset, tmp_path, capsys):
    src = cloud_file(small_dataset)
    out = tmp_path / "cloud.rrd"
    assert view(src, "--save", out) == 0
    assert "sidecar" in capsys.readouterr().err  # the note that points to the meshes and cameras
    e = read_rrd(out)
    assert not [p for p in e if p.startswith(("/world/meshes", "/world/cameras"))]
    npz = np.load(src)
    np.testing.assert_array_equal(vecs(e["/world/cloud/rgb"]["Points3D:positions"], 3), npz["xyz"].astype(np.float32))
    np.testing.assert_array_equal(rgba_to_rgb(e["/world/cloud/rgb"]["Points3D:colors"]), npz["color"].astype(np.uint8))
    np.testing.assert_array_equal(np.asarray(e["/world/cloud/class"]["Points3D:class_ids"]), npz["semantic_label"])
    np.testing.assert_array_equal(np.asarray(e["/world/cloud/instance"]["Points3D:class_ids"]), npz["instance_label"])
    box = npz["bbox"]
    assert len(box) > 0
    np.testing.assert_allclose(vecs(e["/world/bboxes"]["Boxes3D:centers"], 3), box[:, :3], atol=1e-6)
    np.testing.assert_allclose(vecs(e["/world/bboxes"]["Boxes3D:half_sizes"], 3), box[:, 3:6] / 2, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(e["/world/bboxes"]["Boxes3D:class_ids"]), box[:, 6].astype(int))


# ----------------------------------------------------------------------------------------- bad input


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display detection is for Linux")
def test_spawn_without_a_display_says_to_save_instead(small_dataset, tmp_path, monkeypatch, capsys):
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(var, raising=False)
    out = tmp_path / "x.rrd"
    assert view(small_dataset, "--scene", SCENE, "--spawn", "--no-views") == 2
    assert "--save" in _one_line_error(capsys)
    assert view(small_dataset, "--scene", SCENE, "--spawn", "--save", out, "--no-views") == 2
    assert "no display" in _one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tabletop view: error: "), err
    return err[0]


def _bad_cases(root: Path, tmp: Path) -> list[tuple[list[object], str, Path]]:
    not_toscene = tmp / "other.npz"
    np.savez(not_toscene, points=np.zeros((4, 3)))
    text = tmp / "notes.txt"
    text.write_text("hello")
    a_file = tmp / "a_file"
    a_file.write_text("x")
    a_dir = tmp / "a_dir.rrd"
    a_dir.mkdir()
    out = tmp / "out.rrd"
    return [
        ([root, "--save", out], "--scene", out),
        ([root, "--scene", "id99", "--save", out], "no scene id99", out),
        ([root, "--scene", "../id0", "--save", out], "scene id", out),
        ([tmp / "missing", "--save", out], "no such file", out),
        ([not_toscene, "--save", out], "missing key 'xyz'", out),
        ([text, "--save", out], "TO-Scene .npz", out),
        ([root, "--scene", SCENE, "--save", a_file / "x.rrd"], "not a writable folder", a_file / "x.rrd"),
        ([root, "--scene", SCENE, "--save", a_dir], "is a folder", a_dir / "x"),
        ([root, "--scene", SCENE, "--save", tmp / "x.png"], ".rrd", tmp / "x.png"),
        ([root, "--scene", SCENE], "--spawn", out),
        ([root, "--scene", SCENE, "--save", out, "--no-views", "--max-views", "1"], "exclude", out),
    ]


def test_bad_input_is_a_one_line_error_with_exit_2_and_writes_nothing(small_dataset, tmp_path, capsys):
    for args, needle, target in _bad_cases(small_dataset, tmp_path):
        before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
        assert view(*args) == 2, args
        line = _one_line_error(capsys)
        assert needle in line, (args, line)
        assert not target.exists(), args
        assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before, args


def _copy_scene(root: Path, dest: Path) -> Path:
    """A dataset under `dest` holding scene id0 only (its sidecar and cloud); returns the sidecar copy."""
    side, cloud = sidecar(root), cloud_file(root)
    copy = dest / side.relative_to(root)
    shutil.copytree(side, copy)
    (dest / cloud.relative_to(root)).parent.mkdir(parents=True)
    shutil.copy(cloud, dest / cloud.relative_to(root))
    return copy


def test_a_sensor_config_this_version_cannot_read_still_shows_without_views(small_dataset, tmp_path, capsys):
    copy = _copy_scene(small_dataset, tmp_path / "ds")
    record = json.loads((copy / "scene.json").read_text())
    record["config"]["sensor"]["hfov_deg"] = 87.0  # a key of an older version
    (copy / "scene.json").write_text(json.dumps(record))
    out = tmp_path / "x.rrd"
    assert view(copy, "--save", out) == 2
    line = _one_line_error(capsys)
    assert "sensor.hfov_deg" in line and "--no-views" in line
    assert not out.exists()
    assert view(copy, "--save", out, "--no-views") == 0
    assert len(cameras_under(read_rrd(out))) == 6


def test_a_failure_while_recording_leaves_the_old_file_untouched(small_dataset, tmp_path, capsys):
    """A camera pose in scene.json that the re-rendered scan does not reproduce stops the command after the
    meshes were logged: the existing output keeps its bytes and no temporary file is left."""
    root = tmp_path / "ds"
    copy = _copy_scene(small_dataset, root)
    record = json.loads((copy / "scene.json").read_text())
    record["cameras"][0]["T_world_from_camera"][0][3] += 0.01
    (copy / "scene.json").write_text(json.dumps(record))
    out = tmp_path / "out" / "old.rrd"
    out.parent.mkdir()
    out.write_bytes(b"previous recording")
    assert view(root, "--scene", SCENE, "--save", out) == 2
    assert "another pose" in _one_line_error(capsys)
    assert out.read_bytes() == b"previous recording"
    assert [p.name for p in out.parent.iterdir()] == ["old.rrd"]
    assert view(root, "--scene", SCENE, "--save", tmp_path / "new" / "deep" / "x.rrd") == 2
    _one_line_error(capsys)
    assert not (tmp_path / "new").exists()  # no empty folders left either
    # without images the same scene records fine
    assert view(copy, "--save", out, "--no-views") == 0
    assert len(cameras_under(read_rrd(out))) == 6
