"""Instance segmentation AP with the ScanNet benchmark protocol (evaluate_semantic_instance.py).

Classes are raw TO-Scene ids (by default the 52 tabletop classes). Per scene:

* A ground-truth instance is a positive instance id (points with id -1 are ignored); its class is
  the most frequent semantic id of its points. Instances of classes outside the evaluated set are
  not ground truth. Instances with fewer than `min_region_size` (100) points are *ignored*: a
  prediction that matches one is neither a true nor a false positive.
* Void points are points with instance -1 or semantic 0 (unannotated) and, with
  `background_void=True` (ScanNet's rule), every point whose ground-truth class is not evaluated
  (table, floor, chairs). Predictions on void points are not counted against anything.
* A prediction is a mask with a class and a confidence; masks with fewer than `min_region_size`
  points are skipped, as ScanNet does. Predictions may overlap.

Matching at IoU threshold t (strictly greater than t, as ScanNet): ground-truth instances are
visited in ascending id order and predictions in their given order; the first unused same-class
prediction with IoU > t matches; each further one with IoU > t is a duplicate, counted as a false
positive with the lower of the two confidences. Unmatched ground truth are false negatives. A
prediction that matches nothing is a false positive unless more than a share t of its points is void
or lies on ignored (small) instances of its class.

AP per class and threshold is ScanNet's area under the precision/recall curve over the
predictions of all scenes. Reported: AP (mean over t = 0.50, 0.55, ..., 0.90 -- ScanNet's
`np.arange(0.5, 0.95, 0.05)`, which stops at 0.90), AP50, AP25, per class and averaged over the
classes that have (non-ignored) ground truth; a class without ground truth has AP NaN and is left out
of the means, whatever was predicted for it (ScanNet's rule). A class with ground truth but no
prediction has AP 0. Everything is deterministic: no randomness, ties resolved by order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from toolkit.errors import ContractError
from toolkit.taxonomy import class_name, tabletop_ids

#: ScanNet's thresholds: 0.50..0.90 in steps of 0.05, then 0.25.
AP_OVERLAPS: tuple[float, ...] = tuple(round(0.5 + 0.05 * i, 2) for i in range(9))
AP25 = 0.25


@dataclass(frozen=True)
class InstanceEvalConfig:
    """Attributes:
    classes: raw ids of the evaluated classes (default: the 52 tabletop classes).
    min_region_size: ground truth below this are ignored, predictions below it skipped (points).
    background_void: points of non-evaluated ground-truth classes are void (ScanNet); False makes
        predictions on the table or floor false positives.
    """

    classes: tuple[int, ...] = field(default_factory=tabletop_ids)
    min_region_size: int = 100
    background_void: bool = True


@dataclass(frozen=True, eq=False)
class ClassMatches:
    """One scene, one class: sizes, confidences and pairwise intersections.

    Attributes:
        gt_sizes: (G,) int64 point counts of the ground-truth instances (ascending id order).
        pred_sizes: (P,) int64 point counts of the predictions (given order).
        pred_scores: (P,) float64 confidences.
        pred_void: (P,) int64 void points in each prediction.
        intersection: (P, G) int64 shared points.
    """

    gt_sizes: np.ndarray
    pred_sizes: np.ndarray
    pred_scores: np.ndarray
    pred_void: np.ndarray
    intersection: np.ndarray


@dataclass(frozen=True, eq=False)
class SceneMatches:
    """Per-class matches of one scene (only classes with ground truth or predictions appear)."""

    name: str
    by_class: dict[int, ClassMatches]


def gt_instances(
    semantic: np.ndarray, instance: np.ndarray, classes: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """(ids, classes) of the ground-truth instances of evaluated classes, ascending id."""
    semantic = np.asarray(semantic, np.int64)
    instance = np.asarray(instance, np.int64)
    fg = instance > 0
    if not fg.any():
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ids, inv = np.unique(instance[fg], return_inverse=True)
    sem = semantic[fg]
    su, s_idx = np.unique(sem, return_inverse=True)
    counts = np.zeros((len(ids), len(su)), np.int64)
    np.add.at(counts, (inv, s_idx), 1)
    cls = su[np.argmax(counts, axis=1)]
    keep = np.isin(cls, np.asarray(classes, np.int64))
    return ids[keep], cls[keep]


def match_scene(
    gt_semantic: np.ndarray,
    gt_instance: np.ndarray,
    pred_indices: np.ndarray,
    pred_offsets: np.ndarray,
    pred_classes: np.ndarray,
    pred_scores: np.ndarray,
    cfg: InstanceEvalConfig = InstanceEvalConfig(),
    name: str = "",
) -> SceneMatches:
    """Match one scene's predictions (CSR masks) to its ground truth.

    Args:
        gt_semantic: (N,) raw semantic ids.
        gt_instance: (N,) instance ids (0 background, -1 ignore).
        pred_indices, pred_offsets: prediction k has points pred_indices[pred_offsets[k]:pred_offsets[k+1]]
            (no repeats inside one prediction).
        pred_classes: (K,) raw class ids.
        pred_scores: (K,) finite confidences.
    """
    sem = np.asarray(gt_semantic, np.int64).reshape(-1)
    inst = np.asarray(gt_instance, np.int64).reshape(-1)
    n = len(sem)
    if len(inst) != n:
        raise ContractError(f"{name}: gt instance has {len(inst)} points, semantic {n}")
    idx = np.asarray(pred_indices, np.int64).reshape(-1)
    off = np.asarray(pred_offsets, np.int64).reshape(-1)
    pcls = np.asarray(pred_classes, np.int64).reshape(-1)
    psc = np.asarray(pred_scores, np.float64).reshape(-1)
    k = len(off) - 1
    if len(pcls) != k or len(psc) != k:
        raise ContractError(f"{name}: {k} predicted masks but {len(pcls)} classes and {len(psc)} scores")
    if not np.all(np.isfinite(psc)):
        raise ContractError(f"{name}: prediction scores must be finite")
    if len(idx) and (idx.min() < 0 or idx.max() >= n):
        raise ContractError(f"{name}: predicted mask indices must lie in 0..{n - 1}")
    classes = np.asarray(cfg.classes, np.int64)
    ids, gcls = gt_instances(sem, inst, classes)
    # gt index per point (-1 none): a dense lookup over instance ids
    gt_of_point = np.full(n, -1, np.int64)
    if len(ids):
        pos = np.searchsorted(ids, inst)
        pos_c = np.minimum(pos, len(ids) - 1)
        hit = (inst > 0) & (ids[pos_c] == inst)
        gt_of_point[hit] = pos_c[hit]
    gt_sizes_all = np.bincount(gt_of_point[gt_of_point >= 0], minlength=len(ids)).astype(np.int64)
    void = (inst < 0) | (sem == 0) | (sem < 0)
    if cfg.background_void:
        void |= ~np.isin(sem, classes)
    sizes = np.diff(off)
    owner = np.repeat(np.arange(k), sizes)
    pred_void = np.bincount(owner, weights=void[idx], minlength=k).astype(np.int64)
    entry_gt = gt_of_point[idx]
    has = entry_gt >= 0
    pair_inter = np.zeros((k, len(ids)), np.int64)
    np.add.at(pair_inter, (owner[has], entry_gt[has]), 1)

    keep_pred = (sizes >= cfg.min_region_size) & np.isin(pcls, classes)
    by_class: dict[int, ClassMatches] = {}
    for c in sorted(set(gcls.tolist()) | set(pcls[keep_pred].tolist())):
        g = np.flatnonzero(gcls == c)
        p = np.flatnonzero(keep_pred & (pcls == c))
        by_class[int(c)] = ClassMatches(
            gt_sizes=gt_sizes_all[g],
            pred_sizes=sizes[p].astype(np.int64),
            pred_scores=psc[p],
            pred_void=pred_void[p],
            intersection=pair_inter[np.ix_(p, g)],
        )
    return SceneMatches(name, by_class)


def csr_from_instance_labels(
    instance: np.ndarray, num_instances: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(indices, offsets) of masks 1..K from per-point ids (0 = none); K = max id unless given."""
    instance = np.asarray(instance, np.int64).reshape(-1)
    k = int(instance.max(initial=0)) if num_instances is None else int(num_instances)
    pts = np.flatnonzero(instance > 0)
    order = pts[np.argsort(instance[pts], kind="stable")]
    counts = np.bincount(instance[pts] - 1, minlength=k)[:k]
    return order.astype(np.int64), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def _scene_true_score(
    m: ClassMatches, threshold: float, min_size: int
) -> tuple[list[float], list[float], int]:
    """(y_true, y_score, hard false negatives) of one scene and class at one threshold (ScanNet rules)."""
    inter = m.intersection
    union = m.gt_sizes[None, :] + m.pred_sizes[:, None] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(inter > 0, inter / np.maximum(union, 1), 0.0)
    valid_gt = m.gt_sizes >= min_size
    y_true: list[float] = []
    y_score: list[float] = []
    hard_fn = 0
    used = np.zeros(len(m.pred_sizes), bool)
    for g in np.flatnonzero(valid_gt):
        matched = False
        best = -math.inf
        for p in np.flatnonzero(inter[:, g] > 0):
            if used[p] or not iou[p, g] > threshold:
                continue
            conf = float(m.pred_scores[p])
            if matched:  # a duplicate: the lower confidence becomes a false positive
                y_true.append(0.0)
                y_score.append(min(best, conf))
                best = max(best, conf)
            else:
                matched, best = True, conf
                used[p] = True
        if matched:
            y_true.append(1.0)
            y_score.append(best)
        else:
            hard_fn += 1
    for p in range(len(m.pred_sizes)):
        if np.any(iou[p] > threshold):  # matches some instance of its class (possibly an ignored one)
            continue
        ignored = int(m.pred_void[p]) + int(inter[p, ~valid_gt].sum())
        if ignored / m.pred_sizes[p] <= threshold:
            y_true.append(0.0)
            y_score.append(float(m.pred_scores[p]))
    return y_true, y_score, hard_fn


