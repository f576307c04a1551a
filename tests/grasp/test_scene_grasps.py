"""Planned grasps on settled generated scenes (ground-truth instances from the fused cloud) lift the objects.

The quick test uses three scenes; the slow one generates 50 vanilla scenes of the graspable classes with
the dataset runner and checks the issue's bar (>= 80 % of objects lifted by the best primitive grasp).
"""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.assets.collision import DecompositionCache
from scene_gen.grasping.evaluate import GRASPABLE_CLASSES, dataset_scene_refs, evaluate_scenes, group_of
from scene_gen.grasping.scene_model import load_cloud, load_scene_world, resolve_scene
from toolkit.grasp.gripper import ParallelJawGripper, measure_gripper
from toolkit.grasp.planner import PlannerSettings
from toolkit.grasp.trial import REASONS


def test_scene_world_matches_the_saved_scene(grasp_dataset):
    files = resolve_scene(grasp_dataset / "id0")
    sw = load_scene_world(files)
    scene = sw.scene
    assert [o.instance_id for o in sw.world.objects] == [o.instance_id for o in scene.objects]
    for o, e in zip(sw.world.objects, scene.objects, strict=True):
        assert np.array_equal(o.T_world_from_object, e.T_world_from_object)
        assert o.mass > 0 and o.label == sw.labels[o.name]
        # the hulls hold the mesh (convex collision: one hull, the mesh's own convex hull)
        v = np.concatenate([h[0] for h in o.hulls])
        assert np.allclose(v.min(axis=0), e.asset.vertices.min(axis=0), atol=1e-6)
    assert sw.world.settled and sw.world.ground_height == 0.0
    assert any("table" in s.name for s in sw.world.statics)
    cloud = load_cloud(files.cloud)
    assert set(np.unique(cloud.instance)) - {0} <= {o.instance_id for o in scene.objects}


def test_best_grasps_lift_most_objects_of_a_few_scenes(grasp_dataset):
    gripper = ParallelJawGripper().model()
    geo = measure_gripper(gripper)
    ev = evaluate_scenes(dataset_scene_refs(grasp_dataset), gripper, geo, PlannerSettings(primitives=True))
    assert len(ev.rows) >= 8
    assert all(r["reason"] in ("no_grasp", *REASONS) for r in ev.rows)
    assert all(r["group"] == group_of(r["class"]) for r in ev.rows)
    rate = ev.success_rate()
    print(ev.table("class"))
    assert rate >= 0.7, ev.table("class")
    assert "all" in ev.table("group")


#: A parallel jaw as wide as a Robotiq 2F-140 (14 cm stroke, 125 N): the graspable classes' objects are up to
#: 16 cm across (TO-Scene sizes), more than the Franka-like default's 8 cm can span.
WIDE = ParallelJawGripper(max_opening=0.14, palm_size=(0.26, 0.06, 0.06), force_limit=125.0)


@pytest.mark.slow
def test_fifty_vanilla_scenes_meet_the_bar(tmp_path_factory, monkeypatch):
    """The issue's check: 50 settled vanilla scenes of the graspable classes (CoACD collision, as the
    default preset settles them); the primitive planner's best grasp per object (no antipodal
    sampling), the wide parallel jaw; >= 80 % of the objects lifted."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    root = tmp_path_factory.mktemp("vanilla50")
    # the classes in this order and seed 5 make the dataset the report table was measured on
    classes = "can,bottle,mug,bowl,book,fruit,charger,eraser,remote_control,phone,calculator"
    assert sorted(classes.split(",")) == sorted(GRASPABLE_CLASSES)
    cfg = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=6",
                                                    f"scene.classes=[{classes}]"))
    cache = DecompositionCache(root / "coacd")
    monkeypatch.setenv("TABLETOP_CACHE", str(root))  # the generator's workers and this process share one cache
    generate_dataset(root / "data", 50, seed=5, cfg=cfg, progress=False, workers=2)
    gripper = WIDE.model()
    ev = evaluate_scenes(dataset_scene_refs(root / "data"), gripper, measure_gripper(gripper),
                         PlannerSettings(antipodal=False), workers=2, cache=cache, classes=GRASPABLE_CLASSES)
    print(ev.table("class"))
    print(ev.table("group"))
    assert ev.success_rate() >= 0.8, ev.table("group")
