"""The depth noise model against Intel's formulas, stereo geometry and its own contracts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from scene_gen.sensor.camera_models import camera_model, scaled
from scene_gen.sensor.noise import (
    apply_noise,
    noise_preset,
    noisy_depth,
    stereo_occlusion,
    view_rng,
)
from scene_gen.sensor.quality import box_target, depth_quality, shadow_band_width, target_camera, wall_target
from scene_gen.sensor.raycast import RaycastRenderer
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import Camera, MeshAsset, Scene, SceneElement
from toolkit.errors import ConfigError

D435 = camera_model("d435i_848x480")


@pytest.fixture(scope="module")
def walls():
    cam = target_camera(D435.depth)
    return {z: RaycastRenderer(wall_target(z)).render(cam) for z in (0.3, 0.5, 1.0, 1.5)}


def test_d435i_camera_matches_the_datasheet():
    assert D435.depth.fx == pytest.approx(446.8, abs=0.2)  # 87 deg over 848 px
    assert D435.min_depth == pytest.approx(0.177, abs=0.002)  # f * B / 126
    # the table of ../shared/docs/depth-camera-d435.md (subpixel 0.08)
    for z, mm in ((0.3, 0.32), (0.5, 0.90), (1.0, 3.58), (2.0, 14.3)):
        assert D435.theoretical_rms(z, 0.08) * 1e3 == pytest.approx(mm, rel=0.02)
    k640 = camera_model("d435i_640x480").depth
    assert k640.fx == pytest.approx(320 / np.tan(np.deg2rad(37.5)), rel=1e-9)
    half = scaled(D435.depth, 424, 240)
    assert half.fx == pytest.approx(D435.depth.fx / 2) and half.cx == pytest.approx((424 - 1) / 2)
    np.testing.assert_allclose(D435.T_depth_from_color[:3, 3], [0.015, 0, 0])


def test_plane_fit_rms_follows_intels_formula(walls):
    """Acceptance: within 10 % of z^2 * subpixel / (f * B) at 0.3-1.5 m, slope 2 +/- 0.1, subpixel within 15 %."""
    cfg = noise_preset("d435i")
    assert cfg.subpixel == 0.08
    rms = {}
    for z, clean in walls.items():
        q = depth_quality(noisy_depth(clean, D435, cfg, view_rng(3, int(z * 10))), clean, D435, cfg.subpixel)
        assert q.plane_fit_rms_mm == pytest.approx(q.theoretical_rms_mm, rel=0.10), z
        assert q.subpixel_rms_px == pytest.approx(cfg.subpixel, rel=0.15), z
        assert q.fill_rate > 98.0 and abs(q.z_accuracy_pct) < 0.5
        rms[z] = q.plane_fit_rms_mm
    slope = np.polyfit(np.log(list(rms)), np.log(list(rms.values())), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)


def test_rms_scales_with_the_configured_subpixel(walls):
    """The metric is not hard-wired to 0.08: doubling sigma doubles the RMS."""
    clean = walls[1.0]
    cfg = noise_preset("d435i", subpixel=0.16)
    q = depth_quality(noisy_depth(clean, D435, cfg, view_rng(0, 0)), clean, D435, cfg.subpixel)
    assert q.plane_fit_rms_mm == pytest.approx(2 * D435.theoretical_rms(1.0, 0.08) * 1e3, rel=0.10)
    assert q.subpixel_rms_px == pytest.approx(0.16, rel=0.1)


@pytest.mark.parametrize("z_fg,z_bg", [(0.5, 0.8), (0.4, 1.2)])
def test_stereo_shadow_band_width_and_side(z_fg, z_bg):
    """Acceptance: the band left of a box edge is f*B*(1/z_fg - 1/z_bg) px wide (within 2 px); none on the right."""
    cam = target_camera(D435.depth)
    clean = RaycastRenderer(box_target(z_fg, z_bg)).render(cam)
    depth = noisy_depth(clean, D435, noise_preset("d435i"), view_rng(1, 2))
    left, right = shadow_band_width(depth, clean)
    predicted = D435.depth.fx * D435.baseline * (1 / z_fg - 1 / z_bg)
    assert abs(left - predicted) <= 2.0
    assert right <= 2.0  # only edge dropout on the side of the second imager


def test_stereo_occlusion_closed_form():
    """A step edge: the hidden run and the left band have the widths of the disparity geometry."""
    h, w, fx, b = 4, 200, 400.0, 0.05
    depth = np.full((h, w), 1.0, np.float32)
    depth[:, 120:] = 0.5  # closer on the right
    hidden = stereo_occlusion(depth, fx, b)
    d_far, d_near = fx * b / 1.0, fx * b / 0.5  # 20 px, 40 px
    # left band: columns whose match falls outside the second image (u - d < 0)
    assert hidden[0, : int(np.ceil(d_far))].all() and not hidden[0, int(np.ceil(d_far)) + 1 : 100].any()
    band = np.flatnonzero(hidden[0, 60:120]) + 60
    assert len(band) == pytest.approx(d_near - d_far, abs=1) and band.max() == 119
    assert not hidden[0, 120:].any()
    # nothing hides behind empty pixels
    assert not stereo_occlusion(np.zeros((2, 10), np.float32), fx, b).any()


def test_ideal_preset_is_the_clean_rendering(walls):
    clean = walls[0.5]
    out = noisy_depth(clean, D435, noise_preset("ideal"), view_rng(0, 0))
    assert np.array_equal(out, clean.depth)


def test_noise_is_reproducible_for_a_seed_and_independent_between_views(walls):
    """Acceptance 4."""
    clean, cfg = walls[1.0], noise_preset("d435i", correlated_share=0.0)
    a = noisy_depth(clean, D435, cfg, view_rng(7, 0))
    assert np.array_equal(a, noisy_depth(clean, D435, cfg, view_rng(7, 0)))
    b = noisy_depth(clean, D435, cfg, view_rng(7, 1))
    c = noisy_depth(clean, D435, cfg, view_rng(8, 0))
    both = (a > 0) & (b > 0) & (c > 0)
    ea, eb, ec = (x[both] - clean.depth[both] for x in (a, b, c))
    assert not np.array_equal(a, b) and not np.array_equal(a, c)
    for x, y in ((ea, eb), (ea, ec)):
        assert abs(np.corrcoef(x, y)[0, 1]) < 0.02
    # random dropout is independent too (right of the deterministic left band)
    region = np.zeros(clean.depth.shape, bool)
    region[:, 100:] = True
    drop_a = (a == 0) & region
    assert drop_a.sum() > 0.003 * region.sum()
    assert (drop_a & (b == 0)).sum() < 0.1 * drop_a.sum()


def test_quantisation_of_disparity_and_output(walls):
    clean = walls[1.0]
    raw = noisy_depth(clean, D435, noise_preset("d435i", depth_unit=0.0), view_rng(0, 1))
    d = D435.depth.fx * D435.baseline / raw[raw > 0].astype(np.float64)
    np.testing.assert_allclose(d * 32, np.rint(d * 32), atol=2e-3)  # 1/32 px steps
    mm = noisy_depth(clean, D435, noise_preset("d435i", depth_unit=0.001), view_rng(0, 1))
    v = mm[mm > 0].astype(np.float64) * 1000
    np.testing.assert_allclose(v, np.rint(v), atol=1e-3)


def test_range_limits():
    cam = target_camera(D435.depth)
    near = RaycastRenderer(wall_target(0.15)).render(cam)  # closer than f*B/126 = 0.177 m
    assert (noisy_depth(near, D435, noise_preset("d435i"), view_rng(0, 0)) > 0).mean() < 0.01
    far = RaycastRenderer(wall_target(3.0)).render(cam)
    assert not (noisy_depth(far, D435, noise_preset("d435i", max_depth=2.5), view_rng(0, 0)) > 0).any()


def _tilted_plane_view(angle_deg: float):
    """A plane whose normal is `angle_deg` from the optical axis of a camera 0.6 m away."""
    plane = trimesh.creation.box((6.0, 6.0, 0.01))
    plane.apply_translation((0, 0, -0.005))
    asset = MeshAsset("plane", 2, plane.vertices, plane.faces, np.full((len(plane.vertices), 3), 150, np.uint8))
    scene = Scene("p", 0, (), (SceneElement(0, asset, np.eye(4)),), 0.7, (1.0, 1.0))
    a = np.deg2rad(angle_deg)
    eye = np.array([0.0, -0.6 * np.sin(a), 0.6 * np.cos(a)])
    k = scaled(D435.depth, 212, 120)
    return RaycastRenderer(scene).render(Camera("v", k, look_at(eye, np.zeros(3))))


def test_grazing_angle_dropout():
    cfg = noise_preset("d435i")
    lo, hi = cfg.grazing_deg
    steep = _tilted_plane_view(hi + 3)
    fill = lambda v: ((noisy_depth(v, D435, cfg, view_rng(0, 0)) > 0) & (v.depth > 0)).sum() / (v.depth > 0).sum()  # noqa: E731
    assert fill(_tilted_plane_view(30.0)) > 0.9  # all but the left band and random dropout
    # the centre of the image sees the plane at the nominal angle; the rim varies by the field of view
    centre = _tilted_plane_view(hi + 3)
    c = noisy_depth(centre, D435, cfg, view_rng(0, 0))[50:70, 96:116]
    assert (c > 0).mean() < 0.05 and fill(steep) < fill(_tilted_plane_view(lo - 10))


def test_material_and_dark_dropout():
    cam = target_camera(D435.depth)
    scene = box_target(0.5, 0.8)
    clean = RaycastRenderer(scene).render(cam)
    box = clean.instance == 1
    cfg = noise_preset("d435i")
    glass = apply_noise(clean, D435, cfg, view_rng(0, 0), {1: "transparent"})
    assert (glass.depth[box] == 0).mean() > 0.9
    plain = apply_noise(clean, D435, cfg, view_rng(0, 0), {})
    assert (plain.depth[box] == 0).mean() < 0.1
    dark = dataclasses.replace(clean, color=np.zeros_like(clean.color))
    assert (noisy_depth(dark, D435, cfg, view_rng(0, 0))[box] == 0).mean() > 0.4


def test_kinect_v1_axial_noise():
    """The Kinect-style family: plane RMS ~ sqrt(sigma_z^2 + q^2/12) with Nguyen's sigma_z at 0.6-1.0 m."""
    kin = camera_model("kinect_v1")
    cfg = noise_preset("kinect_v1", depth_unit=0.0)
    cam = target_camera(kin.depth)
    for z in (0.6, 1.0):
        clean = RaycastRenderer(wall_target(z)).render(cam)
        q = depth_quality(noisy_depth(clean, kin, cfg, view_rng(0, 0)), clean, kin, 0.0)
        sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
        step = z**2 / (kin.depth.fx * kin.baseline) * cfg.disparity_step
        assert q.plane_fit_rms_mm == pytest.approx(np.sqrt(sigma**2 + step**2 / 12) * 1e3, rel=0.15)


