"""Planned grasps on settled generated scenes (ground-truth instances from the fused cloud) lift the objects.

The quick test uses three scenes; the slow one generates 50 vanilla scenes of the graspable classes with
the dataset runner and checks the issue's bar (>= 80 % of objects lifted by the best primitive grasp).
"""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.assets.collision import DecompositionCache
from scene_gen.grasping.evaluate import GRASPABLE_CLASSES, dataset_scene_refs, evaluate_scenes, group_of
from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
from scene_gen.grasping.planner import PlannerSettings
from scene_gen.grasping.scene_model import load_cloud, load_scene_world, resolve_scene
from scene_gen.grasping.trial import REASONS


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


def test_match_segments_follows_point_iou():
    from scene_gen.grasping.evaluate import match_segments

    gt = np.array([1] * 10 + [2] * 10 + [3] * 4 + [0] * 6)
    # object 1 whole (pred 5), objects 2 and 3 merged into pred 7, plus a stray segment on the table
    pred = np.array([5] * 10 + [7] * 10 + [7] * 4 + [9] * 6)
    m = match_segments(gt, pred, [1, 2, 3])
    assert m[1] == (5, 1.0, "")
    assert m[2][:2] == (7, 10 / 14) and m[2][2] == ""
    assert m[3][0] == 0 and m[3][2] == "merged" and np.isclose(m[3][1], 4 / 14)
    # nothing predicted: every object is unsegmented; a small overlap is below the IoU bar
    assert all(v == (0, 0.0, "not_segmented") for v in match_segments(gt, np.zeros_like(gt), [1, 2, 3]).values())
    sliver = np.where(np.arange(len(gt)) == 0, 4, 0)
    assert match_segments(gt, sliver, [1])[1] == (0, 0.1, "not_segmented")


def test_predicted_instances_equal_to_the_truth_give_the_truths_outcomes(grasp_dataset, tmp_path):
    """Planning from a `tabletop segment` folder: perfect predictions reproduce the ground-truth rows; merging
    two objects into one segment leaves one of them without a segment of its own."""
    from loaders.toscene import read_scene

    gripper = ParallelJawGripper().model()
    geo = measure_gripper(gripper)
    refs = dataset_scene_refs(grasp_dataset)[:2]
    truth = evaluate_scenes(refs, gripper, geo, PlannerSettings(primitives=True))
    perfect, merged = tmp_path / "perfect", tmp_path / "merged"
    perfect.mkdir(), merged.mkdir()
    for ref in refs:
        files = resolve_scene(ref)
        inst = read_scene(files.cloud, bbox_check="off").instance.astype(np.int32)
        np.savez(perfect / f"{files.scene_id}.npz", instance=inst)
        ids = sorted(set(np.unique(inst).tolist()) - {0, -1})
        joined = np.where(inst == ids[1], ids[0], inst).astype(np.int32)
        np.savez(merged / f"{files.scene_id}.npz", instance=joined)
    same = evaluate_scenes(refs, gripper, geo, PlannerSettings(primitives=True), predictions=perfect)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "iou"} for r in rows]  # noqa: E731
    assert strip(same.rows) == strip(truth.rows)
    assert all(r["iou"] == 1.0 for r in same.rows)
    worse = evaluate_scenes(refs, gripper, geo, PlannerSettings(primitives=True), predictions=merged)
    assert len(worse.rows) == len(truth.rows)
    # per scene one of the two joined objects loses its segment (merged, or below the IoU bar if it is small)
    assert sum(r["reason"] in ("merged", "not_segmented") for r in worse.rows) == len(refs)
    assert worse.success_rate() < truth.success_rate()
    header = worse.table("class").splitlines()[0].split()
    assert ("merged" in header or "not_segmented" in header) and "merged" not in truth.table("class")


def test_overlapping_prediction_masks_become_one_segment_per_point(tmp_path):
    """A `segment` v2 file with overlapping masks: each point goes to its highest-scoring mask."""
    from scene_gen.grasping.scene_model import Cloud, load_instances

    xyz = np.zeros((6, 3))
    # mask 1 (score 0.9): points 0-3; mask 2 (score 0.5): points 2-5 -> points 2, 3 stay with mask 1
    np.savez(tmp_path / "p.npz", version=np.int64(2), semantic=np.zeros(6, np.int32),
             instance_indices=np.array([0, 1, 2, 3, 2, 3, 4, 5]), instance_offsets=np.array([0, 4, 8]),
             scores=np.array([0.9, 0.5]), classes=np.array([50, 51]))
    got = load_instances(tmp_path / "p.npz", Cloud(xyz, np.zeros(6, np.int64)))
    assert got.instance.tolist() == [1, 1, 1, 1, 2, 2]
    np.savez(tmp_path / "q.npz", instance_indices=np.array([0, 9]), instance_offsets=np.array([0, 2]),
             scores=np.array([1.0]))
    with pytest.raises(Exception, match="do not describe 1 masks over 6 points"):
        load_instances(tmp_path / "q.npz", Cloud(xyz, np.zeros(6, np.int64)))
