"""Visibility (issue 18, Done-when 3): an object fully hidden behind another in one view has visible
fraction 0 there, class "hidden", and the statistics say so; amodal masks agree with the renderer
rendering the object alone; the views-per-point count agrees with what each view's depth shows."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from scene_gen import api
from scene_gen.sensor.raycast import RaycastRenderer
from scene_gen.sensor.scan import intrinsics_of
from scene_gen.sensor.trajectory import look_at
from scene_gen.views.visibility import (
    instance_visibility,
    objects_in_views,
    occlusion_class,
    views_seeing_points,
    visibility_summary,
)
from toolkit.contracts import Camera, LabelledCloud, Material, MeshAsset
from toolkit.taxonomy import tabletop_class

TOP = 0.74


def _wall() -> MeshAsset:
    import trimesh

    box = trimesh.creation.box(extents=(0.34, 0.05, 0.32))
    v = np.asarray(box.vertices, np.float64) + (0.0, 0.0, 0.16)
    return MeshAsset(name="test/wall", class_id=tabletop_class("book").id, vertices=v,
                     faces=np.asarray(box.faces, np.int32), vertex_colors=np.full((len(v), 3), 200, np.uint8),
                     source="test:wall", materials=(Material("paper", 0.8, 0.2, 0.0),))


@pytest.fixture(scope="module")
def hidden_scene():
    cfg = api.config("sensor.width=320", "sensor.height=240")
    mug = api.asset("mug", seed=1, cfg=cfg)
    scene = api.compose(api.table(size=(1.0, 0.8), height=TOP), [api.Placed(_wall(), x=0.0, y=0.0),
                                                                   api.Placed(mug, x=0.0, y=0.14)],
                        seed=1, cfg=cfg, room=False, lights=False)
    k = intrinsics_of(cfg.sensor)
    target = np.array([0.0, 0.14, TOP + 0.05])
    eyes = {"behind_wall": (0.0, -0.9, TOP + 0.12), "front": (0.0, 0.9, TOP + 0.35), "above": (0.3, 0.3, TOP + 0.9)}
    cams = tuple(Camera(name, k, look_at(np.array(eye), target)) for name, eye in eyes.items())
    renderer = RaycastRenderer(scene)
    views = tuple(renderer.render(c) for c in cams)
    return scene, views


def test_a_fully_hidden_object_has_fraction_zero_there(hidden_scene):
    scene, views = hidden_scene
    per_view = objects_in_views(scene, views, views)
    mug = [row[1] for row in per_view]
    assert mug[0].px_visib == 0 and mug[0].px_all > 200  # in the image, behind the wall
    assert mug[0].visible_fraction == 0.0 and mug[0].occlusion == "hidden"
    assert mug[1].visible_fraction > 0.9 and mug[1].occlusion == "mostly_visible"
    for cell in (c for row in per_view for c in row):
        assert cell.px_visib <= cell.px_all
        assert cell.visible_fraction == pytest.approx(cell.px_visib / cell.px_all if cell.px_all else 0.0, abs=1e-12)
    cloud_xyz = np.concatenate([e.world_vertices() for e in scene.objects]).astype(np.float32)
    inst = np.concatenate([np.full(len(e.asset.vertices), e.instance_id, np.int32) for e in scene.objects])
    n = len(cloud_xyz)
    cloud = LabelledCloud(cloud_xyz, np.zeros((n, 3), np.uint8), np.zeros((n, 3), np.float32), inst, inst)
    records = instance_visibility(scene, per_view, cloud)
    rec = records[1]
    assert rec["visible_fraction"][0] == 0.0 and rec["view_class"][0] == "hidden"
    assert rec["views_hidden"] == 1 and rec["best_view"] in (1, 2)
    assert rec["points_in_cloud"] == len(scene.objects[1].asset.vertices)
    summary = visibility_summary([records])
    assert summary["instances_hidden_in_some_view"] == 1
    assert summary["object_views"]["hidden"] == 1
    assert records[0]["views_hidden"] == 0  # the wall is seen everywhere


def test_amodal_masks_equal_the_object_rendered_alone(hidden_scene):
    scene, views = hidden_scene
    per_view = objects_in_views(scene, views, views)
    for j, e in enumerate(scene.objects):
        alone = RaycastRenderer(replace(scene, objects=(e,), background=()))
        for i, view in enumerate(views):
            truth = alone.render(view.camera).instance == e.instance_id
            k = view.camera.intrinsics
            amodal = per_view[i][j].amodal.full(k.height, k.width)
            assert int((amodal ^ truth).sum()) <= max(2, truth.sum() // 1000), (e.asset.name, i)


def test_views_seeing_points_follow_the_depth_images(hidden_scene):
    scene, views = hidden_scene
    mug = scene.objects[1].world_vertices()
    assert views_seeing_points(mug, views[:1]).max() == 0  # behind the wall in view 0
    # points on the depth of every view: each seen by that view at least
    for view in views:
        v, u = np.nonzero(view.depth > 0)
        k = view.camera.intrinsics
        z = view.depth[v, u].astype(np.float64)
        pc = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=1)
        pw = pc @ view.camera.T_world_from_camera[:3, :3].T + view.camera.T_world_from_camera[:3, 3]
        assert np.all(views_seeing_points(pw[::50], (view,)) == 1)
        assert np.all(views_seeing_points(pw[::50], (view, view)) == 2)


def test_occlusion_class_bounds():
    assert [occlusion_class(f) for f in (0.0, 0.01, 0.29, 0.3, 0.7, 0.71, 1.0)] == [
        "hidden", "mostly_hidden", "mostly_hidden", "partly_visible", "partly_visible", "mostly_visible", "mostly_visible"]
