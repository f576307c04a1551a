"""Instance stage costs on a 60k-point crowd scene: clustering (boundary, dual), ScoreNet scoring, NMS.

    python benchmarks/bench_instances.py [--scene FILE.npz] [--points 60000] [--sigma 0.01]
                                         [--repeats 5] [--threads 1]

Without --scene, one TO-Crowd-like scene is generated first (seeded, small images; a few seconds).
The scene (a TSDF cloud, points about 4 mm apart) is cropped to the `--points` points nearest its
centre, the size of a network input. Offsets are the ground-truth ones plus Gaussian noise of
`--sigma` metres per axis (a stand-in for predicted offsets); semantics are the ground truth.
Prints the median wall time and process CPU time of each stage over `--repeats` runs, the proposal
counts and the AP50 reached, then the same for a worst case in which all points are object points.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from loaders.label_maps import builtin_map
from toolkit.seeding import make_rng
from training.evaluation import csr_from_instance_labels, evaluate_instances, match_scene
from training.instances import (
    ClusterConfig,
    InstanceConfig,
    ScoreNet,
    assign_points,
    mask_nms,
    object_classes_of,
    offset_targets,
)
from training.instances.pipeline import proposals_for_objects

LABEL_MAP = builtin_map("toscene52", background="class")


def generated_scene(folder: Path) -> Path:
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    cfg = resolve_generate_config(
        "crowd",
        None,
        (
            "sensor.width=424",
            "sensor.height=240",
            "sensor.num_views=6",
            "physics.collision=convex",
            "split.val_every=0",
            "output.write_gt_meshes=false",
        ),
    )
    generate_dataset(folder, 1, seed=3, cfg=cfg, preset="crowd", progress=False)
    return folder / "TO-crowd" / "train" / "id0.npz"


def crop(path: Path, points: int) -> dict[str, np.ndarray]:
    d = np.load(path)
    xyz = d["xyz"].astype(np.float64)
    d2 = ((xyz - xyz.mean(axis=0)) ** 2).sum(axis=1)
    sel = np.sort(np.argsort(d2, kind="stable")[:points])
    return {
        "xyz": xyz[sel],
        "sem": d["semantic_label"][sel].astype(np.int64),
        "inst": d["instance_label"][sel].astype(np.int64),
    }


def timed(fn, repeats: int):
    """(median wall seconds, median CPU seconds of this process, last result)."""
    out = fn()  # warm-up
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), out


def run(xyz, seg, offset, sem_raw, inst, repeats: int, feat_dim: int = 32, with_ap: bool = True) -> None:
    objects = object_classes_of(LABEL_MAP)
    n_obj = int(objects[seg].sum())
    print(f"  {len(xyz)} points, {n_obj} object points, {len(np.unique(inst[inst > 0]))} instances")
    feat = torch.from_numpy(make_rng(0, "feat").normal(size=(len(xyz), feat_dim)).astype(np.float32))
    coord = torch.from_numpy(xyz.astype(np.float32))
    net = ScoreNet(feat_dim, seed=0).eval()
    for method in ("boundary", "dual"):
        cfg = InstanceConfig(clustering=ClusterConfig(method=method))
        t_c, c_c, props = timed(
            lambda cfg=cfg: proposals_for_objects(xyz, seg, offset, objects, cfg.clustering), repeats
        )

        def score(props=props):
            with torch.no_grad():
                return net(feat, coord, props).numpy()

        t_s, c_s, scores = timed(score, repeats)
        scored = props.with_scores(scores)
        t_n, c_n, res = timed(
            lambda scored=scored, cfg=cfg: assign_points(
                scored, mask_nms(scored, cfg.nms_iou, cfg.score_threshold, cfg.min_points), cfg.min_points
            ),
            repeats,
        )
        line = (
            f"  {method:<8} clustering {1e3 * t_c:6.1f} ms (cpu {1e3 * c_c:6.1f}, "
            f"{len(props):2d} proposals)  "
            f"ScoreNet {1e3 * t_s:6.1f} ms (cpu {1e3 * c_s:6.1f})  NMS+assign {1e3 * t_n:5.1f} ms  "
            f"total {1e3 * (t_c + t_s + t_n):6.1f} ms"
        )
        if with_ap:  # boundary: all scores 1 (no ranking needed); dual: the untrained ScoreNet's scores
            ranked = props if method == "boundary" else scored
            res = assign_points(
                ranked, mask_nms(ranked, cfg.nms_iou, cfg.score_threshold, cfg.min_points), cfg.min_points
            )
            idx, off = csr_from_instance_labels(res.instance, len(res))
            line += "   AP50 {:.3f}".format(
                evaluate_instances(
                    [match_scene(sem_raw, inst, idx, off, LABEL_MAP.decode(res.classes), res.scores)]
                ).ap50
            )
        print(line)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", type=Path, default=None, help="a TO-Scene .npz (default: generate one)")
    ap.add_argument("--points", type=int, default=60_000)
    ap.add_argument("--sigma", type=float, default=0.01, help="offset noise, metres per axis")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1, help="torch threads for the ScoreNet")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.scene if args.scene is not None else generated_scene(Path(tmp))
        s = crop(path, args.points)
    offset, _ = offset_targets(s["xyz"], s["inst"])
    offset = offset + make_rng(0, "noise").normal(0.0, args.sigma, offset.shape)
    seg = LABEL_MAP.encode(s["sem"])
    seg[seg < 0] = 52
    print(
        f"scene {path.name if args.scene else '(generated crowd scene)'}, offsets = ground truth + "
        f"N(0, {args.sigma} m); median of {args.repeats}, CPU, {args.threads} torch thread(s)"
    )
    run(s["xyz"], seg, offset, s["sem"], s["inst"], args.repeats)

    print("worst case: every point an object point (60k points in 40 instances, one class)")
    rng = make_rng(0, "worst")
    centres = rng.uniform([-0.5, -0.3, 0.75], [0.5, 0.3, 0.9], (40, 3))
    inst = rng.integers(0, 40, args.points) + 1
    xyz = centres[inst - 1] + rng.normal(0, 0.03, (args.points, 3))
    off = centres[inst - 1] - xyz + rng.normal(0, args.sigma, (args.points, 3))
    sem_raw = np.full(args.points, 57)
    run(xyz, LABEL_MAP.encode(sem_raw), off, sem_raw, inst, args.repeats, with_ap=False)


if __name__ == "__main__":
    main()
