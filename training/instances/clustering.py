"""Clustering of predicted object points into candidate instances.

Two methods, both on CPU with bounded memory (see `graph.py`), both joining only points of the same
predicted class:

`boundary` (the paper's clustering): the points are shifted by their predicted offsets toward their
instance centres. For every class, the distance at which instances separate (the "watershed" of
the instance boundaries) is estimated from the nearest-neighbour distances of the shifted points:
each point's density radius `d_k` is the distance within which it has `boundary_k` shifted points
of its class, and the class's boundary distance is
`tau = clip(boundary_scale * quantile(d_k, boundary_quantile), radius_min, radius_max)`. Points with
`d_k <= tau` are *core* points (dense, inside an instance); core points within `tau` of each other
are grown into regions (BFS = connected components), and each remaining point joins the region of
its nearest core point within `tau` or stays unassigned. Sparse points between two shifted
instances are therefore never bridges, so touching objects stay apart even when their shifted
clouds have tails.

`dual` (PointGroup's dual-set clustering): BFS region growing with a fixed radius twice, once on
the original coordinates (`original_radius`) and once on the shifted ones (`shifted_radius`); the
union of both sets is returned (they overlap; ScoreNet and NMS choose between them).

Clusters with fewer than `min_points` points are dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from toolkit.config import check, in_range, positive
from toolkit.errors import ConfigError, ContractError
from training.instances.graph import (
    DEFAULT_CELL,
    components,
    merge_cells,
    node_neighbours,
    radius_components,
    renumber_by_first_point,
)
from training.instances.proposals import (
    SOURCE_BOUNDARY,
    SOURCE_ORIGINAL,
    SOURCE_SHIFTED,
    Proposals,
)


@dataclass(frozen=True)
class ClusterConfig:
    """Clustering settings (lengths in metres).

    Attributes:
        method: "boundary" (paper) or "dual" (PointGroup).
        min_points: smallest cluster kept.
        boundary_k: points (of the class, shifted) that must lie within a point's density radius.
        boundary_quantile: quantile of the per-point density radii used for the class boundary.
        boundary_scale: factor on that quantile.
        radius_min, radius_max: clamp of the boundary distance.
        original_radius: dual-set linking radius on the original coordinates.
        shifted_radius: dual-set linking radius on the shifted coordinates.
        max_neighbours: neighbours examined per graph node (bounds memory and time).
        merge_cell: edge of the cells whose points merge into one graph node (see graph.py).
        class_agnostic: cluster all object points together, whatever their predicted class, and give each
            cluster the majority class of its points; an object whose points the network splits between
            classes then stays one instance (otherwise clusters never cross a class).
    """

    method: Literal["boundary", "dual"] = "boundary"
    min_points: int = field(default=50, metadata=in_range(1, 10_000_000))
    boundary_k: int = field(default=8, metadata=in_range(1, 1000))
    boundary_quantile: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    boundary_scale: float = field(default=2.0, metadata=positive())
    radius_min: float = field(default=0.003, metadata=positive())
    radius_max: float = field(default=0.02, metadata=positive())
    original_radius: float = field(default=0.006, metadata=positive())
    shifted_radius: float = field(default=0.012, metadata=positive())
    max_neighbours: int = field(
        default=12, metadata=check(lambda v: 4 <= v <= 1024, "an integer in [4, 1024]")
    )
    merge_cell: float = field(default=DEFAULT_CELL, metadata=positive())
    class_agnostic: bool = False

    def validate(self) -> None:
        if self.radius_min > self.radius_max:
            raise ConfigError(
                f"config: clustering.radius_min = {self.radius_min} must be <= "
                f"clustering.radius_max = {self.radius_max}"
            )


def _check_inputs(
    coord: np.ndarray, point_class: np.ndarray, offset: np.ndarray | None
) -> tuple[np.ndarray, ...]:
    coord = np.asarray(coord, np.float64)
    if coord.ndim != 2 or coord.shape[1] != 3:
        raise ContractError(f"coord must have shape (N, 3), got {coord.shape}")
    n = len(coord)
    point_class = np.asarray(point_class, np.int64).reshape(-1)
    if len(point_class) != n:
        raise ContractError(f"point class has {len(point_class)} entries for {n} points")
    if offset is None:
        offset = np.zeros((n, 3))
    offset = np.asarray(offset, np.float64)
    if offset.shape != (n, 3):
        raise ContractError(f"offset must have shape ({n}, 3), got {offset.shape}")
    if not (np.isfinite(coord).all() and np.isfinite(offset).all()):
        raise ContractError("coord and offset must be finite")
    return coord, point_class, offset


def density_radius(
    nodes_weight: np.ndarray, self_weight: np.ndarray, dist: np.ndarray, index: np.ndarray, k: int
) -> np.ndarray:
    """Per node: the smallest neighbour distance at which >= k points (own node included) are reached.

    `dist`/`index` are the node's neighbours (ascending, inf = none); a node that holds k points
    itself has radius 0; one that never reaches k within its neighbour list has radius inf.
    """
    v = len(self_weight)
    w_nb = np.concatenate([nodes_weight, [0]])[index]
    cum = self_weight[:, None] + np.cumsum(w_nb, axis=1)
    reached = (cum >= k) & np.isfinite(dist)
    first = np.argmax(reached, axis=1)
    radius = np.where(reached.any(axis=1), dist[np.arange(v), first], np.inf)
    return np.where(self_weight >= k, 0.0, radius)


def weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    """The q-quantile of `values` with integer `weights` (lower value at a tie; inf allowed)."""
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    target = q * cum[-1]
    pos = int(np.searchsorted(cum, target, side="left"))
    return float(values[order][min(pos, len(order) - 1)])


@dataclass(frozen=True)
class BoundaryInfo:
    """What the boundary clustering estimated: per class (ascending) its boundary distance (m)."""

    classes: tuple[int, ...]
    tau: tuple[float, ...]


def cluster_boundary(
    coord: np.ndarray,
    point_class: np.ndarray,
    offset: np.ndarray | None,
    cfg: ClusterConfig = ClusterConfig(),
    return_info: bool = False,
):
    """Cluster labels (N,) int64 (-1 = none) by boundary estimation + region growing; see module doc.

    Args:
        coord: (N, 3) metres, the points to cluster (already restricted to object points).
        point_class: (N,) predicted class per point; clusters never mix classes.
        offset: (N, 3) metres, predicted shift of each point toward its instance centre (None = 0).
    """
    coord, point_class, offset = _check_inputs(coord, point_class, offset)
    n = len(coord)
    if n == 0:
        empty = np.zeros(0, np.int64)
        return (empty, BoundaryInfo((), ())) if return_info else empty
    shifted = coord + offset
    nodes = merge_cells(shifted, point_class, min(cfg.merge_cell, cfg.radius_min / (2.0 * math.sqrt(3.0))))
    v = len(nodes)
    nb = node_neighbours(nodes, cfg.radius_max, cfg.max_neighbours)
    d_k = density_radius(nodes.weight, nodes.weight, nb.dist, nb.index, cfg.boundary_k)

    classes = np.unique(nodes.group)
    tau_of_class = np.empty(len(classes))
    for i, c in enumerate(classes):
        sel = nodes.group == c
        q = weighted_quantile(d_k[sel], nodes.weight[sel], cfg.boundary_quantile)
        tau_of_class[i] = (
            np.clip(cfg.boundary_scale * q, cfg.radius_min, cfg.radius_max)
            if np.isfinite(q)
            else cfg.radius_max
        )
    tau = tau_of_class[np.searchsorted(classes, nodes.group)]
    core = d_k <= tau

    within = nb.valid() & (nb.dist <= tau[:, None])
    core_ext = np.concatenate([core, [False]])
    edge = within & core[:, None] & core_ext[nb.index]
    rows = np.broadcast_to(np.arange(v)[:, None], edge.shape)[edge]
    comp = components(v, rows, nb.index[edge])
    node_label = np.where(core, comp, -1)
    # border nodes: nearest core neighbour within tau (neighbours are sorted by distance)
    border = ~core
    if border.any():
        cand = within[border] & core_ext[nb.index[border]]
        has = cand.any(axis=1)
        first = np.argmax(cand, axis=1)
        target = nb.index[border][np.arange(int(border.sum())), first]
        node_label[np.flatnonzero(border)[has]] = comp[target[has]]
    labels = node_label[nodes.of_point]
    labels = _drop_small(labels, cfg.min_points)
    if return_info:
        return labels, BoundaryInfo(tuple(int(c) for c in classes), tuple(float(t) for t in tau_of_class))
    return labels


def _drop_small(labels: np.ndarray, min_points: int) -> np.ndarray:
    labels = np.asarray(labels, np.int64)
    valid = labels >= 0
    if valid.any():
        counts = np.bincount(labels[valid])
        small = counts[labels[valid]] < min_points
        lv = labels[valid]
        lv[small] = -1
        labels = labels.copy()
        labels[valid] = lv
    return renumber_by_first_point(labels)


def cluster_radius(
    xyz: np.ndarray,
    point_class: np.ndarray,
    radius: float,
    min_points: int,
    max_neighbours: int = 12,
    cell: float = DEFAULT_CELL,
) -> np.ndarray:
    """PointGroup's BFS: (N,) int64 labels of same-class radius-graph components (small ones -1)."""
    xyz, point_class, _ = _check_inputs(xyz, point_class, None)
    return _drop_small(radius_components(xyz, point_class, radius, max_neighbours, cell), min_points)


