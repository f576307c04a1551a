"""Per-point semantics + offsets (+ features) -> final instances.

    objects  = points whose predicted class is an object class (tabletop, not background/furniture)
    clusters = cluster_points(coord[objects], class[objects], offset[objects])   (boundary or dual)
    scores   = ScoreNet(feat, coord, clusters)   or, without a ScoreNet, the clusters' mean class
               confidence (1.0 when no confidence is given either)
    keep     = mask_nms(clusters, nms_iou, score_threshold, min_points)
    result   = assign_points(clusters, keep)     (InstanceResult over all N points)

Classes are training indices of the label map in use; `object_classes_of(label_map)` says which
ones are objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch

from toolkit.config import in_range
from toolkit.errors import ContractError
from toolkit.taxonomy import is_tabletop_id
from training.instances.clustering import ClusterConfig, cluster_points
from training.instances.nms import assign_points, mask_nms
from training.instances.proposals import InstanceResult, Proposals
from training.instances.scorenet import ScoreNet


@dataclass(frozen=True)
class InstanceConfig:
    """Attributes:
    clustering: see ClusterConfig.
    nms_iou: proposals overlapping a better one by more than this mask IoU are suppressed.
    score_threshold: proposals scored below this are dropped.
    min_points: final instances smaller than this are dropped (after NMS and point assignment).
    """

    clustering: ClusterConfig = ClusterConfig()
    nms_iou: float = field(default=0.3, metadata=in_range(0.0, 1.0))
    score_threshold: float = field(default=0.0, metadata=in_range(0.0, 1.0))
    min_points: int = field(default=50, metadata=in_range(1, 10_000_000))


#: The voxel size (metres) the clustering and instance-size defaults are tuned for (TO-Scene's 4 mm).
REFERENCE_VOXEL = 0.004


def instance_config_for(voxel_size: float, base: InstanceConfig | None = None) -> InstanceConfig:
    """`base` (default: the defaults) scaled to a model's voxel size.

    Coarser voxels than 4 mm space the points further apart: the clustering lengths (boundary clamp,
    dual-set radii) grow by s = voxel / 4 mm, and the smallest cluster and instance, counted in
    voxels on a surface, shrink by s^2. At 4 mm or finer the settings are `base` unchanged.
    """
    base = base or InstanceConfig()
    s = max(float(voxel_size) / REFERENCE_VOXEL, 1.0)
    if s == 1.0:
        return base
    c = base.clustering
    clustering = replace(
        c, radius_min=c.radius_min * s, radius_max=c.radius_max * s, original_radius=c.original_radius * s,
        shifted_radius=c.shifted_radius * s, min_points=max(1, round(c.min_points / s**2)))
    return replace(base, clustering=clustering, min_points=max(1, round(base.min_points / s**2)))


def object_classes_of(label_map) -> np.ndarray:
    """(C,) bool: which training indices of a label map (loaders LoaderLabelMap) are tabletop objects."""
    raw = label_map.decode(np.arange(label_map.num_classes))
    return np.array([is_tabletop_id(int(r)) for r in raw], bool)


def proposals_for_objects(
    coord: np.ndarray,
    semantic: np.ndarray,
    offset: np.ndarray,
    object_classes: np.ndarray,
    cfg: ClusterConfig,
) -> Proposals:
    """Clusters of the object points, as proposals over all N points."""
    semantic = np.asarray(semantic, np.int64).reshape(-1)
    object_classes = np.asarray(object_classes, bool).reshape(-1)
    n = len(semantic)
    valid = (semantic >= 0) & (semantic < len(object_classes))
    obj = np.zeros(n, bool)
    obj[valid] = object_classes[semantic[valid]]
    pts = np.flatnonzero(obj)
    groups = np.zeros(len(pts), np.int64) if cfg.class_agnostic else semantic[pts]
    sub = cluster_points(np.asarray(coord)[pts], groups, np.asarray(offset)[pts], cfg)
    classes = majority_classes(sub.indices, sub.offsets, semantic[pts]) if cfg.class_agnostic else sub.classes
    return Proposals(n, pts[sub.indices], sub.offsets, classes, sub.scores, sub.source)


def majority_classes(indices: np.ndarray, offsets: np.ndarray, point_class: np.ndarray) -> np.ndarray:
    """(K,) int64 the most frequent class among each CSR group's points (ties: the smallest class)."""
    k = len(offsets) - 1
    if k == 0:
        return np.zeros(0, np.int64)
    owner = np.repeat(np.arange(k), np.diff(offsets))
    cls = np.asarray(point_class, np.int64)[indices]
    pairs, counts = np.unique(np.stack([owner, cls], 1), axis=0, return_counts=True)
    order = np.lexsort((pairs[:, 1], -counts, pairs[:, 0]))  # per owner: most points first, then class id
    first = order[np.r_[True, pairs[order, 0][1:] != pairs[order, 0][:-1]]]
    return pairs[first, 1].astype(np.int64)


