"""Renderer and camera placement against closed-form geometry."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from scene_gen.sensor.raycast import RaycastRenderer
from scene_gen.sensor.trajectory import OrbitScan, look_at
from toolkit.contracts import Camera, CameraIntrinsics, MeshAsset, Scene, SceneElement
from toolkit.conventions import IGNORE_LABEL


def _element(mesh: trimesh.Trimesh, class_id: int, instance: int, pose=None, rgb=(200, 100, 50)) -> SceneElement:
    pose = np.eye(4) if pose is None else pose
    asset = MeshAsset(f"m{instance}-{class_id}", class_id, mesh.vertices, mesh.faces, np.tile(rgb, (len(mesh.vertices), 1)))
    return SceneElement(instance, asset, pose)


def _plane_scene(extra=()):
    floor = trimesh.creation.box((4.0, 4.0, 0.02), transform=trimesh.transformations.translation_matrix((0, 0, -0.01)))
    return Scene("s", 0, tuple(extra), (_element(floor, 2, 0),), 0.7, (1.0, 1.0))


def test_look_at_axes_follow_opencv():
    T = look_at(np.array([0.0, -1.0, 1.0]), np.zeros(3))
    x, y, z = T[:3, 0], T[:3, 1], T[:3, 2]
    np.testing.assert_allclose(z, np.array([0, 1, -1]) / np.sqrt(2), atol=1e-12)  # towards the target
    np.testing.assert_allclose(x, [1, 0, 0], atol=1e-12)  # image right
    assert y[2] < 0  # image down points down in the world
    np.testing.assert_allclose(np.cross(x, y), z, atol=1e-12)


def test_depth_is_z_depth_of_a_tilted_plane():
    """Each pixel's depth must equal the closed-form z-depth of the plane z = 0 along its ray."""
    k = CameraIntrinsics.from_fov(160, 120, 70.0)
    eye = np.array([0.3, -0.8, 0.9])
    cam = Camera("v", k, look_at(eye, np.array([0.1, 0.1, 0.0])))
    view = RaycastRenderer(_plane_scene()).render(cam)
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    d_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, float)], -1)
    d_world = d_cam @ cam.T_world_from_camera[:3, :3].T
    s = -eye[2] / d_world[..., 2]  # ray parameter at z = 0; camera-frame z of d_cam is 1, so z-depth = s
    hit = view.depth > 0
    assert hit.mean() > 0.95
    np.testing.assert_allclose(view.depth[hit], s[hit], rtol=2e-6, atol=2e-6)
    assert np.all(view.semantic[hit] == 2) and np.all(view.instance[hit] == 0)
    np.testing.assert_allclose(view.normal[hit], np.tile([0, 0, 1.0], (hit.sum(), 1)), atol=1e-6)


def test_a_box_projects_where_the_pinhole_model_says():
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    obj = _element(box, 45, 3, pose=trimesh.transformations.translation_matrix((0, 0, 0.05)))
    k = CameraIntrinsics(200, 150, 180.0, 180.0, 99.0, 74.0)
    cam = Camera("top", k, look_at(np.array([0.0, 0.0, 1.0]), np.zeros(3), up=np.array([0.0, 1.0, 0.0])))
    view = RaycastRenderer(_plane_scene([obj])).render(cam)
    mask = view.instance == 3
    # top face at z = 0.1 -> depth 0.9, half-width 0.05 m -> 0.05 * 180 / 0.9 = 10 px around the principal point
    assert np.all(np.abs(view.depth[mask] - 0.9) < 1e-5)
    cols = np.nonzero(mask.any(0))[0]
    rows = np.nonzero(mask.any(1))[0]
    assert (cols.min(), cols.max()) == (89, 109) and (rows.min(), rows.max()) == (64, 84)
    assert np.all(view.semantic[mask] == 45)
    assert view.color[mask].mean(0)[0] > view.color[mask].mean(0)[2]  # the box colour (200, 100, 50)


def test_sky_pixels_are_invalid():
    k = CameraIntrinsics.from_fov(64, 48, 60.0)
    cam = Camera("up", k, look_at(np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 2.0]), up=np.array([0.0, 1.0, 0.0])))
    view = RaycastRenderer(_plane_scene()).render(cam)
    assert np.all(view.depth == 0) and np.all(view.instance == IGNORE_LABEL) and np.all(view.color == 0)


def test_orbit_scan_surrounds_the_table_and_looks_at_it():
    scan = OrbitScan(num_views=8, distance=(0.5, 0.9), elevation_deg=(35, 65))
    cams = scan.cameras(np.random.default_rng(1), CameraIntrinsics.from_fov(64, 48, 87), 0.75, (1.2, 0.8))
    azimuths = []
    for cam in cams:
        eye, z = cam.T_world_from_camera[:3, 3], cam.T_world_from_camera[:3, 2]
        s = (0.75 - eye[2]) / z[2]  # where the optical axis meets the table plane
        target = eye + s * z
        assert np.all(np.abs(target[:2]) <= np.array([0.6, 0.4]) * 0.6 + 1e-9)
        assert 0.5 - 1e-9 <= s <= 0.9 + 1e-9
        elevation = np.degrees(np.arcsin(-z[2]))
        assert 35 - 1e-6 <= elevation <= 65 + 1e-6
        azimuths.append(np.arctan2(eye[1] - target[1], eye[0] - target[0]))
    gaps = np.diff(np.sort(np.mod(azimuths, 2 * np.pi)))
    assert gaps.max() < np.pi / 2  # views all around, no side unseen


@pytest.mark.parametrize("seed", [0, 1])
def test_rendering_is_deterministic(seed, small_cfg):
    from scene_gen.scenes.compose import compose_scene

    scene = compose_scene("id0", seed, small_cfg.scene).scene
    cam = Camera("v", CameraIntrinsics.from_fov(128, 96, 87), look_at(np.array([0.8, 0.3, 1.3]), np.array([0, 0, scene.table_top_height])))
    a, b = RaycastRenderer(scene).render(cam), RaycastRenderer(scene).render(cam)
    for name in ("color", "depth", "instance", "semantic", "normal"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
