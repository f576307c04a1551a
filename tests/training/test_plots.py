"""Figures of training and evaluation: curves.png beside metrics.csv, per_class_iou.png beside the confusion matrix."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import write_scenes
from PIL import Image

from training.config import load_train_config
from training.metrics_log import ConfusionMatrix, read_metrics
from training.plots import curves_png, per_class_iou_png, png_data
from training.train import train

ROOT = Path(__file__).resolve().parents[2]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _valid_png(path: Path) -> tuple[int, int]:
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        im.load()
        assert im.format == "PNG"
        arr = np.asarray(im.convert("RGB"))
    assert arr.std() > 5  # something is drawn (not a blank canvas)
    return im.size


def test_train_writes_curves_png_whose_data_are_the_metrics_csv(tmp_path):
    scenes = write_scenes(tmp_path / "scenes", range(4))[0].parent
    cfg = load_train_config(ROOT / "training" / "configs" / "smoke.yaml", [
        f"data.train=[{scenes}]", f"data.val=[{scenes}]", "train.threads=1", "train.epochs=4", "train.val_every=2"])
    train(cfg, tmp_path / "run")
    png = tmp_path / "run" / "curves.png"
    w, h = _valid_png(png)
    assert w >= 800 and h >= 300
    rows = read_metrics(tmp_path / "run" / "metrics.csv")
    data = png_data(png)
    assert data["epoch"] == [1, 2, 3, 4]
    assert np.allclose(data["train_loss"], [r["train_loss"] for r in rows])
    assert np.allclose(data["train_seg"], [r["train_seg"] for r in rows])
    # smoke.yaml's map toscene52+background: 53 classes, and the names say so
    assert data["val_names"] == {"miou": "val_mIoU53", "macc": "val_mAcc53"} and data["val_classes"] == 53
    evaluated = [r for r in rows if not math.isnan(r["val_mIoU53"])]
    assert data["val_epoch"] == [int(r["epoch"]) for r in evaluated] == [2, 4]
    assert np.allclose(data["val_miou"], [r["val_mIoU53"] for r in evaluated])
    assert np.allclose(data["val_macc"], [r["val_mAcc53"] for r in evaluated])
    assert all(0 <= r["val_mAcc53"] <= 1 for r in evaluated)


def test_mean_accuracy_is_the_mean_recall_of_the_classes_with_ground_truth():
    cm = ConfusionMatrix(4)
    gt = torch.tensor([0, 0, 0, 1, 1, 2, -1])
    pred = torch.tensor([0, 1, 0, 1, 1, 0, 3])
    cm.update(pred, gt)
    # recalls: class 0 2/3, class 1 2/2, class 2 0/1; class 3 has no ground truth
    assert cm.mean_accuracy() == pytest.approx((2 / 3 + 1 + 0) / 3)
    assert math.isnan(ConfusionMatrix(3).mean_accuracy())


def test_figures_are_byte_deterministic_and_keep_their_data():
    rows = [{"epoch": 1, "train_loss": 2.0, "val_miou": float("nan")}, {"epoch": 2, "train_loss": 1.5,
             "val_miou": 0.3, "val_macc": 0.4}]
    assert curves_png(rows) == curves_png(rows)
    a = per_class_iou_png(["cup", "bowl", "pen"], [0.5, None, float("nan")])
    assert a == per_class_iou_png(["cup", "bowl", "pen"], [0.5, None, float("nan")])


def test_evaluate_writes_a_per_class_iou_chart_matching_evaluation_json(tmp_path):
    from conftest import scene_arrays

    from toolkit.io import write_npz_atomic
    from training.evaluation.predictions import write_prediction

    gt = tmp_path / "gt"
    pred = tmp_path / "pred"
    gt.mkdir()
    pred.mkdir()
    rng = np.random.default_rng(0)
    for s in range(2):
        a = scene_arrays(s)
        write_npz_atomic(gt / f"id{s}.npz", a)
        sem = a["semantic_label"].astype(np.int64).copy()
        wrong = rng.random(len(sem)) < 0.2 * (s + 1)
        sem[wrong & (sem == 57)] = 45  # some mug points called cans
        inst = a["instance_label"].astype(np.int64)
        write_prediction(pred / f"id{s}.npz", sem, inst, [0.9, 0.8, 0.7], [45, 57, 75])
    out = tmp_path / "report"
    r = subprocess.run([sys.executable, "-m", "toolkit", "evaluate", "--pred", str(pred), "--gt", str(gt),
                        "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    png = out / "per_class_iou.png"
    _valid_png(png)
    doc = json.loads((out / "evaluation.json").read_text())
    per_class = {n: v["iou"] for n, v in doc["semantic"]["52"]["per_class"].items() if v["iou"] is not None}
    data = png_data(png)
    assert sorted(data["class"]) == sorted(per_class) and len(per_class) == 3
    assert all(math.isclose(i, per_class[n]) for n, i in zip(data["class"], data["iou"], strict=True))
    assert data["iou"] == sorted(data["iou"], reverse=True)
    assert per_class["mug"] < 1.0 and per_class["file_box"] == 1.0
    assert doc["per_class_iou_png"] == "matplotlib"
