"""Semantic segmentation metrics: confusion matrix, IoU per class, mIoU, mAcc, OA over 52 and 53 classes.

Evaluation works on raw TO-Scene ids, so it does not depend on the label map a model was trained
with. Every point is put into the 53-class space

    0..51   the 52 tabletop classes (toolkit.taxonomy order, = the toscene52 training index)
    52      background: every annotated non-tabletop id (NYU40 1-40: table, floor, chair, ...)

Ground truth 0 (unannotated) and -1 (ignore) are excluded from every metric. A predicted id that is
not a tabletop class (NYU40 ids, 0) counts as background.

The 52-class metrics are those of the TO-Vanilla / TO-Crowd protocol, in which background points
are ignored: only points whose ground truth is a tabletop class are evaluated, and a tabletop point
predicted as background is a miss (it lowers that class's IoU and accuracy).

Two "53-class" numbers exist in the literature, and both are reported, named apart:
* `released_miou(conf)["53"]`: what TO-Scene's released code computes. Its models have 53 outputs
  because a 53rd class (umbrella, id 91) was dropped before release; the code takes I / (U + 1e-10)
  for every class and averages over all 53, so the dead class (and any class absent from the
  evaluated scenes) counts as IoU 0. `released_miou(conf)["52"]` is the same over the 52 real classes.
* `scores_with_background`: 52 tabletop classes plus background as a class, the paper's wording
  ("52 classes of objects and background, totalling 53").

Per class: IoU = TP / (TP + FP + FN), accuracy = TP / (TP + FN). Means are over the classes with a
non-empty union (IoU) or with ground truth (accuracy); classes absent from both ground truth and
prediction are NaN and skipped. OA = correctly labelled points / evaluated points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toolkit.conventions import IGNORE_LABEL, UNANNOTATED_ID
from toolkit.errors import ContractError
from toolkit.taxonomy import tabletop_classes

NUM_TABLETOP = 52
BACKGROUND_INDEX = 52
NUM_CLASSES_53 = 53


def class_names_53() -> tuple[str, ...]:
    return tuple(c.name for c in tabletop_classes()) + ("background",)


def _index_table() -> np.ndarray:
    """(256,) int64: raw id -> 53-space index (0..51 tabletop, 52 otherwise)."""
    table = np.full(256, BACKGROUND_INDEX, np.int64)
    for c in tabletop_classes():
        table[c.id] = c.train_index
    return table


_TABLE = _index_table()


def to_eval_space(raw: np.ndarray, ground_truth: bool) -> np.ndarray:
    """Raw ids -> 53-space indices; ground-truth 0/-1 (and out-of-range ids) -> IGNORE_LABEL."""
    raw = np.asarray(raw).astype(np.int64, copy=False).reshape(-1)
    ok = (raw >= 0) & (raw < 256)
    out = np.where(ok, _TABLE[np.where(ok, raw, 0)], BACKGROUND_INDEX)
    if ground_truth:
        out = np.where((raw == UNANNOTATED_ID) | (raw == IGNORE_LABEL) | ~ok, IGNORE_LABEL, out)
    return out


def confusion_matrix(gt_raw: np.ndarray, pred_raw: np.ndarray) -> np.ndarray:
    """(53, 53) int64 counts: rows ground truth, columns prediction, in the 53-class space."""
    gt = to_eval_space(gt_raw, ground_truth=True)
    pred = to_eval_space(pred_raw, ground_truth=False)
    if gt.shape != pred.shape:
        raise ContractError(f"ground truth has {gt.shape[0]} points but the prediction {pred.shape[0]}")
    keep = gt >= 0
    flat = gt[keep] * NUM_CLASSES_53 + pred[keep]
    return np.bincount(flat, minlength=NUM_CLASSES_53 * NUM_CLASSES_53).reshape(
        NUM_CLASSES_53, NUM_CLASSES_53
    )


@dataclass(frozen=True)
class SemanticScores:
    """Metrics of one class space.

    Attributes:
        miou, macc, oa: means (NaN if nothing was evaluated).
        iou, acc: (C,) per class (NaN where undefined).
        class_names: (C,) names.
        num_points: evaluated points.
    """

    miou: float
    macc: float
    oa: float
    iou: tuple[float, ...]
    acc: tuple[float, ...]
    class_names: tuple[str, ...]
    num_points: int

    def to_dict(self) -> dict:
        def num(v: float) -> float | None:
            return None if math.isnan(v) else float(v)

        return {
            "miou": num(self.miou),
            "macc": num(self.macc),
            "oa": num(self.oa),
            "num_points": self.num_points,
            "per_class": {
                n: {"iou": num(i), "acc": num(a)}
                for n, i, a in zip(self.class_names, self.iou, self.acc, strict=True)
            },
        }


def _scores(conf_rows: np.ndarray, names: tuple[str, ...]) -> SemanticScores:
    """Metrics from a (C, 53) confusion block whose row c / column c belong to class c (c < C)."""
    c = conf_rows.shape[0]
    conf_rows = conf_rows.astype(np.float64)
    tp = np.diag(conf_rows[:, :c])
    gt_count = conf_rows.sum(axis=1)
    pred_count = conf_rows[:, :c].sum(axis=0)
    union = gt_count + pred_count - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, tp / union, np.nan)
        acc = np.where(gt_count > 0, tp / gt_count, np.nan)
    total = conf_rows.sum()
    miou = float(np.nanmean(iou)) if np.isfinite(iou).any() else math.nan
    macc = float(np.nanmean(acc)) if np.isfinite(acc).any() else math.nan
    oa = float(tp.sum() / total) if total > 0 else math.nan
    return SemanticScores(
        miou, macc, oa, tuple(float(x) for x in iou), tuple(float(x) for x in acc), names, int(total)
    )


def scores_52(conf: np.ndarray) -> SemanticScores:
    """52-class metrics (background ground truth ignored, background predictions are misses)."""
    return _scores(conf[:NUM_TABLETOP, :], class_names_53()[:NUM_TABLETOP])


def scores_with_background(conf: np.ndarray) -> SemanticScores:
    """52 tabletop classes + background as a 53rd class."""
    return _scores(conf, class_names_53())


def released_miou(conf: np.ndarray) -> dict[str, float]:
    """mIoU as TO-Scene's released code computes it: I / (U + 1e-10) per class, absent classes count 0,
    mean over the 52 real classes ("52") and over 53 with the dead umbrella class ("53")."""
    block = conf[:NUM_TABLETOP].astype(np.float64)
    tp = np.diag(block[:, :NUM_TABLETOP])
    union = block.sum(axis=1) + block[:, :NUM_TABLETOP].sum(axis=0) - tp
    iou = tp / (union + 1e-10)
    return {"52": float(iou.sum() / NUM_TABLETOP), "53": float(iou.sum() / (NUM_TABLETOP + 1))}


class SemanticAccumulator:
    """Sums confusion matrices over scenes: `add(gt_raw, pred_raw)` per scene, then the scores."""

    def __init__(self) -> None:
        self.confusion = np.zeros((NUM_CLASSES_53, NUM_CLASSES_53), np.int64)

    def add(self, gt_raw: np.ndarray, pred_raw: np.ndarray) -> np.ndarray:
        conf = confusion_matrix(gt_raw, pred_raw)
        self.confusion += conf
        return conf

    def scores_52(self) -> SemanticScores:
        return scores_52(self.confusion)

    def scores_with_background(self) -> SemanticScores:
        return scores_with_background(self.confusion)

    def released_miou(self) -> dict[str, float]:
        return released_miou(self.confusion)
