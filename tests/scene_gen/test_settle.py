"""MuJoCo settling: physical invariants of settled scenes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from scene_gen.assets.collision import DecompositionCache
from scene_gen.scenes.build import SceneFailed, build_scene
from scene_gen.scenes.compose import compose_scene
from scene_gen.scenes.settle import SettleSettings, settle
from toolkit.config import config_from_dict, config_to_dict
from toolkit.contracts import MeshAsset, Scene, SceneElement


def _lowest_z(element: SceneElement) -> float:
    return float(element.world_vertices()[:, 2].min())


def _lifted_and_tilted(scene: Scene, rng: np.random.Generator, lift: float = 0.04) -> Scene:
    """Every object lifted by `lift`; those no taller than wide also tilted by up to 20 degrees (a tilted
    tall one, a display or a candle, rightly topples, and off the table when it stands near the edge)."""
    objects = []
    for o in scene.objects:
        T = o.T_world_from_object.copy()
        angle = rng.uniform(-0.35, 0.35)
        ext = o.asset.extents
        if ext[2] <= max(ext[0], ext[1]):
            T[:3, :3] = T[:3, :3] @ trimesh.transformations.rotation_matrix(angle, [1, 0, 0])[:3, :3]
        T[2, 3] += lift
        objects.append(replace(o, T_world_from_object=T))
    return replace(scene, objects=tuple(objects))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dropped_objects_come_to_rest_on_the_table(small_cfg, seed):
    scene = compose_scene("id0", seed, small_cfg.scene).scene
    dropped = _lifted_and_tilted(scene, np.random.default_rng(seed))
    report = settle(dropped, SettleSettings(collision="convex"))
    assert report.at_rest and report.finite and not report.removed and not report.unsupported
    assert report.max_penetration <= 0.002 and report.max_speed < 1e-3
    assert report.problems() == []
    for o in report.scene.objects:
        # every object ends on the table top (not floating, not sunk): its lowest point is at the top
        assert abs(_lowest_z(o) - scene.table_top_height) < 0.002, o.asset.name


def test_settling_is_deterministic(small_cfg):
    scene = _lifted_and_tilted(compose_scene("id0", 5, small_cfg.scene).scene, np.random.default_rng(5))
    a = settle(scene, SettleSettings(collision="convex"))
    b = settle(scene, SettleSettings(collision="convex"))
    assert all(np.array_equal(x.T_world_from_object, y.T_world_from_object) for x, y in zip(a.scene.objects, b.scene.objects, strict=True))


def test_an_object_off_the_table_falls_and_is_removed(small_cfg):
    scene = compose_scene("id0", 3, small_cfg.scene).scene
    first = scene.objects[0]
    T = first.T_world_from_object.copy()
    T[0, 3] = scene.table_top_size[0] / 2 + 0.25  # beyond the edge, in the air
    moved = replace(scene, objects=(replace(first, T_world_from_object=T), *scene.objects[1:]))
    report = settle(moved, SettleSettings(collision="convex"))
    assert report.removed == (first.asset.name,)
    assert len(report.scene.objects) == len(scene.objects) - 1
    assert report.problems() == []


def test_fruit_dropped_into_a_bowl_rests_inside_it_with_coacd_hulls(tmp_path, small_cfg):
    """Containment needs non-convex collision: a convex hull would hold the ball above the rim."""
    from scene_gen.assets.procedural import generate_mesh
    from toolkit.taxonomy import tabletop_class

    base = compose_scene("id0", 0, small_cfg.scene).scene
    bowl_mesh = generate_mesh("bowl", np.random.default_rng(4), tabletop_class("bowl").mean_size)
    bowl = MeshAsset("bowl", 43, bowl_mesh.vertices, bowl_mesh.faces, np.full((len(bowl_mesh.vertices), 3), 200))
    ball_mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.025)
    ball_mesh.apply_translation([0, 0, 0.025])
    ball = MeshAsset("ball", 77, ball_mesh.vertices, ball_mesh.faces, np.full((len(ball_mesh.vertices), 3), 90))
    top = base.table_top_height
    bowl_pose = trimesh.transformations.translation_matrix([0, 0, top])
    ball_pose = trimesh.transformations.translation_matrix([0.01, 0, top + bowl.extents[2] + 0.02])
    scene = replace(base, objects=(SceneElement(1, bowl, bowl_pose), SceneElement(2, ball, ball_pose)))
    cache = DecompositionCache(tmp_path)
    inside = settle(scene, SettleSettings(collision="fast", max_time=4.0), cache)
    hull = settle(scene, SettleSettings(collision="convex", max_time=4.0))
    ball_in, ball_on = inside.scene.objects[1], hull.scene.objects[1]
    rim = top + bowl.extents[2]
    assert inside.at_rest and _lowest_z(ball_in) < rim - 0.01, "the ball should sit in the bowl"
    assert _lowest_z(ball_on) > rim - 0.003, "with one convex hull the ball rests on the bowl's lid"
    assert inside.max_penetration <= 0.002


def test_failing_scene_is_retried_then_reported(small_cfg):
    data = config_to_dict(small_cfg)
    # resting contacts always penetrate a little (MuJoCo's soft contacts), so a 1 nm bound fails every attempt
    data["physics"].update(max_penetration=1e-9, retries=2)
    cfg = config_from_dict(type(small_cfg), data)
    with pytest.raises(SceneFailed) as err:
        build_scene("id7", 7, cfg)
    reasons = err.value.reasons
    assert len(reasons) == 3 and [r.split(" ")[1] for r in reasons] == ["0", "1", "2"]
    assert all("penetration" in r for r in reasons)
    seeds = [int(r.split("seed ")[1].split(")")[0]) for r in reasons]
    assert seeds[0] == 7 and len(set(seeds)) == 3  # each retry used a new sub-seed


@pytest.mark.slow
def test_crowd_scenes_settle_on_the_first_try():
    """Acceptance: 100 crowd scenes, >= 95 % valid first time; penetration <= 2 mm, speed < 1 mm/s."""
    from scene_gen.dataset.config import resolve_generate_config
    from toolkit.seeding import derive_seed

    cfg = resolve_generate_config("crowd", None, ("physics.collision=convex",))
    first, counts = 0, []
    for k in range(100):
        built = build_scene(f"id{k}", derive_seed(0, "scene", k), cfg)
        first += built.attempt == 0
        counts.append(len(built.scene.objects))
        assert built.settle.max_penetration <= 0.002 and built.settle.max_speed < 1e-3
    print(f"first try {first}/100; objects per scene min {min(counts)} median {int(np.median(counts))} max {max(counts)}")
    assert first >= 95


def test_same_seed_same_settled_scene_bit_for_bit(tmp_path, small_cfg):
    from toolkit.contracts import save

    a = save(build_scene("id1", 42, small_cfg).scene, tmp_path / "a.npz").read_bytes()
    b = save(build_scene("id1", 42, small_cfg).scene, tmp_path / "b.npz").read_bytes()
    c = save(build_scene("id1", 43, small_cfg).scene, tmp_path / "c.npz").read_bytes()
    assert a == b and a != c


def test_scenes_command_writes_descriptions_and_refuses_unknown_presets(tmp_path):
    import json
    import subprocess
    import sys

    out = tmp_path / "scenes"
    cmd = [sys.executable, "-m", "toolkit", "scenes", "--out", str(out), "--num-scenes", "2", "--preset", "crowd",
           "physics.collision=convex"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "scenes: 2 of 2" in res.stdout and "objects per scene" in res.stdout
    record = json.loads((out / "id0.json").read_text())
    assert len(record["objects"]) >= 5 and record["max_penetration_m"] <= 0.002
    bad = subprocess.run(cmd[:-3] + ["--preset", "buffet"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "unknown preset 'buffet'" in bad.stderr


def test_more_objects_than_fit_are_skipped_and_logged_in_bounded_time(small_cfg):
    import time

    data = config_to_dict(small_cfg)
    data["scene"].update(num_objects=[60, 60], table_size_x=[0.5, 0.5], table_size_y=[0.4, 0.4], table_styles=["four_legs"])
    cfg = config_from_dict(type(small_cfg), data)
    t0 = time.perf_counter()
    composed = compose_scene("id0", 1, cfg.scene)
    assert time.perf_counter() - t0 < 60
    assert len(composed.scene.objects) + len(composed.skipped) == 60
    assert len(composed.skipped) > 30 and len(composed.scene.objects) >= 1
