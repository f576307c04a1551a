"""MNFS: multi-scale neighbourhood feature sampling with density-adaptive scale weights.

Where it sits. MNFS runs once, at the backbone's first transition-down (stage 0 -> stage 1). The
"sampled points" are the stage-1 points of the grid-pooling transition (one per occupied voxel
of `grid_sizes[0]`, 8 mm by default) - they take the place of the FPS subset of the paper, because
grid pooling costs milliseconds on a CPU where FPS over 60k points costs seconds. Its inputs are
the stage-0 points `p0` and their features after the stage-0 attention blocks `x0` (C0 channels);
its output, one feature of `channels` per stage-1 point, is concatenated to the transition-down
output and fused by Linear-norm-ReLU back to the stage-1 width before the stage-1 blocks:

    x1 = TD(x0)                       (N1, C1)
    m, w = MNFS(p0, x0, p1)           (N1, D), (N1, S)
    x1 = ReLU(norm(Linear([x1, m])))  (N1, C1)      only when model.mnfs is true

From there the skip connections of the decoder carry it to every point.

Scales. Scale s has a ball radius r_s (0.02 / 0.04 / 0.08 m by default, the paper's r = 0.08 m
being the largest) and k_s points. So that a ball of 8 cm is covered and not only its 16 nearest
points on a 4 mm grid, scale s groups on the stage-0 points grid-pooled to voxels of
r_s / points_per_radius (features max-pooled per voxel): about `points_per_radius` points per
radius on a surface. For each sampled point the k_s nearest pooled points within r_s (slots beyond
r_s repeat the nearest point, as PointNet++'s ball query pads) are encoded by one MLP shared by
all scales (Linear-norm-ReLU-Linear-norm-ReLU, one normalisation batch over all scales) on
[(p_j - p_i) / r_s, x_j] (relative position in units of the radius) and max-pooled: f_s (N1, D).

Density branch. Per sampled point and scale: the fraction of the k_s slots inside the ball, and
the mean and standard deviation of the neighbour distances / r_s; plus log(1 + the number of
stage-0 points merged into the sampled point). A small MLP maps these 3S + 1 statistics to S
logits; their softmax w (N1, S) mixes the scales, m = sum_s w_s f_s, so the effective scale
follows the local density (sparse background vs dense small objects).

Cost at 60k input points (15k sampled points, 3 x 16 neighbours, D = 32): it adds about 0.5-0.8 s
to the 1.5 s forward pass of the backbone on one CPU core (benchmarks/bench_model.py).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from training.models.layers import LinearNormReLU
from training.models.norm import make_norm
from training.ops import ball_query, grid_pool, scatter_max


class MNFS(nn.Module):
    """Multi-scale grouping around sampled points with softmax scale weights from density statistics."""

    def __init__(self, in_channels: int, channels: int, radii: tuple[float, ...], neighbours: tuple[int, ...],
                 points_per_radius: float, norm: str, knn_backend: str = "auto") -> None:
        super().__init__()
        if len(radii) != len(neighbours) or not radii:
            raise ValueError("MNFS needs one neighbour count per radius")
        self.radii = tuple(float(r) for r in radii)
        self.neighbours = tuple(int(k) for k in neighbours)
        self.points_per_radius = float(points_per_radius)
        self.backend = knn_backend
        self.channels = channels
        # shared MLP on [(p_j - p_i) / r, x_j]; its first linear is applied per point before grouping
        self.lin1 = nn.Linear(3 + in_channels, channels, bias=False)
        self.norm1, self.lin2, self.norm2 = make_norm(norm, channels), nn.Linear(channels, channels, bias=False), \
            make_norm(norm, channels)
        s = len(self.radii)
        self.density = nn.Sequential(nn.Linear(3 * s + 1, 16), nn.ReLU(), nn.Linear(16, s))

    def forward(self, p0: torch.Tensor, o0: torch.Tensor, x0: torch.Tensor, p1: torch.Tensor, o1: torch.Tensor,
                counts1: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(m (N1, D) fused multi-scale feature, w (N1, S) scale weights, rows sum to 1).

        p0 (N0, 3), o0 (B,), x0 (N0, C0): stage-0 points, offsets and features; p1 (N1, 3), o1 (B,):
        the sampled points; counts1 (N1,): stage-0 points merged into each sampled point.

        Grouping follows PointNet++'s ball query: slots beyond the radius repeat the nearest point
        (which never changes a max), so every scale is a dense (N1, k, D) block. Because the first
        layer is linear, W [(p_j - p_i) / r, x_j] = (W_x x_j + W_p p_j / r) - W_p p_i / r is computed
        per source and per sampled point and only then gathered.
        """
        n1 = p1.shape[0]
        w_p, w_x = self.lin1.weight[:, :3], self.lin1.weight[:, 3:]
        origin = p1.mean(dim=0, keepdim=True).detach() if n1 else p1.new_zeros(1, 3)
        groups, stats = [], []
        for r, k in zip(self.radii, self.neighbours, strict=True):
            pool = grid_pool(p0, o0, r / self.points_per_radius)
            src_x = scatter_max(x0, pool.cluster, pool.coord.shape[0])
            idx, dist, valid = ball_query(p1, o1, pool.coord, pool.offset, r, k, backend=self.backend)
            idx = torch.where(valid, idx, idx[:, :1])
            src = F.linear(src_x, w_x) + F.linear(((pool.coord - origin) / r).to(x0.dtype), w_p)
            ctr = F.linear(((p1 - origin) / r).to(x0.dtype), w_p)
            groups.append(src.index_select(0, idx.reshape(-1)).view(n1, k, -1) - ctr[:, None, :])
            cnt = valid.sum(dim=1).to(p1.dtype)
            d = torch.where(valid, dist.to(p1.dtype), torch.zeros_like(p1[:, :1])) / r
            mean = d.sum(dim=1) / cnt.clamp(min=1)
            var = (torch.where(valid, d - mean[:, None], torch.zeros_like(d)) ** 2).sum(dim=1) / cnt.clamp(min=1)
            stats += [cnt / k, mean, var.sqrt()]
        rows = torch.cat([g.reshape(-1, self.channels) for g in groups], dim=0)  # one norm batch for all scales
        h = F.relu_(self.norm1(rows))
        h = F.relu_(self.norm2(self.lin2(h)))
        chunks = torch.split(h, [n1 * k for k in self.neighbours], dim=0)  # split: no full-size zero grads
        feats = [c.view(n1, k, self.channels).amax(dim=1) for c, k in zip(chunks, self.neighbours, strict=True)]
        stats.append(torch.log1p(counts1.to(p1.dtype)) / math.log(2.0))
        w = torch.softmax(self.density(torch.stack(stats, dim=1).to(x0.dtype)), dim=1)
        m = (torch.stack(feats, dim=1) * w[:, :, None]).sum(dim=1)
        return m, w


class MNFSFusion(nn.Module):
    """[transition-down output, MNFS feature] -> Linear-norm-ReLU -> stage-1 width."""

    def __init__(self, c_stage: int, c_mnfs: int, norm: str) -> None:
        super().__init__()
        self.mlp = LinearNormReLU(c_stage + c_mnfs, c_stage, norm)

    def forward(self, x: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([x, m], dim=1))
