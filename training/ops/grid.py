"""Grid (voxel) pooling within each sample: the transition-down of the backbone and MNFS's coarse sets.

`grid_pool(coord, offset, size)` assigns every point to the voxel of edge `size` (metres) that holds
it, voxels counted from each sample's own minimum corner, and returns one pooled point per
occupied voxel: its coordinate is the mean of its members. Voxels are keyed by (sample, voxel) in one
int64 key and found with one `torch.unique`; pooled points come out sorted by that key, so they stay
grouped by sample and the pooled batch has its own `offset`. Features are reduced with
`scatter_max` / `scatter_mean` (`Tensor.scatter_reduce` / `index_add_`), no Python loop over points.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from training.ops.offsets import batch_index, check_offset


@dataclass(frozen=True, eq=False)
class GridPooling:
    """Result of `grid_pool`.

    Attributes:
        cluster: (N,) int64 pooled point of every input point.
        coord: (M, 3) float mean coordinate of each voxel's members (metres).
        offset: (B,) int64 cumulative pooled counts per sample.
        counts: (M,) int64 number of input points in each voxel.
    """

    cluster: torch.Tensor
    coord: torch.Tensor
    offset: torch.Tensor
    counts: torch.Tensor


@torch.no_grad()
def grid_pool(coord: torch.Tensor, offset: torch.Tensor, size: float) -> GridPooling:
    """Pool `coord` (N, 3) of a batch into voxels of edge `size`; see the module docstring."""
    if size <= 0:
        raise ValueError(f"grid size must be > 0, got {size}")
    check_offset(offset, coord.shape[0])
    n, nb = coord.shape[0], offset.numel()
    b = batch_index(offset)
    c = coord.detach().to(torch.float64)
    lo = torch.full((nb, 3), float("inf"), dtype=torch.float64, device=coord.device)
    lo = lo.scatter_reduce(0, b[:, None].expand(-1, 3), c, "amin", include_self=True)
    grid = torch.floor((c - lo[b]) / size).to(torch.int64)
    dims = grid.amax(dim=0) + 1 if n else torch.ones(3, dtype=torch.int64, device=coord.device)
    span = int(dims[0]) * int(dims[1]) * int(dims[2])
    if float(span) * nb >= 2.0**62:
        raise ValueError(f"grid of {dims.tolist()} voxels x {nb} samples is too large for size {size}")
    key = ((b * dims[0] + grid[:, 0]) * dims[1] + grid[:, 1]) * dims[2] + grid[:, 2]
    uniq, cluster, counts = torch.unique(key, sorted=True, return_inverse=True, return_counts=True)
    m = uniq.numel()
    sums = torch.zeros((m, 3), dtype=torch.float64, device=coord.device).index_add_(0, cluster, c)
    pooled = (sums / counts[:, None].to(torch.float64)).to(coord.dtype)
    per_sample = torch.bincount(torch.div(uniq, span, rounding_mode="floor"), minlength=nb)
    return GridPooling(cluster=cluster, coord=pooled, offset=torch.cumsum(per_sample, 0), counts=counts)


def scatter_max(x: torch.Tensor, cluster: torch.Tensor, m: int) -> torch.Tensor:
    """(m, C) channel-wise max of the rows of `x` (N, C) in each cluster (every cluster non-empty)."""
    out = x.new_zeros((m, x.shape[1]))
    return out.scatter_reduce(0, cluster[:, None].expand(-1, x.shape[1]), x, "amax", include_self=False)


def scatter_mean(x: torch.Tensor, cluster: torch.Tensor, counts: torch.Tensor) -> torch.Tensor:
    """(m, C) mean of the rows of `x` (N, C) in each cluster, `counts` (m,) members per cluster."""
    out = x.new_zeros((counts.numel(), x.shape[1])).index_add_(0, cluster, x)
    return out / counts.clamp(min=1).to(x.dtype)[:, None]
