"""Bounded-memory neighbourhood graphs for clustering: cell merging, k-nearest queries, components.

Offset-shifted points collapse toward their instance centre (with ground-truth offsets, exactly
onto it), so a plain radius query would return whole instances per point (O(N^2) pairs) and a
k-d tree over thousands of identical points degenerates. Both problems go away by first merging the
points of each class that fall into one tiny cubic cell (`DEFAULT_CELL`, 0.25 mm) into one weighted
*node*; nodes are then linked to at most `max_neighbours` nearest nodes of the same class within
the radius (memory O(nodes * max_neighbours), never O(N^2)).

Exactness: every point lies within one cell diagonal (sqrt(3) * cell, 0.43 mm by default) of its
node's centroid, so the node graph is the points' radius graph up to twice that tolerance on the
radius; the cap of `max_neighbours` can drop edges inside dense regions, which keeps the
components (region growing) unchanged in practice because dense regions stay linked through their
nearest neighbours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

#: Edge of the merging cells (metres).
DEFAULT_CELL = 0.00025


@dataclass(frozen=True, eq=False)
class Nodes:
    """Points merged per (class, cell).

    Attributes:
        xyz: (V, 3) float64 node centroids, metres.
        group: (V,) int64 class of each node.
        weight: (V,) int64 number of points per node.
        of_point: (n,) int64 node of each input point.
    """

    xyz: np.ndarray
    group: np.ndarray
    weight: np.ndarray
    of_point: np.ndarray

    def __len__(self) -> int:
        return len(self.weight)


def merge_cells(xyz: np.ndarray, group: np.ndarray, cell: float) -> Nodes:
    """Merge points of the same `group` that share a cubic cell of edge `cell` metres."""
    xyz = np.asarray(xyz, np.float64)
    group = np.asarray(group, np.int64)
    n = len(xyz)
    if n == 0:
        z = np.zeros(0, np.int64)
        return Nodes(np.zeros((0, 3)), z, z, z)
    grid = np.floor((xyz - xyz.min(axis=0)) / cell).astype(np.int64)
    dims = grid.max(axis=0) + 1
    g_uniq, g_idx = np.unique(group, return_inverse=True)
    total = float(len(g_uniq)) * float(dims[0]) * float(dims[1]) * float(dims[2])
    if total < 2.0**62:
        key = ((g_idx * dims[0] + grid[:, 0]) * dims[1] + grid[:, 1]) * dims[2] + grid[:, 2]
        _, of_point = np.unique(key, return_inverse=True)
    else:  # a huge extent at a tiny cell: fall back to row-wise uniqueness
        rows = np.column_stack([g_idx, grid])
        _, of_point = np.unique(rows, axis=0, return_inverse=True)
    of_point = of_point.reshape(-1).astype(np.int64)
    v = int(of_point.max()) + 1
    weight = np.bincount(of_point, minlength=v).astype(np.int64)
    centre = (
        np.stack([np.bincount(of_point, xyz[:, a], minlength=v) for a in range(3)], axis=1) / weight[:, None]
    )
    node_group = np.empty(v, np.int64)
    node_group[of_point] = group
    return Nodes(centre, node_group, weight, of_point)


def separated(xyz: np.ndarray, group: np.ndarray, gap: float) -> np.ndarray:
    """Coordinates with each group moved along x so that different groups are > `gap` apart."""
    if len(xyz) == 0:
        return np.asarray(xyz, np.float64)
    span = float(np.ptp(xyz[:, 0])) + 4.0 * gap + 1.0
    out = np.array(xyz, np.float64)
    _, g_idx = np.unique(group, return_inverse=True)
    out[:, 0] += g_idx.reshape(-1) * span
    return out


@dataclass(frozen=True, eq=False)
class Neighbours:
    """Up to k nearest nodes within a radius, per node (self excluded).

    Attributes:
        dist: (V, k) float64 distances, ascending per row; inf where there is no neighbour.
        index: (V, k) int64 neighbour node; V (one past the last node) where dist is inf.
    """

    dist: np.ndarray
    index: np.ndarray

    def valid(self) -> np.ndarray:
        return np.isfinite(self.dist)


def node_neighbours(nodes: Nodes, radius: float, max_neighbours: int) -> Neighbours:
    """The `max_neighbours` nearest nodes of the same group within `radius` of every node."""
    v = len(nodes)
    k = max(1, min(int(max_neighbours), v - 1))
    if v <= 1:
        return Neighbours(np.full((v, k), np.inf), np.full((v, k), v, np.int64))
    pos = separated(nodes.xyz, nodes.group, radius)
    tree = cKDTree(pos)
    dist, index = tree.query(pos, k=k + 1, distance_upper_bound=radius)
    dist = np.asarray(dist, np.float64).reshape(v, k + 1)
    index = np.asarray(index, np.int64).reshape(v, k + 1)
    if np.array_equal(index[:, 0], np.arange(v)):  # the usual case: self comes first
        return Neighbours(dist[:, 1:], np.where(np.isfinite(dist[:, 1:]), index[:, 1:], v))
    own = index == np.arange(v)[:, None]
    # drop self (normally column 0, but equal-distance ties may reorder); keep k columns
    dist = np.where(own, np.inf, dist)
    index = np.where(own, v, index)
    order = np.argsort(dist, axis=1, kind="stable")[:, :k]
    return Neighbours(np.take_along_axis(dist, order, 1), np.take_along_axis(index, order, 1))


def components(num_nodes: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """(V,) int64 connected-component label of each node for the undirected edges (rows, cols)."""
    if num_nodes == 0:
        return np.zeros(0, np.int64)
    graph = sparse.coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(num_nodes, num_nodes))
    _, labels = connected_components(graph.tocsr(), directed=False)
    return labels.astype(np.int64)


def radius_components(
    xyz: np.ndarray, group: np.ndarray, radius: float, max_neighbours: int = 12, cell: float = DEFAULT_CELL
) -> np.ndarray:
    """(n,) int64 component of each point in the radius graph of same-group points (BFS region growing).

    Two points of one group are linked when they are within `radius` (up to the cell tolerance of
    the module docstring); components are numbered in order of their smallest point index.
    """
    n = len(xyz)
    if n == 0:
        return np.zeros(0, np.int64)
    nodes = merge_cells(xyz, group, min(cell, radius / (2.0 * math.sqrt(3.0))))
    nb = node_neighbours(nodes, radius, max_neighbours)
    ok = nb.valid()
    rows = np.broadcast_to(np.arange(len(nodes))[:, None], ok.shape)[ok]
    labels = components(len(nodes), rows, nb.index[ok])[nodes.of_point]
    return renumber_by_first_point(labels)


def renumber_by_first_point(labels: np.ndarray) -> np.ndarray:
    """Relabel clusters 0..C-1 in order of their smallest point index (-1 stays -1); deterministic ids."""
    labels = np.asarray(labels, np.int64)
    valid = labels >= 0
    if not valid.any():
        return labels.copy()
    uniq, first = np.unique(labels[valid], return_index=True)
    rank = np.empty(len(uniq), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(uniq))
    out = np.full(len(labels), -1, np.int64)
    out[valid] = rank[np.searchsorted(uniq, labels[valid])]
    return out
