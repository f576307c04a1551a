"""Class-agnostic AP50 on single RGB-D frames of unseen generated scenes: shipped `objects` vs `geometric`.

    python benchmarks/bench_single_frames.py --sidecars /work/r19/van/data/test_src/sidecar/TO-vanilla \
        --scenes 30 --views 0 3 --out runs/single_frames.json

Each scene's sidecar (scene.npz + scene.json: the Scene, its seed and sensor config) is rescanned with
the generator's own scan (`scene_gen.sensor.scan.scan_scene`, same seed, so the views are those the
dataset fused; D435i noise on), without composing or settling again. Every chosen view's MEASURED
colour + depth is one frame; it goes through what `tabletop segment` does with a frame
(`loaders.rgbd.frame.frame_points`: back-project, level; then the model's `predict`). Ground truth: the
renderer's instance and semantic images at the same pixels, every tabletop class relabelled to one
class (41, "object"); ScanNet AP protocol (`training.evaluation.instance`, background void,
instances < 100 points ignored).

Subsets ("hard"): a ground-truth object is *touching* when some of its frame points lie within
`--touch` (1 cm) of another object's frame points, and *in a container* when its centre (mean of the
mesh's world vertices) lies inside the xy box of a bowl / dishes / saucepan of the scene and its lowest
vertex above that container's lowest. A subset's AP50 keeps only its objects as ground truth; the other
objects become void (predictions on them count neither way).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

OBJECT = 41
CONTAINERS = ("bowl", "dishes", "saucepan")


def _hard_sets(scene, record, xyz: np.ndarray, inst: np.ndarray, touch: float) -> tuple[set[int], set[int]]:
    """(touching instance ids, in-container instance ids) of one frame."""
    from scipy.spatial import cKDTree

    ids = [int(i) for i in np.unique(inst[inst > 0])]
    touching = set()
    trees = {i: cKDTree(xyz[inst == i]) for i in ids}
    for a, b in itertools.combinations(ids, 2):
        if trees[a].count_neighbors(trees[b], touch) > 0:
            touching |= {a, b}
    names = {int(o["instance_id"]): o["class_name"] for o in record["objects"]}
    verts = {e.instance_id: e.world_vertices() for e in scene.elements if e.instance_id > 0}
    inside = set()
    for c, cname in names.items():
        if cname not in CONTAINERS or c not in verts:
            continue
        lo, hi = verts[c].min(axis=0), verts[c].max(axis=0)
        for o, v in verts.items():
            if o == c:
                continue
            centre = v.mean(axis=0)
            if np.all(centre[:2] > lo[:2]) and np.all(centre[:2] < hi[:2]) and v[:, 2].min() > lo[2] + 0.005:
                inside.add(o)
    return touching, inside


def frames_of(sidecar: Path, views: list[int]):
    """Yield (name, scene, record, measured RenderedView) for the chosen views of one sidecar scene."""
    from scene_gen.dataset.view_cli import sensor_config_of
    from scene_gen.sensor.scan import scan_scene
    from toolkit.contracts import Scene, load

    record = json.loads((sidecar / "scene.json").read_text())
    scene = load(Scene, sidecar / "scene.npz")
    cfg = sensor_config_of(record, sidecar / "scene.json")
    top = max(views)
    for view in itertools.islice(scan_scene(scene, cfg, record["seed"]), top + 1):
        if view.index in views:
            yield f"{sidecar.name}_v{view.index}", scene, record, view.measured


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sidecars", required=True, help="folder of sidecar scene folders (id*/scene.npz + scene.json)")
    p.add_argument("--scenes", type=int, default=30)
    p.add_argument("--centre", action="store_true", help="table-centred frames (loaders.rgbd.frame centre=True)")
    p.add_argument("--true-pose", action="store_true", help="diagnostic: place each frame with the renderer's own "
                   "camera pose (the scene's world frame, table-centred) instead of levelling it")
    p.add_argument("--views", type=int, nargs="+", default=[0, 3])
    p.add_argument("--models", nargs="+", default=["objects", "geometric"])
    p.add_argument("--touch", type=float, default=0.01)
    p.add_argument("--out", default=None, help="JSON file of the results")
    args = p.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from loaders.rgbd.frame import RGBDFrame, frame_points
    from toolkit.taxonomy import tabletop_ids
    from training.baselines.geometric import GeometricSegmenter
    from training.evaluation.instance import (
        InstanceEvalConfig,
        csr_from_instance_labels,
        evaluate_instances,
        match_scene,
    )
    from training.inference.segment import Segmenter
    from training.models_zoo import resolve_model

    segs = {m: GeometricSegmenter() if m == "geometric" else Segmenter.from_checkpoint(resolve_model(m), device="cpu")
            for m in args.models}
    cfg = InstanceEvalConfig(classes=(OBJECT,))
    table = set(int(i) for i in tabletop_ids())
    sidecars = sorted((p for p in Path(args.sidecars).iterdir() if (p / "scene.npz").is_file()),
                      key=lambda q: (len(q.name), q.name))[: args.scenes]
    matches = {m: {"all": [], "touching": [], "in_container": [], "hard": []} for m in args.models}
    seconds = {m: 0.0 for m in args.models}
    counts = {"frames": 0, "objects": 0, "touching": 0, "in_container": 0, "hard": 0}
    level_fail = 0
    for sidecar in sidecars:
        for name, scene, record, view in frames_of(sidecar, args.views):
            frame = RGBDFrame(view.color, view.depth, view.camera.intrinsics, name)
            pts = frame_points(frame, centre=args.centre, level=not args.true_pose)
            if args.true_pose:
                T = np.asarray(view.camera.T_world_from_camera, np.float64)
                world = (pts.xyz.astype(np.float64) @ T[:3, :3].T + T[:3, 3]).astype(np.float32)
                pts = dataclasses.replace(pts, xyz=world, T_world_from_camera=T)
            gt_inst = view.instance.ravel()[pts.pixel].astype(np.int64)
            sem = view.semantic.ravel()[pts.pixel].astype(np.int64)
            gt_sem = np.where(np.isin(sem, list(table)), OBJECT, sem)
            touching, inside = _hard_sets(scene, record, pts.xyz, gt_inst, args.touch)
            sizes = {int(i): int((gt_inst == i).sum()) for i in np.unique(gt_inst[gt_inst > 0])}
            big = {i for i, n in sizes.items() if n >= cfg.min_region_size}
            counts["frames"] += 1
            counts["objects"] += len(big)
            subsets = {"all": None, "touching": touching, "in_container": inside, "hard": touching | inside}
            for key in ("touching", "in_container", "hard"):
                counts[key] += len(subsets[key] & big)
            for m, seg in segs.items():
                t0 = time.perf_counter()
                pred = seg.predict(pts.xyz, pts.color.astype(np.float32))
                seconds[m] += time.perf_counter() - t0
                idx, off = csr_from_instance_labels(pred.instance, len(pred.scores))
                classes = np.full(len(pred.scores), OBJECT, np.int64)
                for key, keep in subsets.items():
                    g = gt_inst if keep is None else np.where((gt_inst > 0) & ~np.isin(gt_inst, list(keep)), -1, gt_inst)
                    matches[m][key].append(match_scene(gt_sem, g, idx, off, classes, pred.scores, cfg, name))
        print(f"{sidecar.name}: {counts['frames']} frames so far", file=sys.stderr, flush=True)
    result = {"frames": counts["frames"], "scenes": len(sidecars), "views": args.views, "counts": counts,
              "centre": args.centre, "true_pose": args.true_pose,
              "level_failures": level_fail, "models": {}}
    for m in args.models:
        rep = {k: evaluate_instances(v, cfg) for k, v in matches[m].items()}
        result["models"][m] = {k: {"ap50": r.ap50, "ap": r.ap, "ap25": r.ap25} for k, r in rep.items()}
        result["models"][m]["seconds_per_frame"] = seconds[m] / max(1, counts["frames"])
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        from toolkit.io import write_json_atomic

        write_json_atomic(args.out, json.loads(json.dumps(result).replace("NaN", "null")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
