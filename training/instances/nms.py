"""Greedy non-maximum suppression on mask IoU and the final per-point instance assignment."""

from __future__ import annotations

import numpy as np

from toolkit.errors import ContractError
from training.instances.proposals import InstanceResult, Proposals


def mask_iou_matrix(proposals: Proposals) -> np.ndarray:
    """(K, K) float64 IoU of every pair of proposal masks (sparse products, no (K, N) dense masks)."""
    k = len(proposals)
    if k == 0:
        return np.zeros((0, 0))
    m = proposals.mask_matrix()
    inter = (m @ m.T).toarray()
    sizes = proposals.sizes.astype(np.float64)
    union = sizes[:, None] + sizes[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


def score_order(scores: np.ndarray) -> np.ndarray:
    """Indices by descending score; equal scores keep their input order (deterministic)."""
    return np.argsort(-np.asarray(scores, np.float64), kind="stable")


def mask_nms(
    proposals: Proposals, iou_threshold: float = 0.3, score_threshold: float = 0.0, min_points: int = 1
) -> np.ndarray:
    """Kept proposal indices, best score first.

    Proposals below `score_threshold` or with fewer than `min_points` points are dropped first; then,
    in descending score order, a proposal is kept unless its mask IoU with an already kept one is
    greater than `iou_threshold`.
    """
    if not 0.0 <= iou_threshold <= 1.0:
        raise ContractError(f"NMS iou_threshold must be in [0, 1], got {iou_threshold}")
    cand = np.flatnonzero((proposals.scores >= score_threshold) & (proposals.sizes >= min_points))
    if len(cand) == 0:
        return np.zeros(0, np.int64)
    sub = proposals.select(cand)
    iou = mask_iou_matrix(sub)
    order = score_order(sub.scores)
    suppressed = np.zeros(len(sub), bool)
    keep: list[int] = []
    for i in order:
        if suppressed[i]:
            continue
        keep.append(int(i))
        suppressed |= iou[i] > iou_threshold
    return cand[np.asarray(keep, np.int64)]


def assign_points(proposals: Proposals, keep: np.ndarray, min_points: int = 1) -> InstanceResult:
    """Final instances from the kept proposals (`keep`, best first).

    A point in several kept proposals goes to the best-scored one. Instance ids are 1..K in `keep`
    order; an instance left with fewer than `min_points` points is dropped and the ids are compacted.
    """
    keep = np.asarray(keep, np.int64)
    n = proposals.num_points
    sub = proposals.select(keep)
    rank = np.full(n, len(keep), np.int64)
    if len(sub.indices):
        np.minimum.at(rank, sub.indices, sub.owner)
    counts = np.bincount(rank[rank < len(keep)], minlength=len(keep))
    alive = counts >= max(1, min_points)
    new_id = np.zeros(len(keep) + 1, np.int64)
    new_id[np.flatnonzero(alive)] = np.arange(1, int(alive.sum()) + 1)
    instance = new_id[rank]
    return InstanceResult(instance, sub.classes[alive], sub.scores[alive])
