"""Read throughput and per-transform cost of the loaders on a 200k-point scene built here.

    python benchmarks/bench_loaders.py [--points 200000] [--repeats 5]

Prints, per format (TO-Scene stored/compressed .npz, Pointcept folder, PLY), the median read time,
MB/s (file bytes / time) and scenes/s; then the median cost in ms of each training transform and of
the default train/eval pipelines.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from loaders.convert import convert_scene, load_scene
from loaders.toscene import bboxes_from_labels, read_scene
from toolkit.io import write_npz_atomic
from toolkit.seeding import make_rng
from toolkit.taxonomy import tabletop_ids


def build_scene(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    xyz = rng.uniform([-0.8, -0.5, 0.0], [0.8, 0.5, 0.8], (n, 3))
    sem = np.full(n, 7, np.int32)
    inst = np.zeros(n, np.int32)
    ids = rng.choice(np.array(tabletop_ids()), 12, replace=False)
    per = n // 24
    for j, cls in enumerate(ids):
        sl = slice(j * per, (j + 1) * per)
        xyz[sl] = rng.uniform([-0.6, -0.4, 0.76], [0.6, 0.4, 0.78]) + rng.uniform(-0.06, 0.06, (per, 3))
        sem[sl], inst[sl] = cls, j + 1
    xyz = xyz.astype(np.float32)
    return {"xyz": xyz, "color": rng.integers(0, 256, (n, 3)).astype(np.uint8), "semantic_label": sem,
            "instance_label": inst, "bbox": bboxes_from_labels(xyz, sem, inst)}


def timed(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def size_of(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) if path.is_dir() else path.stat().st_size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    arrays = build_scene(args.points)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        stored = write_npz_atomic(tmp / "id0.npz", arrays)
        deflated = write_npz_atomic(tmp / "id1.npz", arrays, compress=True)
        pointcept = convert_scene(stored, tmp / "pc" / "id0", to="pointcept")
        ply = convert_scene(stored, tmp / "id0.ply", to="ply")
        try:
            from loaders.torch import load_sample
        except ImportError:
            load_sample = None
        cases = [
            ("toscene .npz (stored, validated)", stored, lambda: read_scene(stored)),
            ("toscene .npz (no bbox check)", stored, lambda: read_scene(stored, bbox_check="off")),
            ("toscene .npz (deflated)", deflated, lambda: read_scene(deflated)),
            ("pointcept folder (convert path)", pointcept, lambda: load_scene(pointcept)),
            ("ply (convert path)", ply, lambda: load_scene(ply)),
        ]
        if load_sample is not None:
            cases.append(("pointcept folder (mmap, torch dataset)", pointcept, lambda: load_sample(pointcept)))
        print(f"read throughput, {args.points} points, median of {args.repeats}:")
        for name, path, fn in cases:
            t = timed(fn, args.repeats)
            mb = size_of(path) / 1e6
            print(f"  {name:<40} {t * 1e3:8.1f} ms  {mb / t:8.1f} MB/s  {1 / t:7.1f} scenes/s  ({mb:.1f} MB)")
        if load_sample is None:
            return
        from loaders.torch import (
            ChromaticAugment,
            Crop,
            GridSample,
            RandomFlip,
            RandomJitter,
            RandomRotateZ,
            RandomScale,
            eval_transforms,
            train_transforms,
        )

        sample = load_sample(stored)
        sample["segment"] = sample.pop("segment_raw")
        transforms = [
            ("GridSample 4 mm (+inverse)", GridSample(0.004)), ("Crop 60k", Crop(60_000)),
            ("RandomRotateZ", RandomRotateZ()), ("RandomScale 0.9-1.1", RandomScale()), ("RandomFlip", RandomFlip()),
            ("RandomJitter", RandomJitter()), ("ChromaticAugment", ChromaticAugment(1, 1, 0.05, 1, 0.05)),
            ("train pipeline", train_transforms()), ("eval pipeline", eval_transforms()),
        ]
        print(f"per-transform cost on {args.points} points, median of {args.repeats}:")
        for name, t in transforms:
            rng = make_rng(0, "bench", name)
            print(f"  {name:<40} {timed(lambda t=t, rng=rng: t(sample, rng), args.repeats) * 1e3:8.2f} ms")


if __name__ == "__main__":
    main()
