"""Validation metrics (confusion matrix, mIoU, mAcc) and the per-epoch log (metrics.csv, curves.png, TensorBoard).

mIoU here is the mean IoU over the classes of the label map that occur in the ground truth or the
predictions of the evaluated points (union > 0); points labelled -1 are skipped. The full
evaluation (instances, per-class tables) lives in training/evaluation.

Validation metric names carry their class set, the number of classes of the run's label map:
`val_mIoU52`, `val_mAcc52`, `val_OA52` with `toscene52` (the 52 tabletop object classes; background
points are ignored), `val_mIoU53` ... with `toscene52+background` / `toscene53` (the 52 plus one
background class), `val_mIoU2` with a two-class objects map. They are the column names of
`metrics.csv`, the TensorBoard tags and the labels of `curves.png`. Files written before the names
carried the class set have `val_miou`, `val_acc`, `val_macc` (class set not recorded); `read_metrics`
and the plots read both, and a resumed run renames the old columns (same model, same class count).
"""

from __future__ import annotations

import csv
import io
import math
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import torch

from toolkit.conventions import IGNORE_LABEL
from toolkit.io import write_bytes_atomic, write_text_atomic


class ConfusionMatrix:
    """(C, C) int64 counts, rows = ground truth, columns = prediction."""

    def __init__(self, num_classes: int) -> None:
        self.num_classes = int(num_classes)
        self.matrix = torch.zeros((num_classes, num_classes), dtype=torch.int64)

    def update(self, pred: torch.Tensor, target: torch.Tensor) -> None:
        """Add points: `pred`, `target` (N,) int class indices; target -1 (ignore) is skipped."""
        pred, target = pred.reshape(-1).to("cpu", torch.int64), target.reshape(-1).to("cpu", torch.int64)
        keep = (target != IGNORE_LABEL) & (target >= 0) & (target < self.num_classes)
        flat = target[keep] * self.num_classes + pred[keep].clamp(0, self.num_classes - 1)
        self.matrix += torch.bincount(flat, minlength=self.num_classes**2).view(self.num_classes, self.num_classes)

    def iou(self) -> np.ndarray:
        """(C,) float64 IoU per class; NaN where the class is in neither ground truth nor prediction."""
        m = self.matrix.to(torch.float64).numpy()
        tp = np.diag(m)
        union = m.sum(0) + m.sum(1) - tp
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(union > 0, tp / union, np.nan)

    def miou(self) -> float:
        iou = self.iou()
        return float(np.nanmean(iou)) if np.isfinite(iou).any() else float("nan")

    def mean_accuracy(self) -> float:
        """Mean over classes with ground truth of TP / (TP + FN) (NaN if no class has ground truth)."""
        m = self.matrix.to(torch.float64).numpy()
        gt = m.sum(1)
        if not (gt > 0).any():
            return float("nan")
        return float(np.mean(np.diag(m)[gt > 0] / gt[gt > 0]))

    def accuracy(self) -> float:
        m = self.matrix
        total = int(m.sum())
        return float(torch.diag(m).sum()) / total if total else float("nan")


def miou_of(pred: torch.Tensor, target: torch.Tensor, num_classes: int) -> float:
    cm = ConfusionMatrix(num_classes)
    cm.update(pred, target)
    return cm.miou()


#: the validation metrics: kind -> short name in the column (mIoU, mAcc, overall accuracy).
VAL_KINDS = {"miou": "mIoU", "macc": "mAcc", "acc": "OA"}
#: the column names files had before the names carried the class set.
LEGACY_VAL_COLUMNS = {"miou": "val_miou", "macc": "val_macc", "acc": "val_acc"}
_VAL_RE = re.compile(r"^val_(mIoU|mAcc|OA)(\d+)$")


def val_metric_names(num_classes: int) -> dict[str, str]:
    """{"miou": "val_mIoU<C>", "macc": "val_mAcc<C>", "acc": "val_OA<C>"} for a label map of C classes."""
    if int(num_classes) < 1:
        raise ValueError(f"num_classes must be >= 1, got {num_classes}")
    return {k: f"val_{v}{int(num_classes)}" for k, v in VAL_KINDS.items()}


