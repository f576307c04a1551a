"""The Python API (scene_gen.api): compose by hand, settle, scan, fuse, write, read back; and the same
stages as `tabletop generate` (a generated scene rescanned through the API gives the same file)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from loaders.toscene import read_scene
from scene_gen import api
from scene_gen.dataset.scene_ref import resolve_scene_ref
from toolkit.contracts import Scene, load
from toolkit.errors import ConfigError
from toolkit.taxonomy import tabletop_class

ROOT = Path(__file__).resolve().parents[2]
SMALL = ("sensor.width=424", "sensor.height=240", "sensor.num_views=4", "physics.collision=convex")


def test_the_example_runs_and_its_files_read_back(tmp_path):
    """examples/compose_by_hand.py as a user runs it; then the files through the loaders and the commands."""
    out = tmp_path / "by_hand"
    res = subprocess.run([sys.executable, str(ROOT / "examples" / "compose_by_hand.py"), "--out", str(out), *SMALL],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    cloud = read_scene(out / "by_hand.npz")
    scene = load(Scene, out / "scene.npz")
    # the hand-placed mug and can stand where they were put (settling may nudge them by millimetres)
    by_class = {e.class_id: e for e in scene.objects}
    mug, can = by_class[tabletop_class("mug").id], by_class[tabletop_class("can").id]
    assert np.allclose(mug.T_world_from_object[:2, 3], (-0.12, 0.05), atol=0.01)
    assert np.allclose(can.T_world_from_object[:2, 3], (0.05, 0.05), atol=0.01)
    # every object is in the cloud under its instance id with its class
    for e in scene.objects:
        pts = cloud.instance == e.instance_id
        assert pts.sum() > 50, e.asset.name
        assert set(np.unique(cloud.semantic[pts]).tolist()) == {e.class_id}
    assert resolve_scene_ref(out / "scene.npz").scene == out / "scene.npz"  # a saved Scene file is a scene reference


def test_placed_and_automatic_objects_keep_clear_of_each_other():
    cfg = api.config(*SMALL)
    top = api.table(size=(0.9, 0.6), height=0.72, seed=1)
    assets = [api.asset(c, seed=k, cfg=cfg) for k, c in enumerate(("mug", "bottle", "bowl", "can"))]
    scene = api.compose(top, [api.Placed(assets[0], x=0.0, y=0.0), *assets[1:]], seed=3, cfg=cfg)
    assert [e.instance_id for e in scene.objects] == [1, 2, 3, 4]
    assert np.allclose(scene.objects[0].T_world_from_object[:3, 3], (0.0, 0.0, 0.72 - assets[0].vertices[:, 2].min()))
    import trimesh

    meshes = [trimesh.Trimesh(e.asset.vertices, e.asset.faces).apply_transform(e.T_world_from_object) for e in scene.objects]
    cm = trimesh.collision.CollisionManager()
    for k, m in enumerate(meshes):
        cm.add_object(str(k), m)
    assert cm.min_distance_internal() >= cfg.scene.min_gap - 1e-6
    for m in meshes:  # on the top, inside its outline
        assert abs(m.bounds[0, 2] - 0.72) < 1e-6 and np.all(np.abs(m.bounds[:, :2]) <= np.array([0.45, 0.3]))


def test_bad_requests_say_what_is_expected():
    with pytest.raises(ConfigError, match="expected one of four_legs"):
        api.table(style="oval")
    with pytest.raises(ConfigError, match="has no mesh of class 'nonsense'"):
        api.asset("nonsense")
    cfg = api.config(*SMALL)
    top = api.table(size=(0.3, 0.3), seed=0)
    with pytest.raises(ConfigError, match="no collision-free place"):
        api.compose(top, [api.asset("laptop", seed=k, cfg=cfg) for k in range(6)], cfg=cfg)


def test_the_api_scans_a_generated_scene_into_the_same_file(small_dataset, small_cfg, tmp_path):
    """A generated scene's settled Scene, scanned through the API with its seed and config, gives the
    dataset's cloud byte for byte: the API calls the stages `tabletop generate` calls."""
    ref = resolve_scene_ref(small_dataset / "id0")
    record = json.loads(ref.scene_json.read_text())
    scene = load(Scene, ref.scene)
    scanned = api.scan(scene, small_cfg, seed=record["seed"])
    files = api.write(scene, scanned, tmp_path, name="again")
    assert files["cloud"].read_bytes() == ref.cloud.read_bytes()
