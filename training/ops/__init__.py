"""Neighbour operations on batches of concatenated point clouds (`offset` style), CPU and CUDA.

    knn / ball_query      k nearest neighbours within each sample (cKDTree on CPU, torch elsewhere)
    grid_pool             voxel pooling per sample (one torch.unique), scatter_max / scatter_mean
    interpolation_weights inverse-distance weights of the 3 nearest coarse points, `interpolate`

No operation ever pairs points of different samples of a batch.
"""

from training.ops.grid import GridPooling, grid_pool, scatter_max, scatter_mean
from training.ops.interp import interpolate, interpolation_weights
from training.ops.knn import BACKENDS, ball_query, knn, resolve_backend
from training.ops.offsets import batch_index, bounds, check_offset, counts_of, segment_mean, starts_of

__all__ = [
    "BACKENDS",
    "GridPooling",
    "ball_query",
    "batch_index",
    "bounds",
    "check_offset",
    "counts_of",
    "grid_pool",
    "interpolate",
    "interpolation_weights",
    "knn",
    "resolve_backend",
    "scatter_max",
    "scatter_mean",
    "segment_mean",
    "starts_of",
]
