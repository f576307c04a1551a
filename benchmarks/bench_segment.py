"""End-to-end `segment` latency per scene of 60k points: network, clustering, scoring (+ NMS).

    python benchmarks/bench_segment.py [--scene FILE.npz] [--points 60000] [--threads 2] [--repeats 3] [--device cpu|cuda]

The network is the default configuration (training/config.py ModelConfig: five stages, MNFS on,
53 outputs) with its initial weights; timing does not depend on the weights, but an untrained network's
clusters do, so the instance stage runs on the scene's ground-truth semantics and offsets plus 1 cm
noise (what a trained network gives). Without --scene a crowd scene is generated (small images).
The paper reports about 317 ms per scene for the whole stack on a Jetson AGX Xavier.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from loaders.torch import GridSample, collate_points, to_tensors
from loaders.torch.transforms import Crop
from loaders.toscene import read_scene
from training.config import ModelConfig
from training.instances import InstanceConfig
from training.instances.nms import assign_points, mask_nms
from training.instances.pipeline import mean_confidence, proposals_for_objects
from training.instances.scorenet import ScoreNet
from training.instances.targets import offset_targets
from training.models import build_model


def _scene(path: str | None) -> Path:
    if path:
        return Path(path)
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    tmp = Path(tempfile.mkdtemp())
    cfg = resolve_generate_config("crowd", None, ("sensor.width=424", "sensor.height=240", "physics.collision=convex"))
    generate_dataset(tmp, 1, seed=2, cfg=cfg, preset="crowd", progress=False)
    return next(tmp.glob("TO-crowd/*/id0.npz"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene")
    ap.add_argument("--points", type=int, default=60_000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--device", default="cpu")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    s = read_scene(_scene(args.scene), bbox_check="off")
    data = {"coord": s.xyz.astype(np.float32), "color": s.color.astype(np.float32),
            "instance": s.instance.astype(np.int64), "segment": s.semantic.astype(np.int64)}
    rng = np.random.default_rng(0)
    data = GridSample(0.004, return_inverse=False, random_point=False)(data, None)
    data = Crop(args.points, mode="center")(data, rng) if len(data["coord"]) > args.points else data
    n = len(data["coord"])
    model = build_model(dataclasses.replace(ModelConfig(), num_classes=53)).to(device).eval()
    batch = collate_points([to_tensors({"coord": data["coord"], "color": data["color"]})])
    batch = {k: v.to(device) for k, v in batch.items()}
    cfg = InstanceConfig()
    coord = data["coord"].astype(np.float64)
    semantic = np.where(data["instance"] > 0, 1, 0)  # object / background, as training indices
    objects = np.array([False, True])
    offset = offset_targets(coord, data["instance"])[0] + rng.normal(0, 0.01, (n, 3))
    times: dict[str, list[float]] = {"network": [], "clustering": [], "scoring": [], "nms": []}
    with torch.no_grad():
        for _ in range(args.repeats + 1):
            t0 = time.perf_counter()
            out = model(batch)
            if device.type == "cuda":
                torch.cuda.synchronize()
            t1 = time.perf_counter()
            props = proposals_for_objects(coord, semantic, offset, objects, cfg.clustering)
            t2 = time.perf_counter()
            feat = out["feat"].float().cpu()
            scorer = ScoreNet(feat.shape[1], seed=0)
            scores = scorer(feat, torch.as_tensor(coord, dtype=torch.float32), props).numpy()
            t3 = time.perf_counter()
            props = props.with_scores(scores if len(scores) else mean_confidence(props, np.ones(n)))
            assign_points(props, mask_nms(props, cfg.nms_iou, cfg.score_threshold, cfg.min_points), cfg.min_points)
            t4 = time.perf_counter()
            for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                times[key].append(dt)
    med = {k: statistics.median(v[1:]) * 1e3 for k, v in times.items()}  # first run is warm-up
    print(f"{device.type} ({args.threads} threads), {n:,} points, {len(props)} proposals:")
    for k, v in med.items():
        print(f"  {k:<11} {v:8.1f} ms")
    print(f"  {'total':<11} {sum(med.values()):8.1f} ms   (paper: ~317 ms on a Jetson AGX Xavier)")


if __name__ == "__main__":
    main()