def average_precision(y_true: np.ndarray, y_score: np.ndarray, hard_false_negatives: int) -> float:
    """ScanNet's AP: precision at every distinct score threshold, integrated over recall with
    half-step widths, plus the artificial point (recall 0, precision 1)."""
    y_true = np.asarray(y_true, np.float64)
    y_score = np.asarray(y_score, np.float64)
    total_true = float(y_true.sum())
    positives = total_true + hard_false_negatives
    thresholds = np.unique(y_score)  # ascending
    precision = np.ones(len(thresholds) + 1)
    recall = np.zeros(len(thresholds) + 1)
    for i, t in enumerate(thresholds):
        above = y_score >= t
        tp = float(y_true[above].sum())
        fp = float(above.sum()) - tp
        precision[i] = tp / (tp + fp)
        recall[i] = tp / positives if positives > 0 else 0.0
    padded = np.concatenate([[recall[0]], recall, [0.0]])
    widths = 0.5 * (padded[:-2] - padded[2:])
    return float(np.dot(precision, widths))


@dataclass(frozen=True)
class InstanceReport:
    """AP results.

    Attributes:
        ap, ap50, ap25: means over the classes with ground truth (NaN if none has any).
        per_class: raw id -> {"name", "ap", "ap50", "ap25", "num_gt", "num_ignored_gt", "num_pred"}
            for every evaluated class (NaN APs for classes without ground truth).
        overlaps: the thresholds of `ap`.
        num_scenes: scenes evaluated.
    """

    ap: float
    ap50: float
    ap25: float
    per_class: dict[int, dict]
    overlaps: tuple[float, ...]
    num_scenes: int

    def to_dict(self) -> dict:
        def num(v: float) -> float | None:
            return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

        return {
            "ap": num(self.ap),
            "ap50": num(self.ap50),
            "ap25": num(self.ap25),
            "overlaps": list(self.overlaps),
            "num_scenes": self.num_scenes,
            "per_class": {
                str(c): {k: (num(v) if isinstance(v, float) else v) for k, v in d.items()}
                for c, d in sorted(self.per_class.items())
            },
        }


