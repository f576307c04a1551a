"""Point Transformer (v1) building blocks on offset batches: attention, residual block, transitions.

Shapes: N points of a batch, C channels, k neighbours. `p` (N, 3) float32 metres, `x` (N, C),
`idx` (N, k) int64 rows of the same level (from `training.ops.knn`, computed once per level and
shared by every block of that level).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from training.models.norm import apply_norm, make_norm
from training.ops import GridPooling, scatter_max, segment_mean
from training.ops.offsets import batch_index


class PointTransformerLayer(nn.Module):
    """Vector self-attention over the k nearest neighbours (Zhao et al., 2021).

        delta_ij = MLP_pos((p_i - p_j) / pos_scale)
        w_ij     = softmax_j( gamma( phi(x_i) - psi(x_j) + delta_ij ) )     per channel (group)
        y_i      = sum_j w_ij * (alpha(x_j) + delta_ij)

    `gamma` maps C -> C / share_planes; each attention weight is shared by `share_planes`
    channels (`channel = g * C/share + c`, weight index c), as in the reference implementation.
    """

    def __init__(self, channels: int, share_planes: int, norm: str, pos_scale: float) -> None:
        super().__init__()
        c, mid = channels, channels // share_planes
        self.share, self.pos_scale = share_planes, float(pos_scale)
        self.phi, self.psi, self.alpha = nn.Linear(c, c), nn.Linear(c, c), nn.Linear(c, c)
        self.pos1, self.pos_norm, self.pos2 = nn.Linear(3, 3), make_norm(norm, 3), nn.Linear(3, c)
        self.w_norm1, self.w1 = make_norm(norm, c), nn.Linear(c, mid)
        self.w_norm2, self.w2 = make_norm(norm, mid), nn.Linear(mid, mid)

    def forward(self, x: torch.Tensor, p: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        n, k = idx.shape
        c = x.shape[1]
        flat = idx.reshape(-1)
        q, key, val = self.phi(x), self.psi(x), self.alpha(x)
        # pos1 is linear, so pos1(p_i - p_j) = A p_i - A p_j + b: one (N, 3) product instead of (N*k, 3)
        pa = F.linear((p / self.pos_scale).to(x.dtype), self.pos1.weight)
        rel = (pa[:, None, :] - pa.index_select(0, flat).view(n, k, 3)) + self.pos1.bias
        h = F.relu(apply_norm(self.pos_norm, rel))
        delta = self.pos2(h)  # (N, k, C)
        w = torch.sub(q[:, None, :], key.index_select(0, flat).view(n, k, c))
        w.add_(delta)  # sub saves nothing for backward: in place is safe
        w = self.w1(F.relu_(apply_norm(self.w_norm1, w)))
        w = self.w2(F.relu_(apply_norm(self.w_norm2, w)))  # (N, k, C/share)
        w = torch.softmax(w, dim=1)
        v = val.index_select(0, flat).view(n, k, c)
        v.add_(delta)  # index_select saves only the index: in place is safe
        v = v.view(n, k, self.share, c // self.share)
        return (v * w[:, :, None, :]).sum(dim=1).reshape(n, c)


class PointTransformerBlock(nn.Module):
    """Residual bottleneck: linear-norm-relu, attention-norm-relu, linear-norm, + identity, relu."""

    def __init__(self, channels: int, share_planes: int, norm: str, pos_scale: float) -> None:
        super().__init__()
        self.lin1, self.norm1 = nn.Linear(channels, channels, bias=False), make_norm(norm, channels)
        self.attn, self.norm2 = PointTransformerLayer(channels, share_planes, norm, pos_scale), make_norm(norm, channels)
        self.lin3, self.norm3 = nn.Linear(channels, channels, bias=False), make_norm(norm, channels)

    def forward(self, x: torch.Tensor, p: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.norm1(self.lin1(x)))
        y = F.relu(self.norm2(self.attn(y, p, idx)))
        y = self.norm3(self.lin3(y))
        return F.relu(x + y)


class LinearNormReLU(nn.Sequential):
    def __init__(self, cin: int, cout: int, norm: str) -> None:
        super().__init__(nn.Linear(cin, cout, bias=False), make_norm(norm, cout), nn.ReLU())


class GridTransitionDown(nn.Module):
    """Grid pooling: Linear on [x_j, (p_j - c_v) / size] -> norm -> relu, then max over each voxel v.

    Stands in for PTv1's FPS + kNN + max-pool: every voxel of edge `size` keeps one point at the mean
    of its members, and the voxel's feature is the channel-wise max over its members.
    """

    def __init__(self, cin: int, cout: int, size: float, norm: str) -> None:
        super().__init__()
        self.size = float(size)
        self.mlp = LinearNormReLU(cin + 3, cout, norm)

    def forward(self, x: torch.Tensor, p: torch.Tensor, pool: GridPooling) -> torch.Tensor:
        rel = ((p - pool.coord[pool.cluster]) / self.size).to(x.dtype)
        h = self.mlp(torch.cat([x, rel], dim=1))
        return scatter_max(h, pool.cluster, pool.coord.shape[0])


class TransitionUp(nn.Module):
    """Skip linear on the fine features + 3-NN inverse-distance interpolation of the coarse ones."""

    def __init__(self, c_coarse: int, c_fine: int, norm: str) -> None:
        super().__init__()
        self.skip = LinearNormReLU(c_fine, c_fine, norm)
        self.coarse = LinearNormReLU(c_coarse, c_fine, norm)

    def forward(self, x_coarse: torch.Tensor, x_fine: torch.Tensor, idx: torch.Tensor,
                weight: torch.Tensor) -> torch.Tensor:
        h = self.coarse(x_coarse)
        return self.skip(x_fine) + (h[idx] * weight.to(h.dtype)[:, :, None]).sum(dim=1)


class GlobalContext(nn.Module):
    """PTv1's deepest decoder entry: concatenate each point with its sample's mean feature."""

    def __init__(self, channels: int, norm: str) -> None:
        super().__init__()
        self.mean_fc = nn.Sequential(nn.Linear(channels, channels), nn.ReLU())
        self.mlp = LinearNormReLU(2 * channels, channels, norm)

    def forward(self, x: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
        g = self.mean_fc(segment_mean(x, offset))
        return self.mlp(torch.cat([x, g[batch_index(offset)]], dim=1))
