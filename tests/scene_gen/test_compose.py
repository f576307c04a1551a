"""Scene composition: tables, surroundings, layouts."""

from __future__ import annotations

import numpy as np

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.scenes.compose import compose_scene
from toolkit.taxonomy import CHAIR_ID, FLOOR_ID, TABLE_ID, WALL_ID


def _cfg(*overrides):
    return resolve_generate_config("vanilla", None, overrides).scene


def test_table_styles_chairs_and_wall_are_where_they_belong():
    cfg = _cfg("scene.room=false", "scene.wall_probability=1.0", "scene.chairs=[2, 2]")
    styles = set()
    for seed in range(12):
        scene = compose_scene("id0", seed, cfg).scene
        styles.add(next(e.asset.name.split("/")[2] for e in scene.background if e.class_id == TABLE_ID))
        assert all(e.instance_id == 0 for e in scene.background)
        assert {e.class_id for e in scene.background} == {FLOOR_ID, TABLE_ID, CHAIR_ID, WALL_ID}
        half = np.asarray(scene.table_top_size) / 2
        top = scene.table_top_height
        table_z = max(e.world_vertices()[:, 2].max() for e in scene.background if e.class_id == TABLE_ID)
        assert abs(table_z - top) < 1e-9  # the top surface is where the scene says
        for e in scene.background:
            v = e.world_vertices()
            if e.class_id in (CHAIR_ID, WALL_ID):  # surroundings stay below or beside the top, never on it
                over_top = (np.abs(v[:, 0]) < half[0]) & (np.abs(v[:, 1]) < half[1]) & (v[:, 2] > top - 1e-6)
                assert not over_top.any(), e.asset.name
        for o in scene.objects:
            v = o.world_vertices()
            assert abs(v[:, 2].min() - top) < 1e-9 or o.T_world_from_object[2, 3] > top  # on the top, or on a host
            if scene.table_top_shape == "round":
                assert np.linalg.norm(v[:, :2], axis=1).max() <= half[0] + 1e-9
            else:
                assert np.all(np.abs(v[:, :2]) <= half + 1e-9)
    assert styles == {"four_legs", "round", "desk"}


def test_crowd_has_more_objects_than_vanilla():
    vanilla = [len(compose_scene("id0", s, _cfg()).scene.objects) for s in range(6)]
    crowd_cfg = resolve_generate_config("crowd").scene
    crowd = [len(compose_scene("id0", s, crowd_cfg).scene.objects) for s in range(6)]
    assert max(vanilla) <= 8 and min(crowd) > np.median(vanilla) and np.median(crowd) >= 10