def test_unknown_preset_is_a_config_error():
    with pytest.raises(ConfigError, match="kinect_v1"):
        noise_preset("realsense")


def test_occlusion_and_edge_masks_match_brute_force_definitions():
    """The compiled masks against their definitions, pixel by pixel, on random depth with holes: hidden when
    a valid pixel to the right lands at or left of it in the second image (or it lands left of the image);
    an edge when a 4-neighbour's depth differs by more than jump * the larger of the two."""
    from scene_gen.sensor.noise import _edge_pixels

    rng = np.random.default_rng(3)
    depth = rng.uniform(0.3, 2.0, (12, 40)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = 0.0
    fb, jump = np.float32(600 * 0.05), 0.04
    hidden = stereo_occlusion(depth, 600.0, 0.05)
    edges = _edge_pixels(depth, jump)
    h, w = depth.shape
    for v in range(h):
        for u in range(w):
            z = depth[v, u]
            if z <= 0:
                assert not hidden[v, u] and not edges[v, u]
                continue
            ur = np.float32(u) - fb / z
            right = [np.float32(q) - fb / depth[v, q] for q in range(u + 1, w) if depth[v, q] > 0]
            assert hidden[v, u] == (ur < 0 or any(r <= ur for r in right)), (v, u)
            nbrs = [depth[a, b] for a, b in ((v, u - 1), (v, u + 1), (v - 1, u), (v + 1, u)) if 0 <= a < h and 0 <= b < w]
            assert edges[v, u] == any(abs(z - n) > np.float32(jump) * max(z, n) for n in nbrs), (v, u)
    assert hidden.any() and (~hidden & (depth > 0)).any() and edges.any()


def test_the_correlated_field_is_the_bilinear_interpolation_of_its_grid_with_the_same_bytes_on_any_machine():
    """The field interpolates its grid of draws (an independent interpolator agrees), and its bytes are a golden
    value: with a BLAS matrix product they followed the BLAS build's rounding where the cell is not a power of
    two (here 6; the product gave other bytes on this machine), which this value of the elementwise formula catches."""
    import hashlib

    from scipy.interpolate import RegularGridInterpolator

    from scene_gen.sensor.noise import _upsampled_field

    h, w, cell = 30, 50, 6
    field = _upsampled_field(np.random.default_rng(7), h, w, cell)
    grid = np.random.default_rng(7).standard_normal((h // cell + 2, w // cell + 2), dtype=np.float32)
    # grid node (i, j) sits at pixel (j * cell - 0.5, i * cell - 0.5): pixel centre u is at (u + 0.5) / cell nodes
    interp = RegularGridInterpolator((np.arange(grid.shape[0]), np.arange(grid.shape[1])), grid.astype(np.float64))
    vv, uu = np.meshgrid((np.arange(h) + 0.5) / cell, (np.arange(w) + 0.5) / cell, indexing="ij")
    expected = interp(np.stack([vv.ravel(), uu.ravel()], 1)).reshape(h, w)
    scale = expected.ravel()[0] / field.ravel()[0]
    assert field.shape == (h, w) and field.dtype == np.float64
    np.testing.assert_allclose(field * scale, expected, rtol=1e-5, atol=1e-6)  # y, x in float32
    # and rescaled by the variance that bilinear weights (1 - f, f) leave on average, per axis
    fy, fx = ((np.arange(h) + 0.5) / cell) % 1, ((np.arange(w) + 0.5) / cell) % 1
    assert scale == pytest.approx(np.sqrt(np.mean((1 - fy) ** 2 + fy**2) * np.mean((1 - fx) ** 2 + fx**2)), rel=1e-5)
    assert hashlib.sha256(field.tobytes()).hexdigest() == "44439872314cad6f71b1df64f23ed8b7a310b6c1aa860c3b48082878b88ed5c4"
