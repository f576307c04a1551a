"""The CPU recipe of docs/training.md in one command: generate -> train -> segment -> evaluate.

    python benchmarks/bench_train_recipe.py --out runs/recipe                 # ~2 h on 2 cores
    python benchmarks/bench_train_recipe.py --out /tmp/r --chunks 1 --scenes-per-chunk 4 --test-scenes 2 --epochs 1

Steps (each through the `tabletop` command line, single-threaded; a rerun skips finished scenes):
  1. `tabletop generate` of `--chunks` vanilla datasets of `--scenes-per-chunk` scenes (seeds 101, 102, ...)
     and one test dataset (seed 1000) at the small scan settings of the recipe
  2. train / val files of every chunk linked into OUT/data/{train,val}; the first `--test-scenes`
     test scenes into OUT/data/test
  3. `tabletop train --config training/configs/cpu_vanilla.yaml` (OUT/run: metrics.csv, curves.png)
  4. `tabletop segment` of the test scenes with the best checkpoint and `tabletop evaluate`
     (OUT/test_eval: evaluation.json, summary.txt, confusion_53.png, per_class_iou.png)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCAN = ["sensor.width=424", "sensor.height=240", "sensor.num_views=6", "physics.collision=convex"]


def tabletop(*args: str) -> None:
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "toolkit", *args]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT, env=env)


def link(files: list[Path], folder: Path, prefix: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for f in files:
        dst = folder / f"{prefix}{f.name}"
        if not dst.exists():
            dst.symlink_to(f.resolve())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--chunks", type=int, default=6)
    ap.add_argument("--scenes-per-chunk", type=int, default=50)
    ap.add_argument("--test-scenes", type=int, default=30)
    ap.add_argument("--epochs", type=int, default=14)
    ap.add_argument("--label-map", default=None, help="train with this label map instead of the recipe's")
    ap.add_argument("generate_overrides", nargs="*", help="extra `tabletop generate` settings, e.g. scene.room=true")
    a = ap.parse_args(argv)
    out = a.out.resolve()
    data = out / "data"
    for c in range(a.chunks):
        seed = 101 + c
        tabletop("generate", "--out", str(data / f"c{seed}"), "--preset", "vanilla", "--num-scenes",
                 str(a.scenes_per_chunk), "--seed", str(seed), "--quiet", *SCAN, *a.generate_overrides)
        for split in ("train", "val"):
            link(sorted((data / f"c{seed}" / "TO-vanilla" / split).glob("*.npz")), data / split, f"c{seed}_")
    tabletop("generate", "--out", str(data / "test_src"), "--preset", "vanilla", "--num-scenes",
             str(a.test_scenes), "--seed", "1000", "--quiet", *SCAN, *a.generate_overrides)
    tests = sorted((data / "test_src").glob("TO-vanilla/*/*.npz"), key=lambda p: int(p.stem.removeprefix("id")))
    link(tests[: a.test_scenes], data / "test", "")
    val = data / "val" if any((data / "val").glob("*.npz")) else data / "train"
    milestones = f"[{max(1, round(a.epochs * 0.8))},{max(1, round(a.epochs * 0.93))}]"
    run = out / "run"
    tabletop("train", "--config", "training/configs/cpu_vanilla.yaml", f"data.train=[{data / 'train'}]",
             f"data.val=[{val}]", f"train.epochs={a.epochs}", f"optim.milestones={milestones}", "--out", str(run),
             *([f"data.label_map={a.label_map}"] if a.label_map else []),
             *(["--resume"] if (run / "checkpoints" / "last.pt").is_file() else []))
    ckpt = run / "checkpoints" / ("best.pt" if (run / "checkpoints" / "best.pt").is_file() else "last.pt")
    tabletop("segment", "--model", str(ckpt), str(data / "test"), "--out", str(out / "test_pred"), "--device", "cpu")
    tabletop("evaluate", "--pred", str(out / "test_pred"), "--gt", str(data / "test"), "--out", str(out / "test_eval"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