def evaluate_instances(
    scenes: Sequence[SceneMatches], cfg: InstanceEvalConfig = InstanceEvalConfig()
) -> InstanceReport:
    """ScanNet AP over all scenes' matches (see the module docstring)."""
    thresholds = AP_OVERLAPS + (AP25,)
    per_class: dict[int, dict] = {}
    for c in cfg.classes:
        c = int(c)
        parts = [s.by_class[c] for s in scenes if c in s.by_class]
        num_gt = sum(int((m.gt_sizes >= cfg.min_region_size).sum()) for m in parts)
        num_ign = sum(int((m.gt_sizes < cfg.min_region_size).sum()) for m in parts)
        num_pred = sum(len(m.pred_sizes) for m in parts)
        aps = []
        for t in thresholds:
            if num_gt == 0:
                aps.append(math.nan)
                continue
            if num_pred == 0:
                aps.append(0.0)
                continue
            yt: list[float] = []
            ys: list[float] = []
            fn = 0
            for m in parts:
                a, b, f = _scene_true_score(m, t, cfg.min_region_size)
                yt += a
                ys += b
                fn += f
            aps.append(average_precision(np.array(yt), np.array(ys), fn))
        per_class[c] = {
            "name": class_name(c),
            "ap": _mean(aps[: len(AP_OVERLAPS)]),
            "ap50": aps[0],
            "ap25": aps[-1],
            "num_gt": num_gt,
            "num_ignored_gt": num_ign,
            "num_pred": num_pred,
        }

    def avg(key: str) -> float:
        vals = [d[key] for d in per_class.values() if not math.isnan(d[key])]
        return float(np.mean(vals)) if vals else math.nan

    return InstanceReport(avg("ap"), avg("ap50"), avg("ap25"), per_class, AP_OVERLAPS, len(scenes))


def _mean(values: Sequence[float]) -> float:
    arr = np.asarray(values, np.float64)
    return math.nan if np.isnan(arr).all() else float(arr.mean())
