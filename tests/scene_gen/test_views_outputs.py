"""Per-view outputs of `tabletop generate` (issue 18): a 3-scene run with output.views=[frames, bop, coco].

pycocotools reads the COCO files and its annToMask equals the written instance masks on every annotation;
the BOP files follow the BOP conventions (models projected with cam_K and the gt poses land in their
masks, visib_fract = px_count_visib / px_count_all, one obj_id per mesh); the manifest hashes every view file; `tabletop fuse` of a frames folder reproduces the scene's cloud
(median within 1 mm); a default run writes no views; a view folder is only ever in place whole.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import generate_dataset
from scene_gen.fusion.rgbd_images import read_depth_png

SMALL = ("sensor.width=320", "sensor.height=240", "sensor.num_views=4", "physics.collision=convex",
         "output.write_gt_meshes=false", "split.val_every=3")
VIEWS = "views/TO-vanilla"


def _png(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path))


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("views") / "ds"
    cfg = resolve_generate_config("vanilla", None, (*SMALL, "output.views=[frames,bop,coco]"))
    generate_dataset(out, 3, 7, cfg, progress=False)
    return out


def _records(run: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((run / "sidecar" / "TO-vanilla").glob("id*/scene.json"))]


def test_pycocotools_masks_equal_the_written_instance_masks(run):
    from pycocotools.coco import COCO

    splits = sorted(p.stem for p in (run / VIEWS / "coco").glob("*.json"))
    assert splits == ["train", "val"]
    checked = 0
    for split in splits:
        coco = COCO(str(run / VIEWS / "coco" / f"{split}.json"))
        assert len(coco.loadCats(coco.getCatIds())) == 52
        for ann in coco.loadAnns(coco.getAnnIds()):
            img = coco.loadImgs(ann["image_id"])[0]
            color = run / VIEWS / img["file_name"]
            inst = _png(Path(str(color).replace("/color/", "/instance/")))
            truth = inst == ann["instance_id"]
            m = coco.annToMask(ann).astype(bool)
            assert np.array_equal(m, truth), (img["file_name"], ann["instance_id"])
            assert ann["area"] == int(truth.sum()) and ann["iscrowd"] == 0
            ys, xs = np.nonzero(truth)
            assert ann["bbox"] == [xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1]
            assert _png(color).shape == (img["height"], img["width"], 3)
            checked += 1
    assert checked > 10


def test_scene_json_visibility_matches_the_coco_fractions(run):
    for rec in _records(run):
        vis = {r["instance_id"]: r for r in rec["visibility"]}
        assert set(vis) == {o["instance_id"] for o in rec["objects"]}
        for r in vis.values():
            for f, a, v in zip(r["visible_fraction"], r["px_count_all"], r["px_count_visib"], strict=True):
                assert 0 <= v <= a and f == pytest.approx(v / a if a else 0.0, abs=1e-6)
        seen = np.load(run / rec["files"]["visibility"])["views_seen"]
        with np.load(run / rec["files"]["cloud"]) as z:
            assert seen.shape == (len(z["xyz"]),) and seen.dtype == np.uint8
        assert seen.max() <= len(rec["cameras"]) and np.mean(seen > 0) > 0.95
    card = json.loads((run / "dataset_card.json").read_text())
    assert card["visibility"]["instances"] == sum(len(r["objects"]) for r in _records(run))


def test_manifest_hashes_every_view_file(run):
    lines = [json.loads(s) for s in (run / "manifest.jsonl").read_text().splitlines()]
    for entry in lines:
        views = {k: v for k, v in entry["files"].items() if v["path"].startswith("views/")}
        on_disk = sorted(p.relative_to(run).as_posix() for p in (run / VIEWS / "frames").rglob("*")
                         if p.is_file() and f"/{entry['scene_id']}/" in p.as_posix())
        assert on_disk and set(on_disk) <= {v["path"] for v in views.values()}
        for v in views.values():
            assert hashlib.sha256((run / v["path"]).read_bytes()).hexdigest() == v["sha256"]
    # the run-level files (COCO per split, BOP models and object ids) are hashed in the dataset card
    card = json.loads((run / "dataset_card.json").read_text())["view_files"]
    listed = {e["files"][k]["path"] for e in lines for k in e["files"]}
    everything = {p.relative_to(run).as_posix() for p in (run / "views").rglob("*") if p.is_file()}
    listed = {p for p in listed if p.startswith("views/")}
    assert everything == listed | set(card) and not listed & set(card)
    assert any(k.endswith(".json") and "/coco/" in f"/{k}" for k in card) and any("/models/" in k for k in card)
    for rel, digest in card.items():
        assert hashlib.sha256((run / rel).read_bytes()).hexdigest() == digest


def test_frames_hold_labels_and_clean_depth(run):
    rec = _records(run)[0]
    folder = run / VIEWS / "frames" / rec["split"] / rec["scene_id"]
    labels = json.loads((folder / "labels.json").read_text())
    frames = json.loads((folder / "frames.json").read_text())
    assert len(labels["frames"]) == len(frames["frames"]) == len(rec["cameras"])
    ids = {o["instance_id"] for o in rec["objects"]}
    for f, cam in zip(labels["frames"], rec["cameras"], strict=True):
        inst = _png(folder / f["instance"])
        assert inst.dtype == np.uint16 and set(np.unique(inst).tolist()) <= ids | {0}
        assert np.allclose(f["T_world_from_camera"], cam["T_world_from_camera"])
        clean = read_depth_png(folder / f["depth_clean"])
        assert clean.dtype == np.uint16 and clean.max() > 0


def test_fuse_of_a_frames_folder_reproduces_the_cloud(run, tmp_path):
    from scipy.spatial import cKDTree

    rec = _records(run)[0]
    folder = run / VIEWS / "frames" / rec["split"] / rec["scene_id"]
    out = tmp_path / "fused.npz"
    res = subprocess.run([sys.executable, "-m", "toolkit", "fuse", str(folder), "--out", str(out), "--no-level",
                          "--quiet"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    with np.load(out) as z:
        fused = z["xyz"]
    with np.load(run / rec["files"]["cloud"]) as z:
        ours = z["xyz"]
    d, _ = cKDTree(fused).query(ours)
    assert float(np.median(d)) <= 0.001, np.median(d)


def test_default_run_writes_no_views(tmp_path):
    cfg = resolve_generate_config("vanilla", None, SMALL)
    generate_dataset(tmp_path / "ds", 1, 7, cfg, progress=False)
    assert not (tmp_path / "ds" / "views").exists()
    rec = _records(tmp_path / "ds")[0]
    assert "visibility" not in rec and not any(k.startswith(("frames", "coco", "visib")) for k in rec["files"])


def _bop_scenes(run: Path):
    for rec in _records(run):
        yield rec, run / VIEWS / "bop" / rec["split"] / f"{rec['index']:06d}"


def test_bop_models_project_into_their_masks(run):
    import trimesh
    from scipy.ndimage import binary_dilation

    models = run / VIEWS / "bop" / "models"
    info = json.loads((models / "models_info.json").read_text())
    names = json.loads((models / "obj_ids.json").read_text())
    mesh_of = {}
    checked = 0
    for rec, folder in _bop_scenes(run):
        cams = json.loads((folder / "scene_camera.json").read_text())
        gt = json.loads((folder / "scene_gt.json").read_text())
        gt_info = json.loads((folder / "scene_gt_info.json").read_text())
        assert len(cams) == len(gt) == len(gt_info) == len(rec["cameras"])
        for view, entries in gt.items():
            K = np.array(cams[view]["cam_K"]).reshape(3, 3)
            # the camera pose of scene_camera is the true one
            T_cw = np.linalg.inv(np.array(rec["cameras"][int(view)]["T_world_from_camera"]))
            assert np.allclose(np.array(cams[view]["cam_R_w2c"]).reshape(3, 3), T_cw[:3, :3], atol=1e-9)
            assert np.allclose(cams[view]["cam_t_w2c"], T_cw[:3, 3] * 1000, atol=1e-6)
            for g, (e, inf, obj) in enumerate(zip(entries, gt_info[view], rec["objects"], strict=True)):
                assert names[str(e["obj_id"])] == obj["asset"]  # one id per mesh, across scenes
                a, v = inf["px_count_all"], inf["px_count_visib"]
                assert inf["visib_fract"] == pytest.approx(v / a if a else 0.0, abs=1e-6)
                mask = _png(folder / "mask" / f"{int(view):06d}_{g:06d}.png") > 0
                visib = _png(folder / "mask_visib" / f"{int(view):06d}_{g:06d}.png") > 0
                assert int(mask.sum()) == a and int(visib.sum()) == v and not np.any(visib & ~mask)
                if e["obj_id"] not in mesh_of:
                    mesh_of[e["obj_id"]] = trimesh.load(models / f"obj_{e['obj_id']:06d}.ply", process=False)
                # area-weighted surface points of the model (mm, model frame), fixed seed
                pts = np.asarray(trimesh.sample.sample_surface(mesh_of[e["obj_id"]], 2000, seed=0)[0])
                pc = pts @ np.array(e["cam_R_m2c"]).reshape(3, 3).T + np.array(e["cam_t_m2c"])
                uv = pc @ K.T
                u, w = np.rint(uv[:, 0] / uv[:, 2]).astype(int), np.rint(uv[:, 1] / uv[:, 2]).astype(int)
                h, wd = mask.shape
                inside = (pc[:, 2] > 0) & (u >= 0) & (u < wd) & (w >= 0) & (w < h)
                if a == 0 or inside.mean() < 1.0 or inf["visib_fract"] < 1.0:
                    continue  # BOP's check: unoccluded objects wholly in the image
                # a vertex of a sub-pixel part (a fork's tine) may fall between pixel centres: one pixel of slack
                near = binary_dilation(mask, np.ones((3, 3), bool))
                assert near[w, u].mean() >= 0.95, (obj["asset"], view, near[w, u].mean())
                checked += 1
    assert checked >= 5
    for oid, mesh in mesh_of.items():
        v = np.asarray(mesh.vertices)
        d = np.sqrt(((v[:, None, :] - v[None, :, :]) ** 2).sum(-1)).max() if len(v) < 4000 else None
        if d is not None:
            assert info[str(oid)]["diameter"] == pytest.approx(d, rel=1e-6)
        assert info[str(oid)]["size_z"] == pytest.approx(np.ptp(v[:, 2]), rel=1e-6)


def test_bop_depth_is_the_measured_depth_in_mm(run):
    rec, folder = next(_bop_scenes(run))
    cams = json.loads((folder / "scene_camera.json").read_text())
    frames = run / VIEWS / "frames" / rec["split"] / rec["scene_id"]
    scale = json.loads((frames / "frames.json").read_text())["depth_scale"]
    for view in cams:
        bop = _png(folder / "depth" / f"{int(view):06d}.png").astype(np.float64) * cams[view]["depth_scale"]
        ours = _png(frames / "depth" / f"{int(view):06d}.png").astype(np.float64) / scale * 1000
        assert np.allclose(bop, ours, atol=1e-9) and bop.max() > 0


def test_visibility_alone_writes_the_sidecar_and_no_views(tmp_path):
    cfg = resolve_generate_config("vanilla", None, (*SMALL, "output.visibility=true"))
    generate_dataset(tmp_path / "ds", 1, 7, cfg, progress=False)
    assert not (tmp_path / "ds" / "views").exists()
    rec = _records(tmp_path / "ds")[0]
    assert sorted(k for k in rec["files"] if k not in ("cloud", "scene")) == ["visibility"]
    assert [r["instance_id"] for r in rec["visibility"]] == [o["instance_id"] for o in rec["objects"]]
    assert "Visibility (" in (tmp_path / "ds" / "README.md").read_text()
