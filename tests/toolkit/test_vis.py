"""toolkit.vis.rerun_log: labels, normals, and what a recording holds when read back headless."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import trimesh
from rrd_readback import read_rrd, vecs

from toolkit.errors import ConfigError, ContractError, MissingExtraError
from toolkit.taxonomy import NYU40_NAMES, class_name, tabletop_classes
from toolkit.vis import rerun_log as rl


def test_vertex_normals_point_out_of_a_sphere_and_flip_with_the_winding():
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    n = rl.vertex_normals(m.vertices, m.faces)
    radial = m.vertices / np.linalg.norm(m.vertices, axis=1, keepdims=True)
    assert n.dtype == np.float32 and n.shape == m.vertices.shape
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    assert np.min(np.sum(n * radial, axis=1)) > 0.99
    flipped = rl.vertex_normals(m.vertices, m.faces[:, ::-1])
    np.testing.assert_allclose(flipped, -n, atol=1e-6)
    # an unused vertex gets a zero normal, not NaN
    v = np.vstack([m.vertices, [[5.0, 5.0, 5.0]]])
    assert np.all(rl.vertex_normals(v, m.faces)[-1] == 0)


def test_class_ids_map_ignore_to_no_label_and_refuse_what_does_not_fit():
    np.testing.assert_array_equal(rl.to_class_ids([-1, 0, 7, 56, 93]), [rl.NO_LABEL_ID, 0, 7, 56, 93])
    assert rl.to_class_ids(np.zeros((2, 3), np.int32)).dtype == np.uint16
    with pytest.raises(ContractError, match="outside"):
        rl.to_class_ids([-2])
    with pytest.raises(ContractError, match="outside"):
        rl.to_class_ids([rl.NO_LABEL_ID])
    with pytest.raises(ContractError, match="integer"):
        rl.to_class_ids([0.5])


def test_class_descriptions_name_every_raw_id_with_distinct_tabletop_colours():
    desc = {i: (label, color) for i, label, color in rl.class_descriptions()}
    tabletop = [c.id for c in tabletop_classes()]
    assert set(desc) == {0, *NYU40_NAMES, *tabletop, rl.NO_LABEL_ID}
    assert len(tabletop) == 52
    for i in [0, *NYU40_NAMES, *tabletop]:
        assert desc[i][0] == class_name(i)
        assert all(0 <= c <= 255 for c in desc[i][1])
    assert len({desc[i][1] for i in tabletop}) == 52
    assert desc[rl.NO_LABEL_ID][1][3] == 0  # transparent
    assert rl.class_descriptions() == rl.class_descriptions()  # deterministic

    inst = {i: label for i, label, _ in rl.instance_descriptions([-1, 0, 3, 1], {3: "mug"})}
    assert inst == {0: "background", 1: "instance 1", 3: "instance 3 (mug)", rl.NO_LABEL_ID: "no label"}


def test_a_recording_reads_back_with_the_logged_values(tmp_path):
    rng = np.random.default_rng(0)
    m = trimesh.creation.box(extents=(0.2, 0.1, 0.05))
    colors = rng.integers(0, 256, (len(m.vertices), 3), dtype=np.uint8)
    R = trimesh.transformations.rotation_matrix(0.4, [0.3, 1.0, 0.2])[:3, :3]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (0.5, -0.2, 1.1)
    K = np.array([[300.0, 0.0, 101.5], [0.0, 310.0, 79.25], [0.0, 0.0, 1.0]])
    depth = rng.uniform(0.3, 1.0, (60, 80)).astype(np.float32)
    instance = rng.integers(-1, 4, (60, 80))
    xyz = rng.normal(size=(50, 3))
    semantic = rng.choice([0, 7, 56], 50)
    boxes = np.array([[0.1, 0.2, 0.3, 0.04, 0.06, 0.08, 56], [0.0, 0.0, 0.9, 0.1, 0.1, 0.1, 42]])
    out = tmp_path / "r.rrd"
    with rl.open_recording(out) as rec:
        rl.log_world(rec)
        rl.log_mesh(rec, "world/meshes/box", m.vertices, m.faces, colors)
        rl.log_camera(rec, "world/cameras/cam", K, 80, 60, T)
        logged = rl.log_camera_images(rec, "world/cameras/cam", depth=depth, instance=instance)
        rl.log_labelled_cloud(rec, "world/cloud", xyz, semantic=semantic, instance=semantic > 0)
        rl.log_boxes(rec, "world/bboxes", boxes)
    assert logged == ["world/cameras/cam/depth", "world/cameras/cam/instance"]
    assert [p.name for p in tmp_path.iterdir()] == ["r.rrd"]
    e = read_rrd(out)

    np.testing.assert_allclose(vecs(e["/world/meshes/box"]["Mesh3D:vertex_positions"], 3), m.vertices, atol=1e-7)
    packed = np.asarray(e["/world/meshes/box"]["Mesh3D:vertex_colors"]).astype(np.uint32)
    np.testing.assert_array_equal((packed >> 24) & 255, colors[:, 0])
    np.testing.assert_array_equal(packed & 255, 255)
    cam = e["/world/cameras/cam"]
    # rerun stores 3x3 matrices column-major
    np.testing.assert_allclose(vecs(cam["Pinhole:image_from_camera"], 9)[0].reshape(3, 3).T, K, rtol=1e-7)
    np.testing.assert_allclose(vecs(cam["Transform3D:mat3x3"], 9)[0].reshape(3, 3).T, R, atol=1e-7)
    np.testing.assert_allclose(vecs(cam["Transform3D:translation"], 3)[0], T[:3, 3], atol=1e-7)
    np.testing.assert_array_equal(vecs(cam["Pinhole:resolution"], 2)[0], [80, 60])
    got = np.frombuffer(np.asarray(e["/world/cameras/cam/depth"]["DepthImage:buffer"].values), np.float32)
    np.testing.assert_array_equal(got.reshape(60, 80), depth)
    ids = np.frombuffer(np.asarray(e["/world/cameras/cam/instance"]["SegmentationImage:buffer"].values), np.uint16)
    np.testing.assert_array_equal(ids.reshape(60, 80), np.where(instance < 0, rl.NO_LABEL_ID, instance))
    np.testing.assert_array_equal(np.asarray(e["/world/cloud/class"]["Points3D:class_ids"]), semantic)
    assert "AnnotationContext:context" in e["/world/cloud/instance"]
    assert "/world/cloud/rgb" not in e
    np.testing.assert_allclose(vecs(e["/world/bboxes"]["Boxes3D:half_sizes"], 3), boxes[:, 3:6] / 2, atol=1e-7)
    assert np.asarray(e["/world/bboxes"]["Boxes3D:labels"]).tolist() == ["microwave", "bottle"]


def test_an_error_inside_the_recording_leaves_no_file_and_keeps_an_old_one(tmp_path):
    out = tmp_path / "r.rrd"
    with pytest.raises(RuntimeError, match="boom"), rl.open_recording(out) as rec:
        rl.log_world(rec)
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    out.write_bytes(b"old")
    with pytest.raises(ContractError), rl.open_recording(out) as rec:
        rl.log_world(rec)
        rl.log_camera(rec, "world/cam", np.eye(3), 8, 8, np.diag([1.0, 1.0, -1.0, 1.0]))  # not a rotation
    assert out.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.rrd"]


def test_a_recording_needs_a_destination():
    with pytest.raises(ConfigError, match="somewhere"), rl.open_recording(None, spawn=False):
        pass


def test_missing_rerun_names_the_distribution(monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # `import rerun` now raises ImportError
    with pytest.raises(MissingExtraError, match="rerun-sdk"):
        rl.rerun_module()
