"""Training losses: semantic cross-entropy + offset L1 + offset direction (PointGroup style).

Losses are computed as SUMS with their counts (`LossSums`), and divided by denominators chosen by
the caller, so that a DDP run and a single-process run over the same global batch optimise the
same objective: the denominators are the GLOBAL counts (all-reduced over processes) and each
process scales its loss by the number of processes, which DDP's gradient averaging undoes.

    seg    = sum_i w_{y_i} CE(logits_i, segment_i) / sum_i w_{y_i}   over segment_i != -1
             (w = per-class weights, all 1 unless loss.class_weighting is set; see training/sampling.py)
    offset = sum_{i in objects} |o_i - (c_inst(i) - p_i)|_1 / #objects        (metres)
    dir    = sum_{i in objects} -cos(o_i, c_inst(i) - p_i) / #objects
    total  = w_seg * seg + w_offset * offset + w_dir * dir

Objects are points with instance >= 1 (0 = background, -1 = ignore); c_inst is the mean xyz of that
instance's points within the same sample of the batch (ids are per sample).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from toolkit.conventions import IGNORE_LABEL
from training.config import LossConfig
from training.ops.offsets import batch_index


@dataclass(frozen=True)
class LossSums:
    """Summed loss parts (tensors with grad) and their counts (float tensors, no grad)."""

    seg: torch.Tensor
    offset: torch.Tensor
    direction: torch.Tensor
    seg_count: torch.Tensor
    object_count: torch.Tensor

    def counts(self) -> torch.Tensor:
        """(2,) [seg_count, object_count] for all-reducing."""
        return torch.stack([self.seg_count, self.object_count])


@dataclass(frozen=True)
class LossParts:
    """The normalised loss parts of one step and their weighted total (the value to backpropagate)."""

    total: torch.Tensor
    seg: torch.Tensor
    offset: torch.Tensor
    direction: torch.Tensor


def instance_centroids(coord: torch.Tensor, instance: torch.Tensor, offset: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(mask (N,) bool of object points, target (N, 3) centroid - point, zero off objects).

    The centroid of an instance is the mean of its points in the same sample (instance ids repeat
    across samples and mean different objects).
    """
    mask = instance >= 1
    target = torch.zeros_like(coord)
    if not bool(mask.any()):
        return mask, target
    b = batch_index(offset)
    key = b[mask] * (int(instance.max()) + 1) + instance[mask]
    _, group, counts = torch.unique(key, return_inverse=True, return_counts=True)
    pts = coord[mask].to(torch.float64)
    sums = torch.zeros((counts.numel(), 3), dtype=torch.float64, device=coord.device).index_add_(0, group, pts)
    centre = sums / counts[:, None].to(torch.float64)
    target[mask] = (centre[group] - pts).to(coord.dtype)
    return mask, target


def _full(t: torch.Tensor) -> torch.Tensor:
    """float16 / bfloat16 (autocast) -> float32; float32 and float64 stay."""
    return t.float() if t.dtype in (torch.float16, torch.bfloat16) else t


def loss_sums(out: dict[str, torch.Tensor], batch: dict, cfg: LossConfig,
              class_weight: torch.Tensor | None = None) -> LossSums:
    """Summed loss parts of a model output on a collated batch (segment, instance, coord, offset).

    `class_weight` (C,) float: per-class CE weights; the seg count is then the summed weight of the
    labelled points, so `combine` divides by it (a weighted mean, the same in DDP and one process).
    """
    logits = _full(out["seg_logits"])
    segment = batch["segment"].to(logits.device)
    w = None if class_weight is None else class_weight.to(logits.device, logits.dtype)
    seg = F.cross_entropy(logits, segment, weight=w, ignore_index=IGNORE_LABEL, reduction="sum",
                          label_smoothing=cfg.label_smoothing)
    valid = segment != IGNORE_LABEL
    seg_count = valid.sum().to(logits.dtype) if w is None else w[segment[valid]].sum()
    pred = _full(out["offset"])
    coord = batch["coord"].to(pred.device, pred.dtype)
    instance = batch["instance"].to(pred.device)
    mask, target = instance_centroids(coord, instance, batch["offset"].to(pred.device))
    if bool(mask.any()):
        po, to = pred[mask], target[mask]
        off = (po - to).abs().sum()
        cos = F.cosine_similarity(po, to, dim=1, eps=1e-8)
        direction = (-cos).sum()
    else:
        off = pred.sum() * 0.0
        direction = pred.sum() * 0.0
    return LossSums(seg=seg, offset=off, direction=direction, seg_count=seg_count,
                    object_count=mask.sum().to(pred.dtype))


def combine(sums: LossSums, cfg: LossConfig, counts: torch.Tensor | None = None, scale: float = 1.0) -> LossParts:
    """Normalised parts: sums / counts (global counts in DDP, default the local ones) times `scale`.

    A count of 0 (no labelled / no object point in the whole batch) makes that part 0.
    """
    c = sums.counts() if counts is None else counts
    seg_den, obj_den = c[0].clamp(min=1.0), c[1].clamp(min=1.0)
    seg = sums.seg / seg_den * scale
    off = sums.offset / obj_den * scale
    direction = sums.direction / obj_den * scale
    total = cfg.seg_weight * seg + cfg.offset_weight * off + cfg.direction_weight * direction
    return LossParts(total=total, seg=seg, offset=off, direction=direction)
