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
objects become void (predictions on them count neither way). *held_out*: the objects of the classes
given with `--hold-out` (classes the model under test never saw in training).

Models: `--models objects geometric NAME=PATH.pt` (a shipped name, `geometric`, or a name bound to a
checkpoint file; `+none` / `+geometric` after it: without or with the geometric baseline's combination,
as `tabletop segment --combine`, e.g. `net=objects+none` for the shipped model's net alone; `--cluster
KEY=VALUE` sets clustering fields of every learned model). `--diagnose` adds, per model, where it loses: `foreground_iou` (object points of the
prediction vs the ground truth's object pixels, points of nothing-hit pixels ignored), `recall50` (share of
ground-truth objects of >= 100 points that some proposal BEFORE NMS covers at IoU >= 0.5; for `geometric`
its final instances), `final_recall50` (the same for the final instances), `oracle_ap50` (AP50 of the final
instances re-scored by their best IoU with the ground truth: the ranking's ceiling), and the mean score of
final instances that match an object at IoU >= 0.5 (`score_tp`) and of those that do not (`score_fp`).
`--exclude-classes` skips scenes holding any of those classes (validation frames without held-out classes);
`--sidecars` takes several folders and `--split` keeps the scenes whose scene.json has that split.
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
    """Yield (name, scene, record, measured RenderedView) for the chosen views of one sidecar scene
    (`scene_gen.views.frame_clouds.sidecar_views`: the generator's own scan, same seed)."""
    from scene_gen.views.frame_clouds import sidecar_views

    for sv in sidecar_views(sidecar, views):
        yield sv.name, sv.scene, sv.record, sv.view


def _overlaps(member_of_point: np.ndarray, k: int, gt_inst: np.ndarray, gt_ids: list[int]) -> np.ndarray:
    """(K, G) IoU of K masks (per point: list of owning masks via a sparse (K, N) matrix) with G gt objects."""
    from scipy import sparse

    n = len(gt_inst)
    gidx = np.full(n, -1, np.int64)
    for j, g in enumerate(gt_ids):
        gidx[gt_inst == g] = j
    valid = gt_inst >= 0  # nothing-hit pixels (-1) count neither way
    m = member_of_point.tocsr()[:, valid] if k else sparse.csr_matrix((0, int(valid.sum())))
    gv = gidx[valid]
    hit = gv >= 0
    g = sparse.csr_matrix((np.ones(int(hit.sum())), (np.flatnonzero(hit), gv[hit])), shape=(len(gv), len(gt_ids)))
    inter = np.asarray((m @ g).todense()) if k and len(gt_ids) else np.zeros((k, len(gt_ids)))
    size_p = np.asarray(m.sum(axis=1)).ravel() if k else np.zeros(0)
    size_g = np.asarray(g.sum(axis=0)).ravel()
    union = size_p[:, None] + size_g[None, :] - inter
    return inter / np.maximum(union, 1)


def _instance_matrix(instance: np.ndarray, k: int):
    from scipy import sparse

    pts = np.flatnonzero(instance > 0)
    return sparse.csr_matrix((np.ones(len(pts)), (instance[pts] - 1, pts)), shape=(k, len(instance)))


def diagnose_frame(seg, xyz, color, gt_inst, pred, big: list[int]) -> dict:
    """Per-frame diagnostics of one model (module docstring): foreground intersection / union counts, the best
    proposal and final IoU of each big gt object, and the final instances' scores and best IoUs."""
    from scipy import sparse

    valid = gt_inst >= 0
    fg_gt = gt_inst > 0
    fg_pred = pred.semantic == OBJECT
    out = {"fg_inter": int((fg_pred & fg_gt & valid).sum()), "fg_union": int(((fg_pred | fg_gt) & valid).sum())}
    k = len(pred.scores)
    final = _overlaps(_instance_matrix(np.asarray(pred.instance, np.int64), k), k, gt_inst, big)
    out["final_best"] = final.max(axis=0).tolist() if k else [0.0] * len(big)
    out["final_scores"] = np.asarray(pred.scores, float).tolist()
    out["final_iou"] = final.max(axis=1).tolist() if len(big) else [0.0] * k
    if hasattr(seg, "forward_voxels"):
        from training.instances.pipeline import object_classes_of, proposals_for_objects

        vcoord, inverse, o = seg.forward_voxels(xyz, color)
        sem = o["seg_logits"].argmax(dim=1).cpu().numpy()
        props = proposals_for_objects(vcoord, sem, o["offset"].float().cpu().numpy(),
                                      object_classes_of(seg.label_map), seg.instances.clustering)
        kp = len(props)
        if kp:
            pv = props.mask_matrix().tocsc()  # (K, V)
            to_pts = sparse.csr_matrix((np.ones(len(inverse)), (inverse, np.arange(len(inverse)))),
                                       shape=(pv.shape[1], len(inverse)))
            member = (pv @ to_pts).tocsr()
            prop = _overlaps(member, kp, gt_inst, big)
            out["proposal_best"] = prop.max(axis=0).tolist()
        else:
            out["proposal_best"] = [0.0] * len(big)
        out["proposals"] = kp
    else:
        out["proposal_best"] = out["final_best"]
        out["proposals"] = k
    return out


def summarise_diagnostics(rows: list[dict], oracle: list, cfg) -> dict:
    """The model's diagnostics over all frames (module docstring); `oracle`: the frames' SceneMatches of the
    final instances scored by their best IoU."""
    from training.evaluation.instance import evaluate_instances

    inter = sum(r["fg_inter"] for r in rows)
    union = sum(r["fg_union"] for r in rows)
    prop = np.concatenate([np.asarray(r["proposal_best"], float) for r in rows]) if rows else np.zeros(0)
    fin = np.concatenate([np.asarray(r["final_best"], float) for r in rows]) if rows else np.zeros(0)
    sc = np.concatenate([np.asarray(r["final_scores"], float) for r in rows]) if rows else np.zeros(0)
    iou = np.concatenate([np.asarray(r["final_iou"], float) for r in rows]) if rows else np.zeros(0)
    tp = iou >= 0.5
    return {"foreground_iou": inter / max(union, 1), "recall50": float(np.mean(prop >= 0.5)) if len(prop) else None,
            "final_recall50": float(np.mean(fin >= 0.5)) if len(fin) else None,
            "proposals_per_frame": float(np.mean([r["proposals"] for r in rows])) if rows else None,
            "instances_per_frame": float(len(sc) / max(len(rows), 1)),
            "score_tp": float(sc[tp].mean()) if tp.any() else None,
            "score_fp": float(sc[~tp].mean()) if (~tp).any() else None,
            "false_instances": int((~tp).sum()), "true_instances": int(tp.sum()),
            "oracle_ap50": evaluate_instances(oracle, cfg).ap50 if oracle else None}


def sidecar_list(folders: list[str], count: int, split: str | None, exclude: set[str]) -> list[Path]:
    """The first `count` sidecar scene folders (numeric id order within each folder, folders in order) with
    the given split (None: any) and none of the `exclude` classes."""
    from scene_gen.views.frame_clouds import sidecar_classes

    out = []
    for folder in folders:
        found = sorted((q for q in Path(folder).iterdir() if (q / "scene.npz").is_file()),
                       key=lambda q: (len(q.name), q.name))
        for q in found:
            if split is not None and json.loads((q / "scene.json").read_text()).get("split") != split:
                continue
            if exclude and sidecar_classes(q) & exclude:
                continue
            out.append(q)
    return out[:count]


def load_models(specs: list[str], method: str | None = None, combine: str = "model", cluster: dict | None = None):
    """{name: segmenter} of `--models` entries: `geometric`, a shipped name or file, or NAME=PATH, each
    optionally with `+geometric` / `+none` (combined with the geometric baseline or not, as `tabletop segment
    --combine`; default `combine`, "model": what the checkpoint says) and `@boundary` / `@dual` (its
    clustering; default `method`, None: the model's); `cluster`: ClusterConfig fields set on every learned model."""
    from training.baselines.geometric import GeometricSegmenter
    from training.inference.consensus import with_combine
    from training.inference.segment import Segmenter
    from training.models_zoo import resolve_model

    segs = {}
    for spec in specs:
        spec, _, own = spec.partition("@")
        spec, _, mix = spec.partition("+")
        name, _, path = spec.partition("=")
        path = path or name
        if own and own not in ("boundary", "dual"):
            raise SystemExit(f"--models {spec}@{own}: the clustering is boundary or dual")
        if name in segs:
            raise SystemExit(f"--models: two entries named {name!r}; give one a name (NAME={path}{'+' + mix if mix else ''})")
        if path == "geometric":
            segs[name] = GeometricSegmenter()
            continue
        seg = Segmenter.from_checkpoint(resolve_model(path), device="cpu")
        if own or method or cluster:
            inst = seg.instances
            unknown = sorted(set(cluster or {}) - {f.name for f in dataclasses.fields(inst.clustering)})
            if unknown:
                raise SystemExit(f"--cluster {', '.join(unknown)}: not a ClusterConfig field")
            fields = {k: type(getattr(inst.clustering, k))(v) for k, v in (cluster or {}).items()}
            fields.update({"method": own or method} if own or method else {})
            seg = dataclasses.replace(seg, instances=dataclasses.replace(
                inst, clustering=dataclasses.replace(inst.clustering, **fields)))
        segs[name] = with_combine(seg, mix or combine)
    return segs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sidecars", required=True, nargs="+", help="folders of sidecar scene folders (id*/scene.npz + scene.json)")
    p.add_argument("--scenes", type=int, default=30)
    p.add_argument("--split", default=None, help="only scenes whose scene.json split is this (e.g. val)")
    p.add_argument("--exclude-classes", nargs="*", default=[], help="skip scenes holding any of these classes")
    p.add_argument("--hold-out", nargs="*", default=[], help="classes held out of training: the held_out subset")
    p.add_argument("--diagnose", action="store_true", help="foreground IoU, proposal recall, ranking per model")
    p.add_argument("--centre", action="store_true", help="table-centred frames (loaders.rgbd.frame centre=True)")
    p.add_argument("--true-pose", action="store_true", help="diagnostic: place each frame with the renderer's own "
                   "camera pose (the scene's world frame, table-centred) instead of levelling it")
    p.add_argument("--views", type=int, nargs="+", default=[0, 3])
    p.add_argument("--models", nargs="+", default=["objects", "geometric"],
                   help="geometric, a shipped model name or checkpoint, or NAME=PATH.pt; +geometric / +none: combined with "
                   "the geometric baseline or not; @boundary / @dual: its clustering")
    p.add_argument("--method", choices=("boundary", "dual"), default=None,
                   help="clustering of the learned models (default: segment's, boundary)")
    p.add_argument("--combine", choices=("model", "geometric", "none"), default="model",
                   help="the learned models' instances with the geometric baseline's (as tabletop segment --combine)")
    p.add_argument("--cluster", nargs="*", default=[], metavar="KEY=VALUE",
                   help="clustering settings of the learned models (ClusterConfig fields, e.g. boundary_scale=4)")
    p.add_argument("--touch", type=float, default=0.01)
    p.add_argument("--out", default=None, help="JSON file of the results")
    args = p.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from loaders.rgbd.frame import RGBDFrame, frame_points
    from toolkit.taxonomy import tabletop_ids
    from training.evaluation.instance import (
        InstanceEvalConfig,
        csr_from_instance_labels,
        evaluate_instances,
        match_scene,
    )

    cluster = {}
    for item in args.cluster:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--cluster {item!r}: expected KEY=VALUE")
        cluster[key] = value
    segs = load_models(args.models, args.method, args.combine, cluster)
    cfg = InstanceEvalConfig(classes=(OBJECT,))
    table = set(int(i) for i in tabletop_ids())
    held = set(args.hold_out)
    sidecars = sidecar_list(args.sidecars, args.scenes, args.split, set(args.exclude_classes))
    keys = ("all", "touching", "in_container", "hard", "held_out")
    matches = {m: {k: [] for k in keys} for m in segs}
    oracle = {m: [] for m in segs}
    diag = {m: [] for m in segs}
    seconds = {m: 0.0 for m in segs}
    counts = {"frames": 0, "objects": 0, "touching": 0, "in_container": 0, "hard": 0, "held_out": 0}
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
            held_ids = {int(o["instance_id"]) for o in record["objects"] if o["class_name"] in held}
            counts["frames"] += 1
            counts["objects"] += len(big)
            subsets = {"all": None, "touching": touching, "in_container": inside, "hard": touching | inside,
                       "held_out": held_ids}
            for key in keys[1:]:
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
                if args.diagnose:
                    row = diagnose_frame(seg, pts.xyz, pts.color.astype(np.float32), gt_inst, pred, sorted(big))
                    diag[m].append(row)
                    oracle[m].append(match_scene(gt_sem, gt_inst, idx, off, classes,
                                                 np.asarray(row["final_iou"], np.float64), cfg, name))
        print(f"{sidecar.name}: {counts['frames']} frames so far", file=sys.stderr, flush=True)
    result = {"frames": counts["frames"], "scenes": len(sidecars), "views": args.views, "counts": counts,
              "sidecars": args.sidecars, "split": args.split, "exclude_classes": args.exclude_classes,
              "hold_out": sorted(held), "method": args.method, "combine": args.combine, "cluster": cluster, "models_given": args.models, "centre": args.centre, "true_pose": args.true_pose,
              "level_failures": level_fail, "models": {}}
    for m in segs:
        rep = {k: evaluate_instances(v, cfg) for k, v in matches[m].items()}
        result["models"][m] = {k: {"ap50": r.ap50, "ap": r.ap, "ap25": r.ap25} for k, r in rep.items()}
        result["models"][m]["seconds_per_frame"] = seconds[m] / max(1, counts["frames"])
        if args.diagnose:
            result["models"][m]["diagnostics"] = summarise_diagnostics(diag[m], oracle[m], cfg)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        from toolkit.io import write_json_atomic

        write_json_atomic(args.out, json.loads(json.dumps(result).replace("NaN", "null")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
