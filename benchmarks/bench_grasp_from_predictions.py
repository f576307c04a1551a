"""Grasp success from predicted instances against ground-truth instances, same gripper, same scenes.

    python benchmarks/bench_grasp_from_predictions.py --dataset DIR --model default [--scenes 50]
        [--out runs/grasp_pred] [--gripper-opt KEY=VALUE ...] [--segment-args "--method dual"]

Steps, each through the `tabletop` command line (single-threaded):
  1. `tabletop segment --model MODEL` of the dataset's scenes (the first --scenes by scene id; kept in
     OUT/pred, so a rerun into the same OUT with another gripper reuses them)
  2. `tabletop grasp validate --dataset DIR` with ground-truth instances, then with `--instances` the
     predicted ones (the best planned grasp per graspable object, MuJoCo trial)
  3. prints both success rates and their ratio (issue 17's target: predicted >= 0.70 x ground truth)

A predicted instance is matched to the ground-truth object it overlaps most (`tabletop grasp validate`
does that); an object no predicted instance covers counts as a failure of the predicted run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def tabletop(*args: str) -> None:
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "toolkit", *args]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT, env=env)


def success_rate(report: Path) -> tuple[float, int]:
    """(share of objects lifted, objects) of a `tabletop grasp validate --dataset` report."""
    data = json.loads(report.read_text())
    return float(data["lifted"]), len(data["objects"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True, type=Path)
    ap.add_argument("--model", default="default")
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--out", type=Path, default=Path("runs/grasp_pred"))
    ap.add_argument("--gripper-opt", nargs="*", default=[])
    ap.add_argument("--segment-args", default="", help="extra `tabletop segment` options, e.g. '--method dual --class-agnostic'")
    a = ap.parse_args(argv)
    out = a.out.resolve()
    # the steps run in the repository root: paths given relative to the caller's folder are made absolute
    dataset = a.dataset.resolve()
    model = str(Path(a.model).resolve()) if Path(a.model).exists() else a.model
    clouds = sorted(dataset.glob("TO-*/*/id*.npz"), key=lambda p: int(p.stem.removeprefix("id")))[: a.scenes]
    inputs = out / "inputs"
    inputs.mkdir(parents=True, exist_ok=True)
    for c in clouds:
        link = inputs / c.name
        if not link.exists():
            link.symlink_to(c)
    grip = ["--gripper-opt", *a.gripper_opt] if a.gripper_opt else []
    if not (out / "pred" / "segment.json").is_file():  # a rerun (another gripper) reuses the predictions
        tabletop("segment", "--model", model, str(inputs), "--out", str(out / "pred"), "--device", "cpu",
                 *a.segment_args.split())
    tabletop("grasp", "validate", "--dataset", str(dataset), "--scenes", str(a.scenes), *grip,
             "--out", str(out / "gt.json"))
    tabletop("grasp", "validate", "--dataset", str(dataset), "--scenes", str(a.scenes), *grip,
             "--instances", str(out / "pred"), "--out", str(out / "pred.json"))
    gt, gt_n = success_rate(out / "gt.json")
    pr, pr_n = success_rate(out / "pred.json")
    print(f"grasp success, {len(clouds)} scenes: ground-truth instances {gt:.3f} of {gt_n} objects, "
          f"predicted ({a.model}) {pr:.3f} of {pr_n}; ratio {pr / gt if gt else float('nan'):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
