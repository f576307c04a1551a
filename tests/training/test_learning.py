"""Does the model learn from generated data? Overfitting one generated scene, object-centred crops, class weights.

docs/training.md explains why these exist: random crops of a generated scene are 84 % background
and 13 % of them hold no object, which (with an unweighted loss) made the CPU recipe predict
background almost everywhere.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from conftest import scene_arrays

from loaders.torch.transforms import Crop
from toolkit.io import write_npz_atomic
from training.config import LossConfig, load_train_config
from training.losses import combine, loss_sums
from training.sampling import ObjectCrop, class_weights, label_counts, recipe_transforms
from training.train import train

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "training" / "configs" / "smoke.yaml"


def _generated_scene(seed: int = 3) -> dict[str, np.ndarray]:
    """One scene from the real generation pipeline (small sensor, convex collision: a few seconds)."""
    from loaders.toscene import toscene_arrays
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import make_scene, scene_jobs

    gen = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=6",
                                                    "physics.collision=convex"))
    return toscene_arrays(make_scene(scene_jobs(1, seed, gen)[0], gen).cloud)


def _sample(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    from loaders.label_maps import get_label_map

    lm = get_label_map("toscene52+background")
    return {"coord": arrays["xyz"].astype(np.float32), "color": arrays["color"].astype(np.float32),
            "segment": lm.encode(arrays["semantic_label"]), "instance": arrays["instance_label"].astype(np.int64)}


def _floor_scene(seed: int) -> dict[str, np.ndarray]:
    """A conftest scene (table top + 3 objects) on a 3 m x 3 m floor of 20k background points."""
    a = scene_arrays(seed, 3000)
    rng = np.random.default_rng(seed + 100)
    floor = np.column_stack([rng.uniform(-1.5, 1.5, 20_000), rng.uniform(-1.5, 1.5, 20_000), np.zeros(20_000)])
    return {"coord": np.concatenate([a["xyz"], floor]).astype(np.float32),
            "color": np.concatenate([a["color"], np.full((20_000, 3), 90)]).astype(np.float32),
            "segment": np.concatenate([np.where(a["semantic_label"] >= 41, 1, 0), np.zeros(20_000)]).astype(np.int64),
            "instance": np.concatenate([a["instance_label"], np.zeros(20_000)]).astype(np.int64)}


def test_object_crops_always_hold_objects_and_centre_each_instance_equally_often():
    data = _floor_scene(0)
    random_crop, object_crop = Crop(3000), ObjectCrop(3000, object_share=1.0)
    no_obj_random = no_obj_object = 0
    centred = np.zeros(4, np.int64)
    for i in range(300):
        rng_a, rng_b, rng_c = (np.random.default_rng([i, k]) for k in range(3))
        no_obj_random += int((random_crop(data, rng_a)["instance"] >= 1).sum() == 0)
        no_obj_object += int((object_crop(data, rng_b)["instance"] >= 1).sum() == 0)
        c = object_crop.centre(data, rng_c)
        hit = np.flatnonzero((data["coord"] == c).all(axis=1))
        centred[data["instance"][hit[0]]] += 1
    assert no_obj_random > 150  # the random crops mostly miss the table (the failure mode of the old recipe)
    assert no_obj_object == 0
    assert centred[0] == 0 and centred[1:].min() > 70  # 3 instances, 100 expected each
    # object_share=0: the plain random centre again; a crop is a subset of the input
    out = ObjectCrop(3000, object_share=0.0)(data, np.random.default_rng(1))
    assert len(out["coord"]) == 3000
    assert set(map(tuple, out["coord"].tolist())) <= set(map(tuple, data["coord"].tolist()))


def test_recipe_transform_is_seeded_and_keeps_labels_attached_to_their_points():
    data = _floor_scene(1)
    t = recipe_transforms(0.01, 4000, augment=False, crop="object", object_share=0.9)
    a, b = t(data, np.random.default_rng(5)), t(data, np.random.default_rng(5))
    assert all(np.array_equal(a[k], b[k]) for k in ("coord", "segment", "instance"))
    lookup = {tuple(p): (s, i) for p, s, i in zip(data["coord"].tolist(), data["segment"], data["instance"], strict=True)}
    assert all(lookup[tuple(p)] == (s, i) for p, s, i in zip(a["coord"].tolist(), a["segment"], a["instance"], strict=True))


def test_class_weights_are_inverse_sqrt_frequency_with_unit_point_mean():
    counts = np.array([9000, 900, 100, 0])
    w = class_weights(counts, "inverse_freq", power=0.5)
    f = counts / counts.sum()
    assert np.isclose((f * w).sum(), 1.0)
    assert np.isclose(w[1] / w[0], np.sqrt(10)) and np.isclose(w[2] / w[1], 3.0)
    assert w[3] == w[:3].max()
    assert np.array_equal(class_weights(counts, "none"), np.ones(4))
    assert np.array_equal(label_counts([np.array([0, 0, 2, -1, 7]), np.array([1])], 3), [2, 1, 1])


def test_weighted_loss_is_the_weighted_mean_of_the_per_point_cross_entropy():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(50, 4, generator=g)
    segment = torch.randint(-1, 4, (50,), generator=g)
    weight = torch.tensor([0.2, 1.0, 3.0, 0.5])
    out = {"seg_logits": logits, "offset": torch.zeros(50, 3)}
    batch = {"segment": segment, "instance": torch.zeros(50, dtype=torch.int64), "coord": torch.zeros(50, 3),
             "offset": torch.tensor([50])}
    parts = combine(loss_sums(out, batch, LossConfig(), weight), LossConfig())
    keep = segment >= 0
    ce = F.cross_entropy(logits[keep], segment[keep], reduction="none")
    expected = (weight[segment[keep]] * ce).sum() / weight[segment[keep]].sum()
    assert torch.isclose(parts.seg, expected)
    plain = combine(loss_sums(out, batch, LossConfig()), LossConfig())
    assert torch.isclose(plain.seg, ce.mean())


@pytest.mark.timeout(300)
def test_overfits_one_generated_scene_to_miou_095_in_under_two_minutes(tmp_path):
    """The table top of one generated scene (20k points nearest the objects, 1 cm voxels) is learnt to
    train mIoU >= 0.95 (its classes + background) by the smoke model, one thread, in < 2 minutes."""
    from loaders.toscene import bboxes_from_labels

    t0 = time.perf_counter()
    arrays = _generated_scene(3)
    xyz = arrays["xyz"]
    centre = xyz[arrays["instance_label"] > 0].mean(axis=0)
    keep = np.sort(np.argsort(((xyz - centre) ** 2).sum(1))[:20_000])
    scene = {k: v[keep] for k, v in arrays.items() if k != "bbox"}
    scene["bbox"] = bboxes_from_labels(scene["xyz"], scene["semantic_label"], scene["instance_label"])
    assert len(np.unique(scene["semantic_label"][scene["semantic_label"] >= 41])) >= 3
    (tmp_path / "scene").mkdir()
    write_npz_atomic(tmp_path / "scene" / "id0.npz", scene)
    cfg = load_train_config(SMOKE, [
        f"data.train=[{tmp_path / 'scene'}]", f"data.val=[{tmp_path / 'scene'}]", "data.voxel_size=0.01",
        "data.max_points=100000", "data.augment=false", "data.loop=25", "train.batch_size=1", "train.epochs=6",
        "train.val_every=1", "train.log_every=0", "train.threads=1", "optim.lr=0.05", "optim.lr_step_every=4",
        "loss.class_weighting=inverse_freq",
    ])
    res = train(cfg, tmp_path / "run")
    elapsed = time.perf_counter() - t0
    mious = [m["val_mIoU53"] for m in res.metrics]
    assert res.best_miou >= 0.95, mious
    assert elapsed < 120, (elapsed, mious)


def test_objects_map_is_object_vs_background_with_unannotated_ignored():
    from loaders.label_maps import get_label_map
    from toolkit.taxonomy import tabletop_classes

    lm = get_label_map(ROOT / "training" / "configs" / "objects_map.yaml")
    assert lm.num_classes == 2 and lm.class_names == ("object", "background")
    ids = [c.id for c in tabletop_classes()]
    assert len(ids) == 52 and (lm.encode(np.array(ids)) == 0).all()
    assert (lm.encode(np.arange(1, 41)) == 1).all() and lm.encode(np.array([0]))[0] == -1