def cluster_points(
    coord: np.ndarray,
    point_class: np.ndarray,
    offset: np.ndarray | None,
    cfg: ClusterConfig = ClusterConfig(),
) -> Proposals:
    """Candidate instances of the given (object) points as Proposals over those N points.

    Args:
        coord: (N, 3) float metres.
        point_class: (N,) int predicted class of each point.
        offset: (N, 3) float metres predicted shift toward the instance centre (None: no shift).
    """
    coord, point_class, offset = _check_inputs(coord, point_class, offset)
    if cfg.method == "boundary":
        labels = cluster_boundary(coord, point_class, offset, cfg)
        return Proposals.from_labels(labels, point_class, SOURCE_BOUNDARY)
    if cfg.method == "dual":
        original = cluster_radius(
            coord, point_class, cfg.original_radius, cfg.min_points, cfg.max_neighbours, cfg.merge_cell
        )
        shifted = cluster_radius(
            coord + offset,
            point_class,
            cfg.shifted_radius,
            cfg.min_points,
            cfg.max_neighbours,
            cfg.merge_cell,
        )
        return Proposals.concat(
            [
                Proposals.from_labels(original, point_class, SOURCE_ORIGINAL),
                Proposals.from_labels(shifted, point_class, SOURCE_SHIFTED),
            ]
        )
    raise ConfigError(f"config: clustering.method = {cfg.method!r} is invalid: expected 'boundary' or 'dual'")