def mean_confidence(proposals: Proposals, confidence: np.ndarray) -> np.ndarray:
    """(K,) float32 mean of the per-point confidence over each proposal."""
    confidence = np.asarray(confidence, np.float64).reshape(-1)
    if len(proposals) == 0:
        return np.zeros(0, np.float32)
    sums = np.bincount(proposals.owner, weights=confidence[proposals.indices], minlength=len(proposals))
    return (sums / np.maximum(proposals.sizes, 1)).astype(np.float32)


def segment_instances(
    coord: np.ndarray,
    semantic: np.ndarray,
    offset: np.ndarray,
    object_classes: np.ndarray,
    *,
    feat: np.ndarray | torch.Tensor | None = None,
    scorenet: ScoreNet | None = None,
    confidence: np.ndarray | None = None,
    cfg: InstanceConfig = InstanceConfig(),
) -> InstanceResult:
    """Final instances of one scene.

    Args:
        coord: (N, 3) metres.
        semantic: (N,) int predicted training index per point.
        offset: (N, 3) metres, predicted shift toward the instance centre.
        object_classes: (C,) bool, which training indices are objects.
        feat: (N, D) per-point features for the ScoreNet.
        scorenet: scores the proposals (needs `feat`); without it proposals are scored by `confidence`.
        confidence: (N,) per-point probability of the predicted class (e.g. max softmax).
    """
    coord = np.asarray(coord, np.float64)
    n = len(coord)
    if np.asarray(semantic).shape != (n,) or np.asarray(offset).shape != (n, 3):
        raise ContractError(
            f"segment_instances: coord {coord.shape}, semantic {np.asarray(semantic).shape} and offset "
            f"{np.asarray(offset).shape} must describe the same N points"
        )
    proposals = proposals_for_objects(coord, semantic, offset, object_classes, cfg.clustering)
    proposals = proposals.with_scores(score_proposals(proposals, coord, feat, scorenet, confidence))
    keep = mask_nms(proposals, cfg.nms_iou, cfg.score_threshold, cfg.min_points)
    return assign_points(proposals, keep, cfg.min_points)


def score_proposals(
    proposals: Proposals, coord: np.ndarray, feat, scorenet: ScoreNet | None, confidence: np.ndarray | None
) -> np.ndarray:
    """(K,) float32 scores: the ScoreNet's, else the mean confidence, else ones."""
    if scorenet is not None:
        if feat is None:
            raise ContractError("segment_instances: a ScoreNet needs the per-point features `feat`")
        f = feat if isinstance(feat, torch.Tensor) else torch.as_tensor(np.asarray(feat, np.float32))
        param = next(scorenet.parameters())
        f = f.to(device=param.device, dtype=param.dtype)
        c = torch.as_tensor(coord, dtype=param.dtype, device=param.device)
        with torch.no_grad():
            return scorenet(f, c, proposals).float().cpu().numpy()
    if confidence is not None:
        return mean_confidence(proposals, confidence)
    return np.ones(len(proposals), np.float32)


def segment_from_outputs(
    coord: np.ndarray,
    outputs: dict,
    object_classes: np.ndarray,
    scorenet: ScoreNet | None = None,
    cfg: InstanceConfig = InstanceConfig(),
) -> InstanceResult:
    """`segment_instances` on a model's outputs: `seg_logits` (N, C), `offset` (N, 3), optional `feat`."""
    logits = outputs["seg_logits"]
    logits = logits.detach().float() if isinstance(logits, torch.Tensor) else torch.as_tensor(logits).float()
    prob = torch.softmax(logits, dim=1)
    conf, semantic = prob.max(dim=1)
    offset = outputs["offset"]
    offset = offset.detach().float().cpu().numpy() if isinstance(offset, torch.Tensor) else np.asarray(offset)
    feat = outputs.get("feat")
    if isinstance(feat, torch.Tensor):
        feat = feat.detach()
    return segment_instances(
        coord,
        semantic.cpu().numpy(),
        offset,
        object_classes,
        feat=feat,
        scorenet=scorenet if feat is not None else None,
        confidence=conf.cpu().numpy(),
        cfg=cfg,
    )
