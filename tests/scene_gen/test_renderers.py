"""The two renderers agree on a real generated scene; the scan module wires cameras, noise and tracking error."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

from scene_gen.sensor.camera_models import camera_model
from scene_gen.sensor.config import PoseErrorConfig, SensorConfig
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import intrinsics_of, plan_cameras, scan_scene
from toolkit.contracts import Camera, Scene, load
from toolkit.errors import ConfigError, MissingExtraError


def _gl_available() -> bool:
    try:
        from scene_gen.sensor.gl import _import_pyrender, _offscreen

        _offscreen(_import_pyrender(), 8, 8)
        return True
    except (MissingExtraError, ImportError, RuntimeError, OSError):
        return False


@pytest.fixture(scope="module")
def scene_and_cameras(small_dataset):
    side = small_dataset / "sidecar" / "TO-vanilla" / "id0"
    scene = replace(load(Scene, side / "scene.npz"), lights=())  # headlight mode (scene lights: test_lights.py)
    record = json.loads((side / "scene.json").read_text())
    k = camera_model("d435i_848x480").depth  # full D435i resolution, poses of the dataset's scan
    cams = [Camera(c["name"], k, np.array(c["T_world_from_camera"])) for c in record["cameras"][:3]]
    return scene, cams


@pytest.mark.skipif(not _gl_available(), reason="no OpenGL (EGL/OSMesa) or pyrender: install the `gl` extra")
def test_raycast_and_pyrender_agree_on_a_real_scene(scene_and_cameras):
    """Acceptance: depth within 1 mm on >= 99 % of valid pixels, instance masks agree on >= 99 % away from edges."""
    scene, cams = scene_and_cameras
    rc, gl = make_renderer("raycast", scene), make_renderer("pyrender", scene)
    for cam in cams:
        a, b = rc.render(cam), gl.render(cam)
        valid = (a.depth > 0) | (b.depth > 0)
        both = (a.depth > 0) & (b.depth > 0)
        assert both.sum() >= 0.995 * valid.sum()
        close = np.abs(a.depth - b.depth) <= 1e-3
        assert (close & both).sum() >= 0.99 * valid.sum()
        # edges: pixels whose 3x3 neighbourhood holds more than one instance id
        ids = a.instance
        edge = (ndimage.maximum_filter(ids, 3) != ndimage.minimum_filter(ids, 3))
        assert np.mean(a.instance[~edge] == b.instance[~edge]) >= 0.99
        assert np.mean(a.semantic[~edge] == b.semantic[~edge]) >= 0.99
        agree = both & ~edge
        cos = np.sum(a.normal[agree] * b.normal[agree], axis=1)
        assert np.median(cos) > 0.999
        # lit colour differs by design (headlight Lambert vs PBR), but both see the same things
        assert np.array_equal(a.color.any(axis=2), a.depth > 0)
        assert np.array_equal(b.color.any(axis=2) | (b.depth > 0), b.depth > 0)


def test_raycast_images_match_an_independent_numpy_shading(scene_and_cameras):
    """The compiled per-pixel loops against a plain formulation: unit rays, per-face albedo, headlight Lambert."""
    from scene_gen.sensor.noise import incidence_cosine
    from scene_gen.sensor.raycast import AMBIENT

    scene, cams = scene_and_cameras
    rc = make_renderer("raycast", scene)
    g = rc.geometry
    corners = np.concatenate([c[f] for c, f in zip(g.vertex_colors, g.faces, strict=True)]).astype(np.float64)  # (F, 3, 3)
    for cam in cams[:2]:
        view = rc.render(cam)
        k = cam.intrinsics
        u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
        d = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)], -1) @ cam.T_world_from_camera[:3, :3].T
        hit = view.depth > 0
        o3d = pytest.importorskip("open3d")
        rays = np.concatenate([np.broadcast_to(cam.T_world_from_camera[:3, 3], d.shape), d], -1).astype(np.float32)
        ans = rc._rs.cast_rays(o3d.core.Tensor(rays.reshape(-1, 6)))
        gid, prim = ans["geometry_ids"].numpy().reshape(hit.shape), ans["primitive_ids"].numpy().reshape(hit.shape)
        assert np.array_equal(hit, gid != 0xFFFFFFFF)
        dd = np.abs(view.depth[hit] - ans["t_hit"].numpy().reshape(hit.shape)[hit])
        # float32 rays built in another order: equal but for grazing hits on far surfaces (room walls)
        assert np.mean(dd <= 1e-6) > 0.999 and dd.max() < 1e-3
        assert np.array_equal(view.instance[hit], g.instance_ids[gid[hit]])
        assert np.array_equal(view.semantic[~hit], np.full((~hit).sum(), -1))
        unit = d / np.linalg.norm(d, axis=-1, keepdims=True)
        cos = np.abs(np.sum(view.normal * unit, axis=-1))
        assert np.allclose(incidence_cosine(view)[hit], cos[hit], atol=1e-5)
        c = corners[g.face_offset[gid[hit]] + prim[hit]]
        b = ans["primitive_uvs"].numpy().reshape(*hit.shape, 2)[hit].astype(np.float64)
        albedo = c[:, 0] + b[:, :1] * (c[:, 1] - c[:, 0]) + b[:, 1:] * (c[:, 2] - c[:, 0])  # barycentric
        expect = albedo * (AMBIENT + (1 - AMBIENT) * cos[hit])[:, None]
        assert np.abs(view.color[hit] - expect).max() <= 2.0  # 1/256 shade steps and rounding
        assert not view.color[~hit].any() and not view.normal[~hit].any()


def test_unknown_renderer_is_a_config_error(scene_and_cameras):
    with pytest.raises(ConfigError, match="raycast"):
        make_renderer("blender", scene_and_cameras[0])


@pytest.mark.parametrize("trajectory", ["orbit", "hemisphere", "handheld"])
def test_trajectories_aim_at_the_table_within_the_configured_ranges(trajectory, scene_and_cameras):
    scene = scene_and_cameras[0]
    cfg = SensorConfig(trajectory=trajectory, num_views=10, distance=(0.5, 0.9), elevation_deg=(30.0, 60.0),
                       handheld_jitter=0.0)
    cams, tracked = plan_cameras(scene, cfg, seed=3)
    assert len(cams) == 10 and tracked == cams  # no pose error configured
    for cam in cams:
        eye, z = cam.T_world_from_camera[:3, 3], cam.T_world_from_camera[:3, 2]
        s = (scene.table_top_height - eye[2]) / z[2]  # where the optical axis meets the table plane
        hit = eye + s * z
        assert np.all(np.abs(hit[:2]) <= np.asarray(scene.table_top_size) / 2 + 0.15)
        assert 0.5 - 0.15 <= np.linalg.norm(hit - eye) <= 0.9 + 0.15
        assert 30 - 5 <= np.degrees(np.arcsin(-z[2])) <= 60 + 5
    again, _ = plan_cameras(scene, cfg, seed=3)
    assert all(np.array_equal(a.T_world_from_camera, b.T_world_from_camera) for a, b in zip(cams, again, strict=True))


def test_handheld_arc_is_one_continuous_sweep(scene_and_cameras):
    cfg = SensorConfig(trajectory="handheld", num_views=12, arc_deg=180.0, handheld_jitter=0.0)
    cams, _ = plan_cameras(scene_and_cameras[0], cfg, seed=5)
    eyes = np.array([c.T_world_from_camera[:3, 3] for c in cams])
    az = np.unwrap(np.arctan2(eyes[:, 1], eyes[:, 0]))
    steps = np.diff(az)
    assert np.all(np.sign(steps) == np.sign(steps[0]))  # always the same way round
    assert abs(az[-1] - az[0]) == pytest.approx(np.pi, abs=0.35)


def test_pose_error_perturbs_only_the_recorded_poses(scene_and_cameras):
    scene = scene_and_cameras[0]
    cfg = SensorConfig(num_views=6, width=212, height=120,
                       pose_error=PoseErrorConfig(translation_jitter=0.003, rotation_jitter_deg=0.2, translation_drift=0.001))
    cams, tracked = plan_cameras(scene, cfg, seed=1)
    shifts = [np.linalg.norm(t.T_world_from_camera[:3, 3] - c.T_world_from_camera[:3, 3]) for c, t in zip(cams, tracked, strict=True)]
    assert 0.001 < np.median(shifts) < 0.02
    views = list(scan_scene(scene, cfg, seed=1))
    for v, c, t in zip(views, cams, tracked, strict=True):
        assert np.array_equal(v.clean.camera.T_world_from_camera, c.T_world_from_camera)
        assert np.array_equal(v.measured.camera.T_world_from_camera, t.T_world_from_camera)
        assert v.measured.camera.intrinsics == intrinsics_of(cfg)


def test_scan_views_are_reproducible_and_noise_is_per_view(scene_and_cameras):
    scene = scene_and_cameras[0]
    cfg = SensorConfig(num_views=3, width=212, height=120)
    a = list(scan_scene(scene, cfg, seed=9))
    b = list(scan_scene(scene, cfg, seed=9))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.measured.depth, y.measured.depth)
        assert not np.array_equal(x.measured.depth, x.clean.depth)
    c = list(scan_scene(scene, cfg, seed=10))
    assert not np.array_equal(c[0].measured.depth, a[0].measured.depth)
