"""The paper's ablation on generated data: semantic only, + clustering, + ScoreNet/NMS (and MNFS on/off).

    python benchmarks/ablation_instances.py --data DATASET_ROOT --variant crowd --model CKPT [--model CKPT2 ...]
           [--scorenet-steps 600]

For each checkpoint the network runs once per validation scene (voxelised as in training, mapped back to
every point). Three instance stages are then compared on the same outputs:

* semantic only: the network's classes; instances = regions of one predicted class grown in the original
  coordinates (the offsets are ignored), scored by mean confidence, NMS;
* + clustering: the paper's boundary clustering on the offset-shifted points, scored by mean confidence,
  NMS; each instance's points take its class (the instance keeps objects whole);
* + ScoreNet/NMS: proposals of both clustering methods scored by a ScoreNet trained on the training scenes'
  features (training.instances.train_scorenet), NMS, class per instance as above;
* + class-agnostic: the clustering row with `clustering.class_agnostic` (clusters cross predicted classes
  and take their majority class, so the instance step can also correct the semantics).

Prints mIoU (52 classes, 53 as TO-Scene's released code counts it, and 52 + background), and instance AP / AP50 / AP25
(ScanNet protocol) per row, and writes the table as JSON beside the first checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from loaders.torch.collate import collate_points
from loaders.torch.dataset import to_tensors
from loaders.torch.transforms import GridSample
from loaders.toscene import read_scene
from toolkit.io import write_json_atomic
from training.evaluation.instance import (
    InstanceEvalConfig,
    csr_from_instance_labels,
    evaluate_instances,
    match_scene,
)
from training.evaluation.semantic import SemanticAccumulator
from training.inference.segment import Segmenter
from training.instances.nms import assign_points, mask_nms
from training.instances.pipeline import (
    object_classes_of,
    proposals_for_objects,
    score_proposals,
    segment_from_outputs,
)
from training.instances.proposals import Proposals
from training.instances.train_scorenet import collect_samples, train_scorenet


def scene_files(root: Path, variant: str, split: str) -> list[Path]:
    return sorted((root / f"TO-{variant}" / split).glob("id*.npz"), key=lambda p: int(p.stem[2:]))


@torch.no_grad()
def network_outputs(seg: Segmenter, path: Path):
    scene = read_scene(path, bbox_check="off")
    vox = GridSample(seg.voxel_size, return_inverse=True, random_point=False)(
        {"coord": scene.xyz.astype(np.float32), "color": scene.color.astype(np.float32)}, None)
    inverse = vox.pop("inverse")
    batch = collate_points([to_tensors({"coord": vox["coord"], "color": vox["color"]})])
    out = seg.model({k: v.to(seg.device) for k, v in batch.items()})
    return scene, vox["coord"].astype(np.float64), inverse, {k: v.detach().cpu() for k, v in out.items()}


def refine_semantics(semantic_vox: np.ndarray, result, label_map) -> np.ndarray:
    """Points of each final instance take the instance's class (training index); others keep theirs."""
    out = semantic_vox.copy()
    encode = {int(r): i for i, r in enumerate(label_map.decode(np.arange(label_map.num_classes)))}
    for k, cls in enumerate(label_map.decode(result.classes) if len(result.classes) else []):
        out[result.instance == k + 1] = encode[int(cls)]
    return out


def run_variant(seg: Segmenter, cached, stage: str, scorenet=None):
    sem = SemanticAccumulator()
    matches = []
    objects = object_classes_of(seg.label_map)
    t = 0.0
    for scene, coord, inverse, out in cached:
        semantic_vox = out["seg_logits"].argmax(dim=1).numpy()
        outputs = dict(out)
        cfg = seg.instances
        t0 = time.perf_counter()
        if stage == "semantic":
            outputs["offset"] = torch.zeros_like(out["offset"])
        if stage == "agnostic":
            cfg = dataclasses.replace(cfg, clustering=dataclasses.replace(cfg.clustering, class_agnostic=True))
        if stage == "scorenet":  # both clusterings' proposals, scored by the ScoreNet, then NMS
            offset = out["offset"].float().numpy()
            props = Proposals.concat([
                proposals_for_objects(coord, semantic_vox, offset, objects, dataclasses.replace(cfg.clustering, method=m))
                for m in ("boundary", "dual")])
            props = props.with_scores(score_proposals(props, coord, out["feat"], scorenet, None))
            result = assign_points(props, mask_nms(props, cfg.nms_iou, cfg.score_threshold, cfg.min_points), cfg.min_points)
        else:
            result = segment_from_outputs(coord, outputs, objects, scorenet=None, cfg=cfg)
        t += time.perf_counter() - t0
        refined = semantic_vox if stage == "semantic" else refine_semantics(semantic_vox, result, seg.label_map)
        raw = seg.label_map.decode(refined)[inverse]
        sem.add(scene.semantic, raw)
        inst = result.instance[inverse]
        idx, off = csr_from_instance_labels(inst, len(result.scores))
        matches.append(match_scene(scene.semantic, scene.instance, idx, off, seg.label_map.decode(result.classes),
                                   result.scores, InstanceEvalConfig(), name=scene.name))
    s52 = sem.scores_52()
    rep = evaluate_instances(matches, InstanceEvalConfig())
    s53 = sem.scores_with_background()
    return {"miou52": s52.miou, "miou53_released": sem.released_miou()["53"], "miou52_plus_background": s53.miou,
            "macc52": s52.macc, "oa52": s52.oa, "ap": rep.ap, "ap50": rep.ap50,
            "ap25": rep.ap25, "instance_seconds_per_scene": t / len(cached)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--variant", default="crowd")
    ap.add_argument("--model", action="append", required=True)
    ap.add_argument("--scorenet-steps", type=int, default=600)
    ap.add_argument("--max-val", type=int, default=0)
    ap.add_argument("--scorenet-scenes", type=int, default=30, help="training scenes the ScoreNet learns from")
    args = ap.parse_args()
    root = Path(args.data)
    val = scene_files(root, args.variant, "val")[: args.max_val or None]
    train = scene_files(root, args.variant, "train")
    rows = []
    for ckpt in args.model:
        seg = Segmenter.from_checkpoint(ckpt, device="cpu")
        cached = [network_outputs(seg, p) for p in val]
        try:
            net, _ = train_scorenet(collect_samples(seg, train[: args.scorenet_scenes]), args.scorenet_steps, seed=0)
        except ValueError as exc:  # the network predicts no object on the training scenes
            print(f"no ScoreNet for {ckpt}: {exc}")
            net = None
        for stage, label in (("semantic", "semantic only"), ("clustering", "+ clustering"),
                             ("scorenet", "+ ScoreNet/NMS"), ("agnostic", "+ class-agnostic")):
            if stage == "scorenet" and net is None:
                continue
            r = run_variant(seg, cached, stage, net)
            r.update(model=str(ckpt), stage=label)
            rows.append(r)
            print(f"{Path(ckpt).parent.parent.name:<14} {label:<16} mIoU52 {r['miou52']:.4f}  mIoU53(rel) "
                  f"{r['miou53_released']:.4f}  mIoU52+bg {r['miou52_plus_background']:.4f}  AP {r['ap']:.4f}  AP50 {r['ap50']:.4f}  AP25 {r['ap25']:.4f}  "
                  f"({r['instance_seconds_per_scene'] * 1e3:.0f} ms/scene)", flush=True)
    out = Path(args.model[0]).parent.parent / "ablation.json"
    write_json_atomic(out, {"val_scenes": len(val), "train_scenes": len(train), "rows": rows})
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
