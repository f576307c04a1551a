"""End-to-end checks of `generate` output against independent computations.

Ground truth comes from the sidecar GLB (read with trimesh) and exact point-to-triangle distances
(trimesh.proximity), not from the Open3D queries the pipeline itself uses.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from loaders.toscene import TOSCENE_KEYS
from scene_gen.dataset.runner import generate_dataset
from toolkit.contracts import Scene, load
from toolkit.taxonomy import tabletop_ids

VARIANT = "TO-vanilla"


def _scene_files(root: Path) -> list[Path]:
    return sorted((root / VARIANT).glob("*/id*.npz"))


def _gt(root: Path, stem: str):
    """(list of world-frame meshes, instance ids, class ids) from the GLB sidecar."""
    glb = trimesh.load(root / "sidecar" / VARIANT / stem / "gt_meshes.glb", force="scene")
    names = sorted(glb.geometry)
    inst = np.array([int(re.search(r"_inst(\d+)_", n).group(1)) for n in names])
    cls = np.array([int(re.search(r"_cls(\d+)$", n).group(1)) for n in names])
    return [glb.geometry[n] for n in names], inst, cls


def test_layout_and_split_lists(small_dataset):
    files = _scene_files(small_dataset)
    assert [f.parent.name for f in files].count("val") == 1 and len(files) == 5
    meta = small_dataset / "meta_data" / VARIANT
    lines = {s: (meta / f"{s}.txt").read_text().split() for s in ("train", "val")}
    assert len(lines["train"]) == 4 and len(lines["val"]) == 1
    for split, ls in lines.items():
        for line in ls:
            assert re.fullmatch(r"tabletop\d{4}_00_id\d+_0\.\d{3}", line), line
            stem = line.split("_")[2]  # how the dataset's consumers derive the file name
            assert (small_dataset / VARIANT / split / f"{stem}.npz").exists()
    with np.load(small_dataset / "meta_data" / "means" / f"{VARIANT}-means.npz") as m:
        assert m.files == ["arr_0"] and m["arr_0"].shape == (52, 3) and m["arr_0"].dtype == np.float64


def test_npz_contents_follow_the_format(small_dataset):
    allowed = set(tabletop_ids()) | {7, 2, 5, 0}  # tabletop, table, floor, chair, unannotated
    for f in _scene_files(small_dataset):
        with zipfile.ZipFile(f) as zf:
            assert [i.filename for i in zf.infolist()] == [f"{k}.npy" for k in TOSCENE_KEYS]
        with np.load(f, allow_pickle=False) as z:
            xyz, color, sem, inst, bbox = (z[k] for k in TOSCENE_KEYS)
        n = len(xyz)
        assert n > 10_000 and xyz.dtype == np.float32 and xyz.shape == (n, 3)
        assert color.shape == (n, 3) and color.dtype == np.uint8 and 0 <= color.min() and color.max() <= 255
        assert sem.shape == inst.shape == (n,)
        assert set(np.unique(sem)) <= allowed, set(np.unique(sem)) - allowed
        assert {7, 2} <= set(np.unique(sem))  # table and floor are there
        assert np.all(inst[~np.isin(sem, tabletop_ids())] == 0), "background must be instance 0"
        # z-up metres: the floor is at z = 0, objects stand on the table top (0.68-0.78 m). The floor is seen
        # from 1.2-2 m, where D435 depth noise is 5-14 mm RMS; fused, its median stays within a few mm of 0.
        assert abs(np.median(xyz[sem == 2, 2])) < 3e-3
        assert 0.6 < np.median(xyz[sem == 7, 2]) < 0.8
        # one bbox row per tabletop instance, ascending id, matching that instance's points
        ids = [i for i in np.unique(inst) if i > 0]
        assert bbox.shape == (len(ids), 7)
        for row, iid in zip(bbox, ids, strict=True):
            pts = xyz[inst == iid].astype(np.float64)
            lo, hi = pts.min(0), pts.max(0)
            np.testing.assert_allclose(row[:3], (lo + hi) / 2, atol=1e-6)
            np.testing.assert_allclose(row[3:6], hi - lo, atol=1e-6)
            assert np.unique(sem[inst == iid]).tolist() == [int(row[6])]


def test_sidecar_describes_the_scene(small_dataset):
    for f in _scene_files(small_dataset):
        side = small_dataset / "sidecar" / VARIANT / f.stem
        record = json.loads((side / "scene.json").read_text())
        scene = load(Scene, side / "scene.npz")
        assert record["scene_id"] == f.stem == scene.scene_id and record["split"] == f.parent.name
        assert record["seed"] == scene.seed and record["config"]["fusion"]["voxel_size"] == 0.004
        assert [o["instance_id"] for o in record["objects"]] == [o.instance_id for o in scene.objects]
        assert len(record["cameras"]) == 6 and record["intrinsics"]["width"] == 424
        with np.load(f) as z:
            present = set(np.unique(z["instance_label"]).tolist()) - {0}
        assert present <= {o.instance_id for o in scene.objects}
        for o in scene.objects:
            T = np.array(next(r for r in record["objects"] if r["instance_id"] == o.instance_id)["T_world_from_object"])
            assert np.array_equal(T, o.T_world_from_object)


def test_fused_surface_accuracy_and_labels_against_ground_truth(clean_dataset):
    """Clean depth: median <= 1 mm, p95 <= 3 mm, nearest-surface labels agree on >= 99 % of points.

    (The accuracy of noisy scans is tested in test_fusion_quality.py.)
    """
    rng = np.random.default_rng(0)
    medians, p95s, agreements = [], [], []
    for f in _scene_files(clean_dataset):
        meshes, inst, cls = _gt(clean_dataset, f.stem)
        with np.load(f) as z:
            xyz, sem_l, inst_l = z["xyz"].astype(np.float64), z["semantic_label"], z["instance_label"]
        pick = rng.choice(len(xyz), size=min(3000, len(xyz)), replace=False)
        q = xyz[pick]
        dist = np.stack([trimesh.proximity.closest_point(m, q)[1] for m in meshes])
        nearest = dist.argmin(0)
        d = dist.min(0)
        medians.append(np.median(d))
        p95s.append(np.percentile(d, 95))
        agreements.append(np.mean((inst[nearest] == inst_l[pick]) & (cls[nearest] == sem_l[pick])))
    print(f"median mm {np.round(np.array(medians) * 1e3, 3)}, p95 mm {np.round(np.array(p95s) * 1e3, 3)}, "
          f"label agreement {np.round(agreements, 4)}")
    assert max(medians) <= 1e-3
    assert max(p95s) <= 3e-3
    assert min(agreements) >= 0.99


def test_every_visible_object_is_in_the_cloud(small_dataset):
    for f in _scene_files(small_dataset):
        scene = load(Scene, small_dataset / "sidecar" / VARIANT / f.stem / "scene.npz")
        with np.load(f) as z:
            counts = np.bincount(z["instance_label"], minlength=len(scene.objects) + 1)
        # objects are upright on an open table and seen from 6 views: each must have points
        assert all(counts[o.instance_id] > 50 for o in scene.objects), counts


def test_same_seed_same_bytes_other_seed_other_scene(tmp_path, small_cfg, small_dataset):
    a = tmp_path / "a"
    generate_dataset(a, 2, seed=11, cfg=small_cfg, progress=False)
    for rel in ("TO-vanilla/train/id0.npz", "TO-vanilla/train/id1.npz", "sidecar/TO-vanilla/id0/scene.json",
                "sidecar/TO-vanilla/id0/scene.npz", "sidecar/TO-vanilla/id0/gt_meshes.glb"):
        assert (a / rel).read_bytes() == (small_dataset / rel).read_bytes(), rel
    b = tmp_path / "b"
    generate_dataset(b, 1, seed=12, cfg=small_cfg, progress=False)
    assert (b / "TO-vanilla/train/id0.npz").read_bytes() != (a / "TO-vanilla/train/id0.npz").read_bytes()
    sa = json.loads((a / "sidecar/TO-vanilla/id0/scene.json").read_text())
    sb = json.loads((b / "sidecar/TO-vanilla/id0/scene.json").read_text())
    assert sa["seed"] != sb["seed"] and sa["objects"] != sb["objects"]


def test_rerun_resumes_and_skips_finished_scenes(tmp_path, small_cfg):
    out = tmp_path / "ds"
    first = generate_dataset(out, 2, seed=3, cfg=small_cfg, progress=False)
    assert first.written == 2
    # simulate a crash in scene 1: its files partly there, its done-marker missing, a stale temp file
    (out / "sidecar/TO-vanilla/id1/scene.json").unlink()
    (out / "TO-vanilla/train/id1.npz.tmp-999").write_bytes(b"junk")
    id0 = (out / "TO-vanilla/train/id0.npz").stat().st_mtime_ns
    again = generate_dataset(out, 3, seed=3, cfg=small_cfg, progress=False)
    assert (again.written, again.skipped_existing) == (2, 1)
    assert (out / "TO-vanilla/train/id0.npz").stat().st_mtime_ns == id0
    assert not list(out.rglob("*.tmp-*"))
    assert len((out / "meta_data/TO-vanilla/train.txt").read_text().split()) == 3


@pytest.mark.parametrize("voxel", [0.006])
def test_voxel_size_override_changes_density(tmp_path, small_cfg, small_dataset, voxel):
    from toolkit.config import config_from_dict, config_to_dict

    data = config_to_dict(small_cfg)
    data["fusion"]["voxel_size"] = voxel
    cfg = config_from_dict(type(small_cfg), data)
    out = tmp_path / "coarse"
    generate_dataset(out, 1, seed=11, cfg=cfg, progress=False)
    with np.load(out / "TO-vanilla/train/id0.npz") as z, np.load(small_dataset / "TO-vanilla/train/id0.npz") as fine:
        # object points keep the fusion's resolution (the background is resampled to density.background_voxel)
        ratio = np.sum(fine["instance_label"] > 0) / np.sum(z["instance_label"] > 0)
    assert 1.6 < ratio < 3.2, ratio  # surface samples scale like 1 / voxel^2 (1.5^2 = 2.25)


def test_scenes_that_fail_every_attempt_are_recorded_and_the_run_goes_on(tmp_path, small_cfg):
    from toolkit.config import config_from_dict, config_to_dict

    data = config_to_dict(small_cfg)
    data["physics"].update(max_penetration=1e-9, retries=1)  # resting contacts always penetrate a little
    cfg = config_from_dict(type(small_cfg), data)
    summary = generate_dataset(tmp_path / "ds", 2, seed=1, cfg=cfg, progress=False)
    assert (summary.written, summary.failed) == (0, 2)
    lines = [json.loads(x) for x in (tmp_path / "ds" / "failures.jsonl").read_text().splitlines()]
    assert [x["scene_id"] for x in lines] == ["id0", "id1"] and all(len(x["reasons"]) == 2 for x in lines)


def test_two_workers_write_the_same_bytes_as_one(tmp_path, small_cfg, small_dataset):
    out = tmp_path / "two"
    summary = generate_dataset(out, 3, seed=11, cfg=small_cfg, progress=False, workers=2)
    assert summary.written == 3
    for k in range(3):
        split = "val" if k % 5 == 4 else "train"
        for rel in (f"TO-vanilla/{split}/id{k}.npz", f"sidecar/TO-vanilla/id{k}/scene.json",
                    f"sidecar/TO-vanilla/id{k}/scene.npz", f"sidecar/TO-vanilla/id{k}/gt_meshes.glb"):
            assert (out / rel).read_bytes() == (small_dataset / rel).read_bytes(), rel
