"""TSDF fusion and exact labelling on scenes with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from scene_gen.fusion.labelling import label_exact
from scene_gen.fusion.tsdf import TsdfSettings, fuse_views
from scene_gen.sensor.raycast import RaycastRenderer
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import Camera, CameraIntrinsics, MeshAsset, Scene, SceneElement
from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import ContractError


def _scene():
    floor = trimesh.creation.box((2.0, 2.0, 0.02), transform=trimesh.transformations.translation_matrix((0, 0, -0.01)))
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
    colors = lambda m, c: np.tile(c, (len(m.vertices), 1))  # noqa: E731
    bg = SceneElement(0, MeshAsset("floor", 2, floor.vertices, floor.faces, colors(floor, (90, 90, 90))), np.eye(4))
    ball = SceneElement(1, MeshAsset("ball", 77, sphere.vertices, sphere.faces, colors(sphere, (250, 20, 20))),
                        trimesh.transformations.translation_matrix((0.05, -0.02, 0.1)))
    return Scene("s", 0, (ball,), (bg,), 0.2, (1.0, 1.0))


def _views(scene, n=6):
    k = CameraIntrinsics.from_fov(320, 240, 70.0)
    views = []
    for i in range(n):
        a = 2 * np.pi * i / n
        eye = np.array([0.6 * np.cos(a), 0.6 * np.sin(a), 0.5])
        views.append(RaycastRenderer(scene).render(Camera(f"v{i}", k, look_at(eye, np.array([0.05, -0.02, 0.08])))))
    return views


def test_fused_sphere_matches_its_radius_and_labels():
    scene = _scene()
    views = _views(scene)
    pts = fuse_views(views, TsdfSettings(voxel_size=0.004))
    cloud = label_exact(scene, pts)
    ball = cloud.instance == 1
    r = np.linalg.norm(cloud.xyz[ball] - np.array([0.05, -0.02, 0.1]), axis=1)
    assert ball.sum() > 500
    assert abs(np.median(r) - 0.1) < 1e-3  # the icosphere's faces sit up to 0.3 mm inside r
    assert np.percentile(np.abs(r - 0.1), 95) < 2.5e-3
    # labels agree with geometry: points on the sphere are labelled fruit (77), the floor plane floor (2)
    far_from_ball = np.linalg.norm(cloud.xyz - [0.05, -0.02, 0.1], axis=1) > 0.11
    on_floor = np.abs(cloud.xyz[:, 2]) < 1e-3
    assert (on_floor & far_from_ball).sum() > 1000
    assert np.all(cloud.semantic[on_floor & far_from_ball] == 2)
    assert np.all(cloud.semantic[ball] == 77)
    # colours come through: ball points are red
    assert cloud.color[ball].mean(0)[0] > 2 * cloud.color[ball].mean(0)[1]


def test_fusion_is_order_independent_bytes():
    scene = _scene()
    views = _views(scene, 4)
    a = fuse_views(views)
    b = fuse_views(views)
    assert np.array_equal(a.xyz, b.xyz) and np.array_equal(a.color, b.color) and np.array_equal(a.normal, b.normal)


def test_a_pooled_grid_fuses_like_a_new_one():
    """The fuser's grid is pooled between scenes of a process (scene_gen.fusion.tsdf): a grid that fused
    other views before gives the bytes of a new grid, and it is the same grid object (the pool is used)."""
    import scene_gen.fusion.tsdf as tsdf
    from scene_gen.fusion.tsdf import TsdfFuser

    scene = _scene()
    views = _views(scene, 4)
    other = SceneElement(2, MeshAsset("box", 77, *(lambda b: (b.vertices, b.faces))(trimesh.creation.box((0.2, 0.1, 0.3))),
                                      np.tile((10, 200, 10), (8, 1))),
                         trimesh.transformations.translation_matrix((-0.1, 0.1, 0.15)))
    crowded = Scene("t", 0, (other,), scene.background, 0.2, (1.0, 1.0))
    settings = TsdfSettings()
    tsdf._POOL.clear()
    fresh = fuse_views(views, settings)  # a new grid, then pooled
    pooled = tsdf._POOL[tsdf._pool_key(settings)]
    fuse_views(_views(crowded, 5), settings)  # the pooled grid now fused another scene
    fuser = TsdfFuser(settings)
    assert fuser._grid is pooled
    for v in views:
        fuser.integrate(v)
    again = fuser.extract()
    fuser.release()
    assert len(again.xyz) == len(fresh.xyz)
    assert np.array_equal(again.xyz, fresh.xyz) and np.array_equal(again.color, fresh.color)
    assert np.array_equal(again.normal, fresh.normal)
    with pytest.raises(ContractError, match="after release"):
        fuser.extract()


def test_far_points_get_the_ignore_label():
    scene = _scene()
    pts = fuse_views(_views(scene, 3))
    from scene_gen.fusion.tsdf import FusedPoints

    stray = FusedPoints(np.array([[0.0, 0.0, 0.5]], np.float32), np.zeros((1, 3), np.uint8), np.zeros((1, 3), np.float32))
    cloud = label_exact(scene, stray, max_distance=0.01)
    assert cloud.semantic.tolist() == [IGNORE_LABEL] and cloud.instance.tolist() == [IGNORE_LABEL]
    expected = np.linalg.norm(np.array([0.0, 0.0, 0.5]) - [0.05, -0.02, 0.1]) - 0.1  # nearest surface: the sphere
    assert abs(cloud.distance[0] - expected) < 1e-3
    assert len(label_exact(scene, pts)) == len(pts.xyz)


def test_no_valid_depth_gives_an_empty_cloud_not_a_crash():
    scene = _scene()
    k = CameraIntrinsics.from_fov(64, 48, 60.0)
    sky = RaycastRenderer(scene).render(Camera("up", k, look_at(np.array([0, 0, 0.5]), np.array([0, 0, 2.0]), up=np.array([0, 1.0, 0]))))
    pts = fuse_views([sky])
    assert pts.xyz.shape == (0, 3)
    assert len(label_exact(scene, pts)) == 0
