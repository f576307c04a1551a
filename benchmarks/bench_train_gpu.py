"""The checks of benchmarks/gpu_check.sh, one per subcommand; each prints ONE line and exits 0 (pass) or 1.

    python benchmarks/bench_train_gpu.py cuda          CUDA visible to torch (exit 2 if not)
    python benchmarks/bench_train_gpu.py neighbours    knn / ball query / interpolation / model forward: CUDA vs CPU
    python benchmarks/bench_train_gpu.py amp DATA      a few AMP (bf16 and fp16) training steps on CUDA, finite, loss falls
    python benchmarks/bench_train_gpu.py scenes DIR    write the synthetic test scenes used by the train checks
    python benchmarks/bench_train_gpu.py fusion A B    two generated datasets (fusion CPU:0 / CUDA:0) hold the same cloud

Nothing is installed or downloaded; the data are written by the checks themselves.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _line(name: str, ok: bool, seconds: float, detail: str) -> int:
    print(f"{name:<11} {'PASS' if ok else 'FAIL'} {seconds:7.2f}s  {detail}", flush=True)
    return 0 if ok else 1


def check_cuda() -> int:
    t = time.perf_counter()
    import torch

    if not torch.cuda.is_available():
        print(f"gpu_check: no CUDA device visible to torch {torch.__version__} (torch.cuda.is_available() is False); "
              f"nothing checked", flush=True)
        return 2
    name = torch.cuda.get_device_name(0)
    return _line("cuda", True, time.perf_counter() - t, f"{name}, torch {torch.__version__}, CUDA {torch.version.cuda}")


def check_neighbours() -> int:
    import torch

    from training.config import load_train_config, with_num_classes
    from training.models import build_model
    from training.ops import interpolation_weights, knn
    from training.ops.knn import ball_query

    t0 = time.perf_counter()
    g = torch.Generator().manual_seed(0)
    sizes = [30_000, 20_000]
    p = torch.rand(sum(sizes), 3, generator=g) * torch.tensor([1.2, 0.8, 0.3])
    o = torch.tensor(np.cumsum(sizes), dtype=torch.int64)
    q = p[::4].contiguous()
    qo = torch.tensor(np.cumsum([(s + 3) // 4 for s in sizes]), dtype=torch.int64)
    problems = []
    ic, dc = knn(q, qo, p, o, 16, backend="cpu")
    ig, dg = knn(q.cuda(), qo.cuda(), p.cuda(), o.cuda(), 16, backend="torch")
    torch.cuda.synchronize()
    if not torch.allclose(dc, dg.cpu(), atol=1e-5):
        problems.append(f"knn distances differ by {float((dc - dg.cpu()).abs().max()):.2e}")
    same = float((ic == ig.cpu()).float().mean())
    if same < 0.999:  # ties may swap two equidistant neighbours
        problems.append(f"knn indices agree on {same:.4f} only")
    _, bdc, vc = ball_query(q, qo, p, o, 0.03, 8, backend="cpu")
    _, bdg, vg = ball_query(q.cuda(), qo.cuda(), p.cuda(), o.cuda(), 0.03, 8, backend="torch")
    near_edge = (bdc - 0.03).abs() < 1e-5  # a point on the sphere may fall either side in float32
    if not torch.equal(vc[~near_edge], vg.cpu()[~near_edge]):
        problems.append("ball query masks differ")
    wc = interpolation_weights(q, qo, p, o, 3, backend="cpu")[1]
    wg = interpolation_weights(q.cuda(), qo.cuda(), p.cuda(), o.cuda(), 3, backend="torch")[1]
    if not torch.allclose(wc, wg.cpu(), atol=1e-4):
        problems.append(f"interpolation weights differ by {float((wc - wg.cpu()).abs().max()):.2e}")
    cfg = with_num_classes(load_train_config(ROOT / "training" / "configs" / "cpu_vanilla.yaml"), 53)
    torch.manual_seed(0)
    model = build_model(cfg.model).eval()
    batch = {"coord": p[:8000], "color": torch.rand(8000, 3, generator=g), "offset": torch.tensor([8000])}
    with torch.no_grad():
        out_c = model(batch)["seg_logits"]
        model_g = model.cuda()
        out_g = model_g({k: v.cuda() for k, v in batch.items()})["seg_logits"].cpu()
    diff = float((out_c - out_g).abs().max())
    agree = float((out_c.argmax(1) == out_g.argmax(1)).float().mean())
    if diff > 1e-3 * max(1.0, float(out_c.abs().max())) or agree < 0.999:
        problems.append(f"model logits differ by {diff:.2e} (argmax agrees on {agree:.4f})")
    detail = "; ".join(problems) or (f"knn/ball/interp of 50k points and the cpu_vanilla model forward match "
                                     f"(logit diff {diff:.1e})")
    return _line("neighbours", not problems, time.perf_counter() - t0, detail)


def write_check_scenes(folder: str) -> int:
    sys.path.insert(0, str(ROOT / "tests" / "training"))
    from conftest import write_scenes

    write_scenes(Path(folder), range(4), points=6000)
    return 0


def check_amp(data: str) -> int:
    import torch

    from training.config import load_train_config
    from training.train import train

    t0 = time.perf_counter()
    problems, details = [], []
    for amp_dtype in ("bfloat16", "float16"):
        cfg = load_train_config(ROOT / "training" / "configs" / "smoke.yaml", [
            f"data.train=[{data}]", f"data.val=[{data}]", "train.device=cuda", "train.amp=true",
            f"train.amp_dtype={amp_dtype}", "train.epochs=4", "train.val_every=4", "train.log_every=0",
            "optim.lr_step_every=100"])
        out = Path(data).parent / f"amp_{amp_dtype}"
        res = train(cfg, out)
        losses = res.step_losses
        finite = all(np.isfinite(losses))
        falls = np.mean(losses[-2:]) < np.mean(losses[:2])
        if not (finite and falls):
            problems.append(f"{amp_dtype}: losses {[round(float(v), 3) for v in losses]}")
        details.append(f"{amp_dtype} loss {losses[0]:.3f} -> {losses[-1]:.3f}")
    torch.cuda.synchronize()
    return _line("amp", not problems, time.perf_counter() - t0, "; ".join(problems or details) + f" ({len(losses)} steps each)")


def check_fusion(a: str, b: str) -> int:
    from scipy.spatial import cKDTree

    t0 = time.perf_counter()
    fa = sorted(Path(a).glob("TO-*/*/*.npz"))
    fb = sorted(Path(b).glob("TO-*/*/*.npz"))
    if not fa or [f.name for f in fa] != [f.name for f in fb]:
        return _line("fusion", False, time.perf_counter() - t0, f"scene files differ: {len(fa)} vs {len(fb)}")
    problems, details = [], []
    for x, y in zip(fa, fb, strict=True):
        pa, pb = np.load(x)["xyz"], np.load(y)["xyz"]
        la, lb = np.load(x)["semantic_label"], np.load(y)["semantic_label"]
        d_ab = cKDTree(pb).query(pa)[0]
        d_ba = cKDTree(pa).query(pb)[0]
        rel = abs(len(pa) - len(pb)) / max(len(pa), 1)
        med, p99 = float(np.median(np.r_[d_ab, d_ba])), float(np.percentile(np.r_[d_ab, d_ba], 99))
        nn = cKDTree(pb).query(pa)[1]
        lab = float((la == lb[nn]).mean())
        details.append(f"{x.stem}: {len(pa)} vs {len(pb)} pts, median {1000 * med:.2f} mm, p99 {1000 * p99:.2f} mm, "
                       f"labels {100 * lab:.1f} %")
        if rel > 0.02 or med > 0.001 or p99 > 0.008 or lab < 0.98:
            problems.append(details[-1])
    return _line("fusion", not problems, time.perf_counter() - t0, "; ".join(problems or details))


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    cmd, args = argv[0], argv[1:]
    if cmd == "cuda":
        return check_cuda()
    if cmd == "neighbours":
        return check_neighbours()
    if cmd == "scenes":
        return write_check_scenes(args[0])
    if cmd == "amp":
        return check_amp(args[0])
    if cmd == "fusion":
        return check_fusion(args[0], args[1])
    print(f"bench_train_gpu: unknown check {cmd!r}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
