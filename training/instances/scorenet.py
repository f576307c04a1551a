"""ScoreNet: a confidence for every candidate instance, learnt from the cluster's point features.

For proposal k with points P_k, every point contributes its feature f_i (any width D) and its
position relative to the proposal's centroid, (x_i - mean(x_{P_k})) * `xyz_scale`; a shared MLP
maps each point to a hidden vector, the vectors are max-pooled per proposal, and a second MLP with a
sigmoid gives the score. Training regresses the score onto PointGroup's soft target of the
proposal's IoU with its best-matching ground-truth instance: 0 below IoU 0.25, 1 above 0.75,
linear in between, with binary cross-entropy.

The net works on any (N, D) features (the backbone's `feat`, or anything else); it does not know
about classes. Inputs are torch tensors on one device; proposals are index lists (`Proposals`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from toolkit.config import in_range, positive
from toolkit.errors import ContractError
from training.instances.proposals import Proposals


@dataclass(frozen=True)
class ScoreNetConfig:
    """Attributes:
    point_hidden: widths of the shared per-point MLP.
    head_hidden: widths of the MLP after max-pooling.
    xyz_scale: factor on relative coordinates (metres), 10 makes a 10 cm object span about 1.
    fg_iou, bg_iou: soft-target thresholds (PointGroup: 0.75, 0.25).
    max_points_per_proposal: training subsamples larger proposals to this many points (0: never).
    """

    point_hidden: tuple[int, ...] = (64, 128)
    head_hidden: tuple[int, ...] = (64,)
    xyz_scale: float = field(default=10.0, metadata=positive())
    fg_iou: float = field(default=0.75, metadata=in_range(0.0, 1.0))
    bg_iou: float = field(default=0.25, metadata=in_range(0.0, 1.0))
    max_points_per_proposal: int = field(default=2048, metadata=in_range(0, 10_000_000))


def _mlp(widths: list[int], final_activation: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(widths) - 1):
        layers.append(nn.Linear(widths[i], widths[i + 1]))
        if i < len(widths) - 2 or final_activation:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class ScoreNet(nn.Module):
    """Per-proposal score in (0, 1) from per-point features; see the module docstring.

    Args:
        feat_dim: D, the width of the per-point features it will be given.
        cfg: widths and scales.
        seed: initialise the weights from this seed (torch's global generator is left untouched);
            None draws them from torch's global generator as usual.
    """

    def __init__(
        self, feat_dim: int, cfg: ScoreNetConfig = ScoreNetConfig(), seed: int | None = None
    ) -> None:
        super().__init__()
        if feat_dim < 0:
            raise ContractError(f"ScoreNet feat_dim must be >= 0, got {feat_dim}")
        if not cfg.point_hidden:
            raise ContractError("ScoreNetConfig.point_hidden needs at least one width")
        self.feat_dim = int(feat_dim)
        self.cfg = cfg
        with torch.random.fork_rng(devices=[], enabled=seed is not None):
            if seed is not None:
                torch.manual_seed(int(seed))
            self.point_mlp = _mlp([self.feat_dim + 3, *cfg.point_hidden], final_activation=True)
            self.head = _mlp([cfg.point_hidden[-1], *cfg.head_hidden, 1], final_activation=False)

    def gather(
        self, feat: torch.Tensor, coord: torch.Tensor, proposals: Proposals, rows: np.ndarray | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, int]:
        """(inputs (M, D + 3), owner (M,), K): features and scaled relative xyz of every proposal point.

        `rows` optionally restricts the entries of `proposals.indices` used (a subsample).
        """
        if feat.ndim != 2 or feat.shape[1] != self.feat_dim:
            raise ContractError(
                f"ScoreNet expects features of shape (N, {self.feat_dim}), got {tuple(feat.shape)}"
            )
        if coord.shape != (feat.shape[0], 3) or proposals.num_points != feat.shape[0]:
            raise ContractError(
                f"ScoreNet: coord {tuple(coord.shape)}, feat {tuple(feat.shape)} and proposals over "
                f"{proposals.num_points} points disagree"
            )
        device = feat.device
        owner_np = proposals.owner
        idx_np = proposals.indices
        if rows is not None:
            owner_np, idx_np = owner_np[rows], idx_np[rows]
        k = len(proposals)
        idx = torch.from_numpy(np.array(idx_np, np.int64)).to(
            device
        )  # copies: Proposals arrays are read-only
        owner = torch.from_numpy(np.array(owner_np, np.int64)).to(device)
        xyz = coord[idx].to(feat.dtype)
        counts = torch.zeros(k, dtype=feat.dtype, device=device).index_add_(
            0, owner, torch.ones_like(owner, dtype=feat.dtype)
        )
        centre = torch.zeros(k, 3, dtype=feat.dtype, device=device).index_add_(0, owner, xyz)
        centre = centre / counts.clamp(min=1)[:, None]
        rel = (xyz - centre[owner]) * self.cfg.xyz_scale
        return torch.cat([feat[idx], rel], dim=1), owner, k

    def forward_logits(
        self, feat: torch.Tensor, coord: torch.Tensor, proposals: Proposals, rows: np.ndarray | None = None
    ) -> torch.Tensor:
        """(K,) logits of the proposals' scores."""
        inputs, owner, k = self.gather(feat, coord, proposals, rows)
        if k == 0:
            return torch.zeros(0, dtype=feat.dtype, device=feat.device)
        hidden = self.point_mlp(inputs)
        pooled = torch.full((k, hidden.shape[1]), float("-inf"), dtype=hidden.dtype, device=hidden.device)
        pooled = pooled.scatter_reduce(
            0, owner[:, None].expand_as(hidden), hidden, reduce="amax", include_self=True
        )
        pooled = torch.where(torch.isfinite(pooled), pooled, torch.zeros_like(pooled))  # empty proposals
        return self.head(pooled).squeeze(1)

    def forward(self, feat: torch.Tensor, coord: torch.Tensor, proposals: Proposals) -> torch.Tensor:
        """(K,) scores in (0, 1)."""
        return torch.sigmoid(self.forward_logits(feat, coord, proposals))


def best_gt_iou(proposals: Proposals, gt_instance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(iou, gt_id): each proposal's IoU with its best-matching ground-truth instance (ids > 0) and that id.

    Points with gt instance -1 (ignore) count in neither the proposal nor the instance; background
    (0) points count in the proposal's size only. A proposal overlapping no instance has IoU 0, id 0.
    """
    gt = np.asarray(gt_instance, np.int64).reshape(-1)
    if len(gt) != proposals.num_points:
        raise ContractError(f"gt instance has {len(gt)} points, proposals refer to {proposals.num_points}")
    k = len(proposals)
    if k == 0:
        return np.zeros(0), np.zeros(0, np.int64)
    ids, gt_sizes = np.unique(gt[gt > 0], return_counts=True)
    entry = gt[proposals.indices]
    owner = proposals.owner
    size = np.bincount(owner, weights=(entry >= 0), minlength=k)
    pos = entry > 0
    if len(ids) == 0 or not pos.any():
        return np.zeros(k), np.zeros(k, np.int64)
    g = np.searchsorted(ids, entry[pos])
    key = owner[pos] * len(ids) + g
    uk, inter = np.unique(key, return_counts=True)
    pk, pg = uk // len(ids), uk % len(ids)
    iou_pairs = inter / (size[pk] + gt_sizes[pg] - inter)
    best = np.zeros(k)
    best_id = np.zeros(k, np.int64)
    # ascending key order: the first maximum per proposal wins ties (smallest gt id)
    order = np.lexsort((-iou_pairs, pk))
    first = np.r_[True, pk[order][1:] != pk[order][:-1]]
    chosen = order[first]
    best[pk[chosen]] = iou_pairs[chosen]
    best_id[pk[chosen]] = ids[pg[chosen]]
    return best, best_id


def soft_iou_target(iou: np.ndarray | torch.Tensor, bg_iou: float = 0.25, fg_iou: float = 0.75):
    """PointGroup's score target: 0 for IoU < bg_iou, 1 for IoU > fg_iou, linear in between."""
    if fg_iou <= bg_iou:
        raise ContractError(f"soft target needs bg_iou < fg_iou, got {bg_iou}, {fg_iou}")
    if isinstance(iou, torch.Tensor):
        return ((iou - bg_iou) / (fg_iou - bg_iou)).clamp(0.0, 1.0)
    return np.clip((np.asarray(iou, np.float64) - bg_iou) / (fg_iou - bg_iou), 0.0, 1.0)


@dataclass(frozen=True, eq=False)
class ScoreLoss:
    """Attributes: loss (scalar tensor, differentiable), scores (K,) detached, iou and target (K,) numpy."""

    loss: torch.Tensor
    scores: torch.Tensor
    iou: np.ndarray
    target: np.ndarray


def subsample_rows(proposals: Proposals, max_points: int, rng: np.random.Generator) -> np.ndarray | None:
    """Entries of `proposals.indices` to keep so that no proposal has more than `max_points` (None: all).

    Each larger proposal keeps `max_points` of its points drawn uniformly without replacement.
    """
    sizes = proposals.sizes
    if max_points <= 0 or len(sizes) == 0 or sizes.max() <= max_points:
        return None
    rows = []
    for start, size in zip(proposals.offsets[:-1], sizes, strict=True):
        if size <= max_points:
            rows.append(np.arange(start, start + size))
        else:
            rows.append(start + np.sort(rng.choice(int(size), max_points, replace=False)))
    return np.concatenate(rows).astype(np.int64)


def scorenet_loss(
    net: ScoreNet,
    feat: torch.Tensor,
    coord: torch.Tensor,
    proposals: Proposals,
    gt_instance: np.ndarray,
    rng: np.random.Generator | None = None,
) -> ScoreLoss:
    """The training loss of `net` on one scene's proposals against its ground-truth instances.

    Args:
        feat: (N, D) per-point features (gradients flow into them if they require grad).
        coord: (N, 3) metres.
        proposals: candidate instances over the N points (e.g. from `cluster_points`).
        gt_instance: (N,) ground-truth instance ids (0 background, -1 ignore).
        rng: draws the subsample of proposals larger than `max_points_per_proposal` (None: no subsample).
    """
    iou, _ = best_gt_iou(proposals, gt_instance)
    target = soft_iou_target(iou, net.cfg.bg_iou, net.cfg.fg_iou)
    rows = None if rng is None else subsample_rows(proposals, net.cfg.max_points_per_proposal, rng)
    logits = net.forward_logits(feat, coord, proposals, rows)
    if len(proposals) == 0:
        loss = feat.sum() * 0.0
    else:
        t = torch.as_tensor(target, dtype=logits.dtype, device=logits.device)
        loss = F.binary_cross_entropy_with_logits(logits, t)
    return ScoreLoss(loss, torch.sigmoid(logits).detach(), iou, target)


SCORENET_FORMAT = "tabletop.scorenet"
SCORENET_VERSION = 1


def save_scorenet(path, net: ScoreNet) -> None:
    """Write a ScoreNet (weights, feature width, config) atomically; read back with `load_scorenet`."""
    from toolkit.config import config_to_dict
    from toolkit.io import atomic_path

    state = {
        "format": SCORENET_FORMAT,
        "version": SCORENET_VERSION,
        "feat_dim": net.feat_dim,
        "config": config_to_dict(net.cfg),
        "state_dict": {k: v.detach().cpu() for k, v in net.state_dict().items()},
    }
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def load_scorenet(path, device: str | torch.device = "cpu") -> ScoreNet:
    """A ScoreNet written by `save_scorenet`, in eval mode; FormatError naming the file otherwise."""
    from pathlib import Path

    from toolkit.config import config_from_dict
    from toolkit.errors import FormatError

    path = Path(path)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise FormatError(f"{path}: not a readable ScoreNet file ({type(exc).__name__}: {exc})") from None
    if not isinstance(state, dict) or state.get("format") != SCORENET_FORMAT:
        raise FormatError(f"{path}: not a ScoreNet file (format {SCORENET_FORMAT!r} expected)")
    if state.get("version") != SCORENET_VERSION:
        raise FormatError(
            f"{path}: ScoreNet file version {state.get('version')!r}, this code reads {SCORENET_VERSION}"
        )
    net = ScoreNet(int(state["feat_dim"]), config_from_dict(ScoreNetConfig, state["config"]))
    try:
        net.load_state_dict(state["state_dict"])
    except RuntimeError as exc:
        raise FormatError(f"{path}: ScoreNet weights do not fit its config ({exc})") from None
    return net.to(device).eval()
