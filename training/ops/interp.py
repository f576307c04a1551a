"""Inverse-distance interpolation from a coarse point set to a fine one (the transition-up)."""

from __future__ import annotations

import torch

from training.ops.knn import knn


def interpolation_weights(coarse: torch.Tensor, coarse_offset: torch.Tensor, fine: torch.Tensor,
                          fine_offset: torch.Tensor, k: int = 3,
                          backend: str = "auto") -> tuple[torch.Tensor, torch.Tensor]:
    """(idx (M, k), weight (M, k)): the k nearest coarse points of each fine point, weights 1/d normalised.

    A fine point that coincides with a coarse one takes that point's value (weight 1); missing
    neighbours (a coarse sample with fewer than k points) get weight 0.
    """
    idx, dist = knn(fine, fine_offset, coarse, coarse_offset, k, backend=backend)
    w = 1.0 / (dist + 1e-8)
    w = w / w.sum(dim=1, keepdim=True)
    return idx, w


def interpolate(feat: torch.Tensor, idx: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """(M, C) sum_j weight[:, j] * feat[idx[:, j]] for coarse features `feat` (N, C)."""
    return (feat[idx] * weight.to(feat.dtype)[:, :, None]).sum(dim=1)
