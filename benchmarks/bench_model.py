"""Forward latency and train-step time of the default Point Transformer + MNFS model.

    python benchmarks/bench_model.py [--points 20000 60000] [--threads 2] [--repeats 3] [--device auto|cpu|cuda]

The input is a synthetic tabletop built here like a training sample: a table top, a floor patch and
a dozen boxes / cylinders sampled densely, grid-sampled at 4 mm and cropped to the N points nearest
a point of the table (loaders' GridSample + Crop). For each device, N and MNFS on/off it prints the
median and the minimum over `repeats` of: inference (eval mode, no grad, one sample of N points), and one training
step (forward, losses, backward, SGD step; batch of one sample), plus the point counts per stage.
The CPU rows use `--threads` torch threads (the target machine has 2 cores).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import torch

from loaders.torch import GridSample, collate_points, to_tensors
from toolkit.seeding import make_rng
from training.config import LossConfig, ModelConfig
from training.losses import combine, loss_sums
from training.models import build_model
from training.ops import grid_pool


def tabletop_cloud(n_points: int, seed: int = 0) -> dict:
    """A labelled synthetic tabletop sample of `n_points` points at 4 mm spacing (tensors)."""
    rng = make_rng(seed, "bench-cloud")
    parts, sem, inst = [], [], []
    area = 1.6 * 1.0
    n_table = int(area / 0.002**2)
    table = np.column_stack([rng.uniform(-0.8, 0.8, n_table), rng.uniform(-0.5, 0.5, n_table),
                             0.75 + rng.normal(0, 0.0005, n_table)])
    parts.append(table)
    sem.append(np.full(n_table, 7))
    inst.append(np.zeros(n_table))
    floor = np.column_stack([rng.uniform(-1.2, 1.2, n_table), rng.uniform(-0.9, 0.9, n_table), np.zeros(n_table)])
    parts.append(floor)
    sem.append(np.full(n_table, 2))
    inst.append(np.zeros(n_table))
    for j in range(12):
        c = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.35, 0.35), 0.75])
        size = rng.uniform(0.03, 0.15, 3)
        m = int(2 * (size[0] * size[1] + size[0] * size[2] + size[1] * size[2]) / 0.002**2)
        u = rng.uniform(-0.5, 0.5, (m, 3))
        ax = rng.integers(0, 3, m)
        u[np.arange(m), ax] = np.where(rng.random(m) < 0.5, -0.5, 0.5)
        parts.append(c + u * size + np.array([0, 0, size[2] / 2]))
        sem.append(np.full(m, 41 + j))
        inst.append(np.full(m, j + 1))
    xyz = np.concatenate(parts).astype(np.float32)
    data = {"coord": xyz, "color": rng.uniform(0, 255, (len(xyz), 3)).astype(np.float32),
            "segment": np.concatenate(sem).astype(np.int64) % 53, "instance": np.concatenate(inst).astype(np.int64)}
    data = GridSample(0.004, return_inverse=False)(data, rng)
    data.pop("grid_coord")
    # the n points nearest the table centre: a tabletop region like a training crop (loaders' Crop)
    d2 = ((data["coord"] - np.array([0.0, 0.0, 0.75], np.float32)) ** 2).sum(axis=1)
    keep = np.sort(np.argsort(d2)[:n_points])
    return to_tensors({k: v[keep] for k, v in data.items()})


def level_sizes(batch: dict, cfg: ModelConfig) -> list[int]:
    p, o = batch["coord"], batch["offset"]
    sizes = [len(p)]
    for g in cfg.grid_sizes:
        pool = grid_pool(p, o, g)
        p, o = pool.coord, pool.offset
        sizes.append(len(p))
    return sizes


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def timed(fn, device: torch.device, repeats: int) -> tuple[float, float]:
    """(median, min) seconds over `repeats` calls after one warm-up call."""
    fn()  # warm-up (allocator, kernels)
    times = []
    for _ in range(repeats):
        _sync(device)
        t0 = time.perf_counter()
        fn()
        _sync(device)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def bench(device: torch.device, n: int, mnfs: bool, repeats: int) -> dict:
    cfg = ModelConfig(num_classes=53, mnfs=mnfs)
    torch.manual_seed(0)
    model = build_model(cfg).to(device)
    sample = tabletop_cloud(n)
    batch = {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in collate_points([sample]).items()}
    opt = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9, weight_decay=1e-4)

    def infer():
        model.eval()
        with torch.no_grad():
            model(batch)

    def step():
        model.train()
        out = model(batch)
        loss = combine(loss_sums(out, batch, LossConfig()), LossConfig()).total
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    return {"device": device.type, "points": len(sample["coord"]), "mnfs": mnfs,
            "infer_s": timed(infer, device, repeats), "train_step_s": timed(step, device, repeats),
            "levels": level_sizes(batch, cfg),
            "params_m": sum(p.numel() for p in model.parameters()) / 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, nargs="+", default=[20_000, 60_000])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto")
    ap.add_argument("--no-mnfs-rows", action="store_true", help="only the MNFS model")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    devices = []
    if args.device in ("auto", "cpu"):
        devices.append(torch.device("cpu"))
    if args.device in ("auto", "cuda") and torch.cuda.is_available():
        devices.append(torch.device("cuda"))
    elif args.device == "cuda":
        raise SystemExit("CUDA is not available")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"torch {torch.__version__}, CPU threads {torch.get_num_threads()}, cores {os.cpu_count()}, "
          f"load average {load:.2f}" + (f", GPU {torch.cuda.get_device_name()}" if torch.cuda.is_available() else ""))
    print("seconds as median / min over the repeats (the min is the best estimate on a shared machine)")
    print(f"{'device':6} {'points':>7} {'mnfs':>5} {'infer s':>13} {'train step s':>13} {'params M':>9}  points per stage")
    for device in devices:
        for n in args.points:
            for mnfs in ((True,) if args.no_mnfs_rows else (True, False)):
                r = bench(device, n, mnfs, args.repeats)
                inf, stp = r["infer_s"], r["train_step_s"]
                print(f"{r['device']:6} {r['points']:7d} {str(r['mnfs']):>5} {inf[0]:6.3f}/{inf[1]:6.3f} "
                      f"{stp[0]:6.3f}/{stp[1]:6.3f} {r['params_m']:9.2f}  {r['levels']}", flush=True)


if __name__ == "__main__":
    main()
