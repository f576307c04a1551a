"""Single-frame training clouds (`scene_gen.views.frame_clouds`) from a real sidecar of a composed scene.

The sidecar is what the generator writes (scene.npz + scene.json with seed and sensor config); the rescan
must give the generator's own views, and each cloud must be `tabletop segment`'s frame path on the measured
view, labelled from the renderer's images. Checked against independent computations: the scan run directly,
the renderer's world points of the same pixels (levelled z = world z; distances kept), and the TO-Scene reader.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from toolkit.config import config_to_dict
from toolkit.errors import FormatError

SEED = 3


@pytest.fixture(scope="module")
def sidecar(tmp_path_factory):
    """(sidecar folder, scene, sensor config) of a composed vanilla scene at 424x240, 3 views."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.scenes.compose import compose_scene
    from toolkit.contracts import save
    from toolkit.taxonomy import class_name

    cfg = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=3"))
    scene = compose_scene("id0", SEED, cfg.scene).scene
    root = tmp_path_factory.mktemp("sidecar") / "TO-vanilla" / "id0"
    root.mkdir(parents=True)
    save(scene, root / "scene.npz")
    record = {"seed": SEED, "split": "train", "config": {"sensor": config_to_dict(cfg.sensor)},
              "objects": [{"instance_id": o.instance_id, "class_name": class_name(o.class_id)} for o in scene.objects]}
    (root / "scene.json").write_text(json.dumps(record))
    return root, scene, cfg.sensor


def _world_points(view, pixel):
    k = view.camera.intrinsics
    z = view.depth.astype(np.float64).ravel()[pixel]
    v, u = np.divmod(pixel, k.width)
    cam = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=1)
    T = np.asarray(view.camera.T_world_from_camera, np.float64)
    return cam @ T[:3, :3].T + T[:3, 3]


def test_rescan_gives_the_generators_views(sidecar):
    from scene_gen.sensor.scan import scan_scene
    from scene_gen.views.frame_clouds import sidecar_classes, sidecar_views

    root, scene, sensor = sidecar
    direct = [v.measured for v in scan_scene(scene, sensor, SEED)]
    got = list(sidecar_views(root, [0, 2]))
    assert [g.index for g in got] == [0, 2] and [g.name for g in got] == ["id0_v0", "id0_v2"]
    for g in got:
        assert np.array_equal(g.view.depth, direct[g.index].depth)
        assert np.array_equal(g.view.color, direct[g.index].color)
    assert len(list(sidecar_views(root))) == 3
    from toolkit.taxonomy import class_name

    assert sidecar_classes(root) == {class_name(o.class_id) for o in scene.objects}


def test_frame_cloud_is_the_frame_path_with_the_renderers_labels(sidecar, tmp_path):
    from loaders.rgbd.frame import RGBDFrame, frame_points
    from loaders.toscene import read_scene
    from scene_gen.views.frame_clouds import frame_cloud, sidecar_views, write_frame_cloud

    root, scene, _ = sidecar
    sv = next(iter(sidecar_views(root, [1])))
    view = sv.view
    cloud = frame_cloud(view)
    pts = frame_points(RGBDFrame(view.color, view.depth, view.camera.intrinsics))
    assert np.array_equal(cloud.xyz, pts.xyz) and np.array_equal(cloud.color, pts.color)
    pixel = np.flatnonzero(view.depth.ravel() > 0)
    assert np.array_equal(pts.pixel, pixel) and len(cloud) == len(pixel)
    assert np.array_equal(cloud.instance, view.instance.ravel()[pixel])
    assert np.array_equal(cloud.semantic, view.semantic.ravel()[pixel])
    ids = {o.instance_id for o in scene.objects}
    assert set(np.unique(cloud.instance[cloud.instance > 0])) <= ids and (cloud.instance > 0).sum() > 500
    # levelling recovers gravity and the floor: levelled z = world z of the same pixels (noisy depth),
    # and the levelled frame is a rigid motion of the world (distances kept)
    world = _world_points(view, pixel)
    dz = cloud.xyz[:, 2] - world[:, 2]
    assert abs(np.median(dz)) < 0.01 and np.percentile(np.abs(dz), 90) < 0.015
    rng = np.random.default_rng(0)
    a, b = rng.integers(0, len(pixel), (2, 2000))
    assert np.max(np.abs(np.linalg.norm(cloud.xyz[a] - cloud.xyz[b], axis=1)
                         - np.linalg.norm(world[a] - world[b], axis=1))) < 1e-3
    # normals rotated with the points: horizontal table / floor normals point up in the levelled frame
    up = view.normal.reshape(-1, 3)[pixel][:, 2] > 0.99
    assert up.sum() > 1000 and np.median(cloud.normal[up, 2]) > 0.98
    # the TO-Scene file reads back with the same arrays; a rerun writes the same bytes
    path = write_frame_cloud(tmp_path / "f" / "a.npz", cloud)
    back = read_scene(path)
    assert np.array_equal(back.xyz, cloud.xyz)
    assert np.array_equal(back.instance, np.where(cloud.instance < 0, 0, cloud.instance))
    again = write_frame_cloud(tmp_path / "g" / "a.npz", frame_cloud(next(iter(sidecar_views(root, [1]))).view))
    assert path.read_bytes() == again.read_bytes()


def test_missing_sidecar_files_are_format_errors(tmp_path):
    from scene_gen.views.frame_clouds import sidecar_classes, sidecar_views

    (tmp_path / "idX").mkdir()
    with pytest.raises(FormatError, match="no scene.npz"):
        next(iter(sidecar_views(tmp_path / "idX")))
    with pytest.raises(FormatError, match="scene.json"):
        sidecar_classes(tmp_path / "idX")
