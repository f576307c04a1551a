"""Scene lights: Lambert fall-off against an independent computation, shadows where geometry puts them,
raycast and pyrender agreeing on brightness, and the light sampler's ranges."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from scene_gen.sensor.lighting import kelvin_to_rgb, sample_lights
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import Camera, CameraIntrinsics, Light, Material, MeshAsset, Scene, SceneElement
from toolkit.seeding import make_rng

MATTE = (Material("matte", 1.0, 0.0, 0.0),)
GREY = 180


def _decode(c):  # sRGB byte -> linear (IEC 61966-2-1), written out here independently of the renderer
    c = np.asarray(c, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _encode(x):
    x = np.clip(x, 0, 1)
    return 255.0 * np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def _plane(size=2.0) -> SceneElement:
    floor = trimesh.creation.box((size, size, 0.02), transform=trimesh.transformations.translation_matrix((0, 0, -0.01)))
    asset = MeshAsset("floor", 2, floor.vertices, floor.faces, np.tile([GREY] * 3, (8, 1)), materials=MATTE)
    return SceneElement(0, asset, np.eye(4))


def _box(half=0.1) -> SceneElement:
    box = trimesh.creation.box((2 * half,) * 3, transform=trimesh.transformations.translation_matrix((0, 0, half)))
    asset = MeshAsset("box", 41, box.vertices, box.faces, np.tile([200, 60, 60], (8, 1)), materials=MATTE)
    return SceneElement(1, asset, np.eye(4))


def _points(view) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k, T = view.camera.intrinsics, view.camera.T_world_from_camera
    vv, uu = np.nonzero(view.depth > 0)
    z = view.depth[vv, uu].astype(np.float64)
    pc = np.stack([(uu - k.cx) / k.fx * z, (vv - k.cy) / k.fy * z, z], 1)
    return vv, uu, pc @ T[:3, :3].T + T[:3, 3]


def _camera(eye=(0.0, -0.9, 1.4), target=(0.0, 0.0, 0.0)) -> Camera:
    return Camera("c", CameraIntrinsics.from_fov(320, 240, 70.0), look_at(np.array(eye), np.array(target)))


def test_a_lit_plane_follows_cos_over_r_squared():
    light = Light((0.3, -0.2, 0.9), 0.5, (1.0, 1.0, 1.0), 6500.0, True)
    ambient = 0.1
    scene = Scene("p", 0, (), (_plane(),), 0.5, (1.0, 1.0), lights=(light,), ambient=ambient)
    view = make_renderer("raycast", scene).render(_camera())
    vv, uu, p = _points(view)
    top = np.abs(p[:, 2]) < 1e-4  # the plane's top face
    d = np.asarray(light.position) - p[top]
    r2 = np.sum(d * d, 1)
    cos = d[:, 2] / np.sqrt(r2)
    expected = _encode(_decode(GREY) * (ambient + light.intensity * cos / r2))
    got = view.color[vv[top], uu[top]].astype(np.float64)
    assert top.sum() > 30000
    err = np.abs(got - expected[:, None])
    assert np.mean(err <= 1.0) > 0.999 and err.max() <= 2.0
    # the fall-off is visible: the brightest and the darkest lit pixels differ a lot
    assert expected.max() - expected.min() > 60


def test_a_box_casts_its_shadow_where_geometry_says():
    light = Light((0.35, 0.25, 0.8), 0.6, (1.0, 1.0, 1.0), 6500.0, True)
    ambient = 0.15
    half = 0.1
    scene = Scene("s", 0, (_box(half),), (_plane(),), 0.5, (1.0, 1.0), lights=(light,), ambient=ambient)
    view = make_renderer("raycast", scene).render(_camera(eye=(-0.6, -0.6, 1.2), target=(-0.1, -0.1, 0.0)))
    vv, uu, p = _points(view)
    floor = (np.abs(p[:, 2]) < 1e-4) & (view.instance[vv, uu] == 0)
    p = p[floor]
    # slab test of the segment floor point -> light against the box, shrunk / grown by 3 mm
    d = np.asarray(light.position) - p

    def hits(margin):
        lo, hi = np.array([-half, -half, 0.0]) - margin, np.array([half, half, 2 * half]) + margin
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = (lo - p) / d, (hi - p) / d
        tmin = np.max(np.minimum(t0, t1), axis=1)
        tmax = np.min(np.maximum(t0, t1), axis=1)
        return (tmax >= np.maximum(tmin, 0)) & (tmin <= 1)

    shadowed, lit = hits(-0.003), ~hits(0.003)
    assert shadowed.sum() > 800 and lit.sum() > 20000
    r2 = np.sum(d * d, 1)
    e_direct = light.intensity * d[:, 2] / np.sqrt(r2) / r2
    got = view.color[vv[floor], uu[floor], 0].astype(np.float64)
    a = _decode(GREY)
    assert np.mean(np.abs(got[shadowed] - _encode(a * ambient)) <= 1.0) > 0.99
    assert np.mean(np.abs(got[lit] - _encode(a * (ambient + e_direct[lit]))) <= 1.0) > 0.99
    # darker by the expected factor in linear light: ambient / (ambient + direct)
    ratio = _decode(got[shadowed]) / (a * (ambient + e_direct[shadowed]))
    np.testing.assert_allclose(np.median(ratio), np.median(ambient / (ambient + e_direct[shadowed])), rtol=0.03)


def test_a_light_without_shadows_lights_through_the_box():
    light = Light((0.35, 0.25, 0.8), 0.6, (1.0, 1.0, 1.0), 6500.0, False)
    scene = Scene("s", 0, (_box(),), (_plane(),), 0.5, (1.0, 1.0), lights=(light,), ambient=0.15)
    view = make_renderer("raycast", scene).render(_camera(eye=(-0.6, -0.6, 1.2), target=(-0.1, -0.1, 0.0)))
    vv, uu, p = _points(view)
    floor = (np.abs(p[:, 2]) < 1e-4) & (view.instance[vv, uu] == 0)
    d = np.asarray(light.position) - p[floor]
    r2 = np.sum(d * d, 1)
    expected = _encode(_decode(GREY) * (0.15 + light.intensity * d[:, 2] / np.sqrt(r2) / r2))
    assert np.mean(np.abs(view.color[vv[floor], uu[floor], 0] - expected) <= 1.0) > 0.99


def _gl_available() -> bool:
    try:
        from scene_gen.sensor.gl import _import_pyrender, _offscreen

        _offscreen(_import_pyrender(), 8, 8)
        return True
    except Exception:
        return False


@pytest.mark.skipif(not _gl_available(), reason="no OpenGL (EGL/OSMesa) or pyrender: install the `gl` extra")
def test_raycast_and_pyrender_agree_on_the_brightness_of_a_lit_scene():
    lights, ambient = sample_lights(make_rng(7, "lights"), 0.0, (0.8, 0.8), (2, 2))
    # keep the lights inside pyrender's spot cone over the scene (it stands in for point lights with shadows)
    lights = tuple(Light((0.4 * np.sign(lt.position[0]), 0.3 * np.sign(lt.position[1]), 1.2), lt.intensity / 2,
                         lt.color, lt.temperature, True) for lt in lights)
    scene = Scene("s", 0, (_box(),), (_plane(),), 0.5, (1.0, 1.0), lights=lights, ambient=ambient)
    cam = _camera(eye=(-0.6, -0.7, 1.1), target=(0.0, 0.0, 0.05))
    a = make_renderer("raycast", scene).render(cam)
    b = make_renderer("pyrender", scene).render(cam)
    both = (a.depth > 0) & (b.depth > 0)
    la, lb = _decode(a.color[both]).mean(), _decode(b.color[both]).mean()
    assert abs(la - lb) / la < 0.2, (la, lb)
    # shadows: the darkest tenth of the floor is much darker than its median in both images
    for v in (a, b):
        f = both & (v.instance == 0)
        lum = _decode(v.color[f]).mean(1)
        assert np.percentile(lum, 5) < 0.6 * np.median(lum)


def test_sampled_lights_are_ceiling_lamps_that_light_the_table_moderately():
    seen = set()
    for seed in range(40):
        lights, ambient = sample_lights(make_rng(seed, "lights"), 0.75, (1.2, 0.8))
        assert 1 <= len(lights) <= 4 and 0.05 <= ambient <= 0.3
        seen.add(len(lights))
        e = 0.0
        for lt in lights:
            assert 1.5 <= lt.position[2] <= 2.5 and 2700 <= lt.temperature <= 6500 and lt.shadows
            assert max(lt.color) == pytest.approx(1.0)
            d = np.asarray(lt.position) - [0, 0, 0.75]
            r2 = d @ d
            e += lt.intensity * (0.2126 * lt.color[0] + 0.7152 * lt.color[1] + 0.0722 * lt.color[2]) * d[2] / np.sqrt(r2) / r2
        # a mid-grey top (linear 0.2) is neither black nor saturated
        assert 0.05 < 0.2 * (ambient + e) < 0.5
    assert seen == {1, 2, 3, 4}
    a, b = sample_lights(make_rng(5, "lights"), 0.75, (1.2, 0.8)), sample_lights(make_rng(5, "lights"), 0.75, (1.2, 0.8))
    assert a == b


def test_colour_temperature_runs_from_warm_to_cold():
    warm, neutral, cold = kelvin_to_rgb(2700), kelvin_to_rgb(6500), kelvin_to_rgb(10000)
    assert warm[0] == 1.0 and warm[2] < 0.35 * warm[0]
    assert min(neutral) > 0.9  # 6500 K is (nearly) white
    assert cold[2] == 1.0 and cold[0] < 0.9