def metric_columns(num_classes: int) -> tuple[str, ...]:
    """The metrics.csv columns of a run with `num_classes` classes."""
    v = val_metric_names(num_classes)
    return ("epoch", "step", "lr", "seconds", "train_loss", "train_seg", "train_offset", "train_direction",
            v["miou"], v["acc"], "val_seconds", v["macc"], "source_shares")


def val_columns(columns) -> tuple[dict[str, str], int | None]:
    """({kind: column} of the validation metrics among `columns` (a header or a row's keys), the class
    count they name or None for a legacy file whose names do not say it)."""
    found: dict[str, str] = {}
    count = None
    for c in columns:
        m = _VAL_RE.match(str(c))
        if m:
            kind = {v: k for k, v in VAL_KINDS.items()}[m.group(1)]
            found[kind], count = str(c), int(m.group(2))
    if found:
        return found, count
    return {k: c for k, c in LEGACY_VAL_COLUMNS.items() if c in columns}, None


def rename_legacy(row: Mapping[str, object], num_classes: int) -> dict[str, object]:
    """A row with the legacy val_miou/val_acc/val_macc keys renamed for a run of `num_classes` classes."""
    new = val_metric_names(num_classes)
    old = {v: new[k] for k, v in LEGACY_VAL_COLUMNS.items()}
    return {old.get(k, k): v for k, v in row.items()}


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


class MetricsLogger:
    """Writes one row per epoch to `metrics.csv` (rewritten atomically) and to TensorBoard if importable.

    Only the process with `enabled=True` (rank 0) writes. On resume, rows of epochs after the
    checkpoint's epoch are dropped so the file continues the run without duplicates.
    """

    def __init__(self, out_dir: str | Path, num_classes: int, enabled: bool = True, resume_epoch: int | None = None,
                 tensorboard: bool = True, curves: bool = True, quiet: bool = False) -> None:
        self.path = Path(out_dir) / "metrics.csv"
        self.columns = metric_columns(num_classes)
        self.names = val_metric_names(num_classes)
        self.curves = curves  # curves.png beside metrics.csv, redrawn after every epoch (training.plots)
        self.enabled = enabled
        self.rows: list[dict[str, str]] = []
        self.writer = None
        if not enabled:
            return
        if resume_epoch is not None and self.path.is_file():
            with open(self.path, newline="") as f:
                old = [rename_legacy(r, num_classes) for r in csv.DictReader(f)]
            self.rows = [{k: str(r.get(k) or "") for k in self.columns} for r in old if int(r["epoch"]) <= resume_epoch]
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:
                if not quiet:
                    print("training: tensorboard is not installed; logging metrics to metrics.csv only",
                          file=sys.stderr)
            else:
                self.writer = SummaryWriter(str(Path(out_dir) / "tensorboard"))

    def log_epoch(self, values: Mapping[str, float | int]) -> None:
        if not self.enabled:
            return
        self.rows.append({k: _fmt(values.get(k, float("nan"))) for k in self.columns})
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(self.columns), lineterminator="\n")
        w.writeheader()
        w.writerows(self.rows)
        write_text_atomic(self.path, buf.getvalue())
        if self.curves:
            from training.plots import curves_png

            write_bytes_atomic(self.path.with_name("curves.png"), curves_png(self.rows, title=str(self.path.parent.name)))
        if self.writer is not None:
            step = int(values["epoch"])
            for k, v in values.items():
                if k != "epoch" and isinstance(v, (int, float)) and not (isinstance(v, float) and math.isnan(v)):
                    self.writer.add_scalar(k, v, step)
            self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def _cell(v: str) -> float | str:
    if v == "":
        return float("nan")
    try:
        return float(v)
    except ValueError:
        return v  # a text column (source_shares)


def read_metrics(path: str | Path) -> list[dict[str, float | str]]:
    """metrics.csv rows, with the columns as written (new class-set names or legacy ones; `val_columns`
    tells which): numbers as floats (empty cells -> NaN), text columns as text."""
    with open(path, newline="") as f:
        return [{k: _cell(v) for k, v in r.items()} for r in csv.DictReader(f)]


def mean_of(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else float("nan")
