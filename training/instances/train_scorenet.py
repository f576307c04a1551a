"""The ScoreNet stage: train a proposal scorer on a trained network's features, then save it for `segment`.

For every training scene the (frozen) network runs once; its predicted semantics and offsets are clustered
into proposals (both clustering methods, so the scorer sees the over- and under-segmentations NMS must choose
between), and the per-voxel features, coordinates, proposals and ground-truth instances are kept. The ScoreNet
is then trained on them with `scorenet_loss` (PointGroup's soft IoU target), scenes drawn by a seeded generator.

    python -m training.instances.train_scorenet --model CKPT --out scorenet.pt SCENE.npz ... [--steps 600]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from loaders.torch.collate import collate_points
from loaders.torch.dataset import to_tensors
from loaders.torch.transforms import GridSample
from loaders.toscene import read_scene
from training.instances.pipeline import object_classes_of, proposals_for_objects
from training.instances.proposals import Proposals
from training.instances.scorenet import ScoreNet, save_scorenet, scorenet_loss


@dataclass(frozen=True, eq=False)
class ScoreSample:
    """One scene's inputs to ScoreNet training: feat (V, D) float32, coord (V, 3), proposals, gt (V,) instances."""

    feat: torch.Tensor
    coord: torch.Tensor
    proposals: Proposals
    gt_instance: np.ndarray


@torch.no_grad()
def collect_samples(segmenter, files, methods: tuple[str, ...] = ("boundary", "dual")) -> list[ScoreSample]:
    """Run the segmenter's network on each labelled scene file and cluster its predictions into proposals."""
    samples = []
    objects = object_classes_of(segmenter.label_map)
    for path in files:
        scene = read_scene(path, bbox_check="off")
        vox = GridSample(segmenter.voxel_size, return_inverse=False, random_point=False)(
            {"coord": scene.xyz.astype(np.float32), "color": scene.color.astype(np.float32),
             "instance": scene.instance.astype(np.int64)}, None)
        batch = collate_points([to_tensors({"coord": vox["coord"], "color": vox["color"]})])
        dtype = next(segmenter.model.parameters()).dtype
        batch = {k: v.to(segmenter.device, dtype=dtype if v.is_floating_point() else None) for k, v in batch.items()}
        out = segmenter.model(batch)
        semantic = out["seg_logits"].argmax(dim=1).cpu().numpy()
        offset = out["offset"].float().cpu().numpy()
        coord = vox["coord"].astype(np.float64)
        props = [proposals_for_objects(coord, semantic, offset, objects,
                                       dataclasses.replace(segmenter.instances.clustering, method=m)) for m in methods]
        proposals = props[0] if len(props) == 1 else Proposals.concat(props)
        samples.append(ScoreSample(out["feat"].float().cpu(), torch.as_tensor(coord, dtype=torch.float32),
                                   proposals, np.asarray(vox["instance"], np.int64)))
    return samples


def train_scorenet(samples: list[ScoreSample], steps: int = 600, lr: float = 1e-3, seed: int = 0) -> tuple[ScoreNet, list[float]]:
    """A ScoreNet trained on the samples (Adam); returns it and the loss per step."""
    feat_dim = samples[0].feat.shape[1]
    net = ScoreNet(feat_dim, seed=seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    rng = np.random.default_rng(seed)
    usable = [s for s in samples if len(s.proposals)]
    if not usable:
        raise ValueError("no scene gave any proposal: is the network predicting object classes at all?")
    losses = []
    for _ in range(steps):
        s = usable[int(rng.integers(len(usable)))]
        loss = scorenet_loss(net, s.feat, s.coord, s.proposals, s.gt_instance, rng).loss
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return net.eval(), losses


def main(argv: list[str] | None = None) -> int:
    from training.inference.segment import Segmenter

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="+", help="labelled TO-Scene .npz files (training scenes)")
    ap.add_argument("--model", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    seg = Segmenter.from_checkpoint(args.model, device="cpu", instances=None)
    samples = collect_samples(seg, [Path(p) for p in args.scenes])
    net, losses = train_scorenet(samples, args.steps, seed=args.seed)
    save_scorenet(args.out, net)
    k = max(1, len(losses) // 10)
    print(f"ScoreNet: {len(samples)} scenes, {sum(len(s.proposals) for s in samples)} proposals; "
          f"loss {np.mean(losses[:k]):.3f} -> {np.mean(losses[-k:]):.3f}; wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
