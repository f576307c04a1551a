"""scene.room: every default view sees a surface at a realistic depth; the fused cloud stays a TO-Scene crop."""

from __future__ import annotations

import numpy as np

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import SceneJob, make_scene
from scene_gen.fusion.density import voxel_representatives
from scene_gen.scenes.compose import compose_scene
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene
from toolkit.taxonomy import FLOOR_ID, WALL_ID


def test_every_default_view_has_valid_depth_with_a_room():
    cfg = resolve_generate_config("vanilla", None, ("sensor.noise.preset=ideal", "scene.room=true"))
    worst = 1.0
    for seed in range(6):
        scene = compose_scene(f"id{seed}", seed, cfg.scene).scene
        ids = {b.class_id for b in scene.background}
        assert {FLOOR_ID, WALL_ID, 22} <= ids  # floor, walls, ceiling
        renderer = make_renderer(cfg.sensor.renderer, scene)
        for view in scan_scene(scene, cfg.sensor, seed, renderer):
            valid = float((view.clean.depth > 0).mean())
            worst = min(worst, valid)
            # realistic depths: nothing nearer than 5 cm, nothing farther than the room's far corner
            d = view.clean.depth[view.clean.depth > 0]
            assert d.min() > 0.05 and d.max() < 8.0
    assert worst >= 0.95, worst
    no_room = resolve_generate_config("vanilla", None, ("sensor.noise.preset=ideal", "scene.room=false"))
    scene = compose_scene("id0", 0, no_room.scene).scene
    views = list(scan_scene(scene, no_room.sensor, 0, make_renderer(no_room.sensor.renderer, scene)))
    assert min(float((v.clean.depth > 0).mean()) for v in views) < 0.95  # the void the room removes


def test_fused_room_scene_keeps_toscene_density_and_crop():
    cfg = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=6",
                                                    "physics.collision=convex", "scene.room=true"))
    result = make_scene(SceneJob(index=0, seed=4, table_index=0, split="train"), cfg)
    cloud, scene = result.cloud, result.scene
    bg = cloud.instance <= 0
    obj = ~bg
    assert obj.sum() > 0 and bg.sum() > 0
    # background thinned to one point per 8 mm voxel, objects kept dense
    assert len(voxel_representatives(cloud.xyz[bg], cfg.density.background_voxel)) == bg.sum()
    assert len(voxel_representatives(cloud.xyz[obj], cfg.density.background_voxel)) < 0.8 * obj.sum()
    # a crop around the table: no background beyond crop_margin, no wall or ceiling points
    m = cfg.density.crop_margin + 1e-6
    assert np.all(np.abs(cloud.xyz[bg, 0]) <= scene.table_top_size[0] / 2 + m)
    assert np.all(np.abs(cloud.xyz[bg, 1]) <= scene.table_top_size[1] / 2 + m)
    assert not np.isin(cloud.semantic, [22]).any()
