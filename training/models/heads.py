"""The two branches on the decoder feature F: semantic logits and the offset to the instance centre."""

from __future__ import annotations

import torch
from torch import nn

from training.models.layers import LinearNormReLU


class SemanticHead(nn.Module):
    """MLP -> (N, num_classes) logits (softmax is left to the loss / the caller)."""

    def __init__(self, channels: int, num_classes: int, norm: str) -> None:
        super().__init__()
        self.mlp = nn.Sequential(LinearNormReLU(channels, channels, norm), nn.Linear(channels, num_classes))

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        return self.mlp(feat)


class OffsetHead(nn.Module):
    """2-layer MLP -> (N, 3) shift (metres) from each point towards its instance's centroid."""

    def __init__(self, channels: int, norm: str) -> None:
        super().__init__()
        self.mlp = nn.Sequential(LinearNormReLU(channels, channels, norm), nn.Linear(channels, 3))

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        return self.mlp(feat)
