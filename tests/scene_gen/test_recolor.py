"""The compiled colours-from-views loop agrees with its plain numpy definition on a real fused scan."""

from __future__ import annotations

import numpy as np

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import tsdf_settings_of
from scene_gen.fusion.recolor import colors_from_views, colors_from_views_numpy
from scene_gen.fusion.tsdf import TsdfFuser
from scene_gen.scenes.compose import compose_scene
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene


def test_compiled_recolouring_matches_numpy():
    cfg = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=5"))
    scene = compose_scene("id0", 2, cfg.scene).scene
    fuser = TsdfFuser(tsdf_settings_of(cfg))
    for view in scan_scene(scene, cfg.sensor, 2, make_renderer("raycast", scene)):
        fuser.integrate(view.measured)
    points = fuser.extract()
    xyz, normal = points.xyz, points.normal
    fallback = np.zeros((len(xyz), 3), np.uint8)
    tol = max(2.0 * cfg.fusion.voxel_size, 0.005)
    got = colors_from_views(xyz, normal, fallback, fuser._kept, tol)
    want = colors_from_views_numpy(xyz, normal, fallback, fuser._kept, tol)
    assert len(xyz) > 10_000
    assert (got != 0).any(axis=1).mean() > 0.9  # most points are seen by some view
    same = np.all(got == want, axis=1).mean()
    assert same >= 0.9999, same  # rounding of pixel centres may differ at exact .5 ties only
