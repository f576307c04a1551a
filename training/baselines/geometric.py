"""Geometric baseline for class-agnostic tabletop objects: support-plane removal + Euclidean clustering.

No learning, deterministic (no random choice at all). Input: a levelled cloud (metres, z up, horizontal
support surfaces horizontal: a generated scene, a `tabletop fuse` output, or a single frame levelled by
`loaders.rgbd.frame`). Steps:

1. Voxel sample at `voxel` (first point per cell, `inverse` maps back to every point).
2. Horizontal surfaces: heights (bins of `bin` m) holding at least `min_plane_share` of the sample are
   plane candidates, each refined to the median height of the points within `plane_distance`; candidates
   closer than `merge` are one surface. The support is the largest surface at least `min_table_height`
   above the lowest one (a table above the floor); when there is none, the lowest (a table top alone).
3. Support footprint: the 2D convex hull of the largest connected patch (squares of `support_radius`) of the
   support plane's inliers (other patches are walls or furniture crossing the table's height; objects
   occlude the table behind them, so the hull, not the visible table, bounds the objects).
4. Object points: inside the footprint (grown by `footprint_margin`), higher than `plane_distance` above the
   support and lower than `max_object_height` above it.
5. Euclidean clustering: connected components of object voxels closer than `cluster_radius`; components
   of fewer than `min_points` voxels are dropped. Instances are numbered by decreasing size; the score of
   an instance is its voxel count / (voxel count + 100) (larger segments first in AP's ranking).

Output: `training.inference.segment.SceneOutput` with the `objects` label map's raw ids (object 41,
background 1 as the `objects` model writes them).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from toolkit.errors import ContractError

#: Raw ids written for object / background points: what the `objects` model decodes its two classes to.
OBJECT_ID = 41
BACKGROUND_ID = 1


@dataclass(frozen=True)
class GeometricSettings:
    """Attributes (metres unless said):
    voxel: sampling voxel.
    bin: height histogram bin for plane candidates.
    min_plane_share: a horizontal plane holds at least this share of the voxels.
    plane_distance: inlier distance to a plane; object points are higher than this above the support.
    merge: plane candidates closer than this in height are one surface.
    min_table_height: the support is at least this above the lowest surface (else the lowest is).
    footprint_margin: the support's convex hull is grown by this in the plane.
    support_radius: support-plane points in 8-connected squares of this size are one surface; the largest is the table.
    max_object_height: object points are lower than this above the support.
    cluster_radius: voxels closer than this belong to one instance.
    min_points: smallest instance, in voxels.
    """

    voxel: float = 0.005
    bin: float = 0.01
    min_plane_share: float = 0.03
    plane_distance: float = 0.012
    merge: float = 0.05
    min_table_height: float = 0.3
    footprint_margin: float = 0.02
    support_radius: float = 0.03
    max_object_height: float = 0.6
    cluster_radius: float = 0.015
    min_points: int = 30


def _voxel_first(xyz: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the first point of each occupied voxel, (N,) voxel index of each point)."""
    keys = np.floor(xyz / voxel).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return first, inverse.ravel()


def support_plane(z: np.ndarray, s: GeometricSettings) -> float | None:
    """The support surface's height (step 2 of the module docstring) of voxel heights z; None when no
    horizontal plane holds min_plane_share of them."""
    if len(z) == 0:
        return None
    lo, hi = float(z.min()), float(z.max())
    edges = np.arange(lo, hi + 2 * s.bin, s.bin)
    counts, _ = np.histogram(z, edges)
    need = max(1, int(np.ceil(s.min_plane_share * len(z))))
    surfaces: list[tuple[float, int]] = []  # (height, inliers)
    for i in np.argsort(-counts, kind="stable"):
        if counts[i] < need:
            break
        h = 0.5 * (edges[i] + edges[i + 1])
        near = np.abs(z - h) < s.plane_distance
        h = float(np.median(z[near]))
        n = int((np.abs(z - h) < s.plane_distance).sum())
        if any(abs(h - g) < s.merge for g, _ in surfaces):
            continue
        surfaces.append((h, n))
    if not surfaces:
        return None
    lowest = min(h for h, _ in surfaces)
    tables = [(n, h) for h, n in surfaces if h > lowest + s.min_table_height]
    return max(tables)[1] if tables else lowest


def _inside_hull(xy: np.ndarray, hull_pts: np.ndarray, margin: float) -> np.ndarray:
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(hull_pts)
    except (QhullError, ValueError):
        return np.zeros(len(xy), bool)
    eq = hull.equations  # a x + b y + c <= 0 inside, (a, b) unit
    return np.all(xy @ eq[:, :2].T + eq[:, 2] <= margin, axis=1)


def _largest_patch(xy: np.ndarray, cell: float) -> np.ndarray:
    """(M,) bool: the points of the largest 8-connected patch of occupied `cell`-sized squares."""
    from scipy.ndimage import label

    ij = np.floor((xy - xy.min(axis=0)) / cell).astype(np.int64)
    grid = np.zeros(tuple(ij.max(axis=0) + 1), bool)
    grid[ij[:, 0], ij[:, 1]] = True
    labels, _ = label(grid, structure=np.ones((3, 3), bool))
    lab = labels[ij[:, 0], ij[:, 1]]
    counts = np.bincount(lab)  # points per patch (label 0 is never a point's)
    counts[0] = 0
    return lab == int(np.argmax(counts))


def _components(pts: np.ndarray, radius: float) -> np.ndarray:
    """(M,) component label of each point (connected by distance < radius), labels 0..C-1."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(pts).query_pairs(radius, output_type="ndarray")
    m = len(pts)
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    return connected_components(graph, directed=False)[1]


def _support_frame(xyz: np.ndarray, s: GeometricSettings) -> tuple[np.ndarray, np.ndarray] | None:
    """((M,) height above the support, (M,) bool inside its grown footprint) of levelled (M, 3) points
    (steps 2-3 of the module docstring); None when no support plane is found."""
    h = support_plane(xyz[:, 2], s)
    if h is None:
        return None
    on_plane = np.flatnonzero(np.abs(xyz[:, 2] - h) < s.plane_distance)
    table = on_plane[_largest_patch(xyz[on_plane, :2], s.support_radius)]  # not walls crossing its height
    return xyz[:, 2] - h, _inside_hull(xyz[:, :2], xyz[table, :2], s.footprint_margin)


def object_region(xyz: np.ndarray, settings: GeometricSettings = GeometricSettings()) -> np.ndarray | None:
    """(M,) bool: the points of a levelled (M, 3) cloud (metres, z up; voxel-sampled for speed) that may
    belong to objects on the support (steps 2-4 of the module docstring: inside the support's footprint,
    between `plane_distance` and `max_object_height` above it); None when no support plane is found."""
    s = settings
    frame = _support_frame(xyz, s)
    if frame is None:
        return None
    rel, inside = frame
    return inside & (rel > s.plane_distance) & (rel < s.max_object_height)


def _size_scores(sizes: np.ndarray) -> np.ndarray:
    return np.asarray([n / (n + 100.0) for n in sizes], np.float32)


def bridge_instances(coord: np.ndarray, geometric, through: np.ndarray,
                     settings: GeometricSettings = GeometricSettings(), floor: float = 0.004):
    """`geometric` (segment_geometric's SceneOutput of the levelled (N, 3) cloud `coord`, metres) with the
    instances joined that points of `through` ((N,) bool, e.g. a learned model's object points) connect
    through the support band: inside the footprint, between `floor` and `plane_distance` above the support,
    the rows segment_geometric cuts away with the table. Seen from above, the walls of a bowl, a pot or a
    dish are often joined only by their bottom rows; separate objects are as far apart there as above.
    Connectivity as segment_geometric's (`cluster_radius` on its `voxel` sample); instance masks are
    unchanged (band points are not added), ids renumbered by decreasing size with its size scores.
    Returns `geometric` itself when nothing joins."""
    s = settings
    xyz = np.asarray(coord, np.float64)
    gi = np.asarray(geometric.instance, np.int64)
    through = np.asarray(through, bool)
    if through.shape != gi.shape or xyz.shape != (len(gi), 3):
        raise ContractError(f"bridge_instances: coord {xyz.shape}, instance {gi.shape} and through "
                            f"{through.shape} must describe the same N points")
    k = int(gi.max(initial=0))
    if k < 2:
        return geometric
    first, inverse = _voxel_first(xyz, s.voxel)
    vox = xyz[first]
    frame = _support_frame(vox, s)
    if frame is None:
        return geometric
    rel, inside = frame
    # a voxel's instance: that of its first point (as segment_geometric labels whole voxels)
    vi = gi[first]
    carrier = np.zeros(len(vox), bool)
    np.logical_or.at(carrier, inverse, through)
    band = inside & (rel > floor) & (rel <= s.plane_distance) & (vi == 0) & carrier
    sel = np.flatnonzero((vi > 0) | band)
    comp = _components(vox[sel], s.cluster_radius)
    group = np.full(k + 1, -1, np.int64)
    owner = vi[sel]
    group[owner[owner > 0]] = comp[owner > 0]  # an instance's voxels all lie in one component (it only grows)
    if len(np.unique(group[1:])) == k:
        return geometric
    sizes = np.bincount(vi, minlength=k + 1)[1:]  # voxels per instance
    merged: dict[int, list[int]] = {}
    for i in range(1, k + 1):
        merged.setdefault(int(group[i]), []).append(i)
    totals = {g: int(sum(sizes[i - 1] for i in members)) for g, members in merged.items()}
    order = sorted(merged, key=lambda g: (-totals[g], min(merged[g])))
    new_id = np.zeros(k + 1, np.int64)
    for n, g in enumerate(order, start=1):
        new_id[merged[g]] = n
    return dataclasses.replace(geometric, instance=new_id[gi], scores=_size_scores([totals[g] for g in order]),
                               classes=np.full(len(order), OBJECT_ID, np.int64))


def segment_geometric(coord: np.ndarray, settings: GeometricSettings = GeometricSettings()):
    """Class-agnostic instances of a levelled (N, 3) cloud (metres, z up); a SceneOutput (module docstring)."""
    from training.inference.segment import SceneOutput

    s = settings
    xyz = np.asarray(coord, np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or len(xyz) == 0:
        raise ContractError(f"segment_geometric: coord must be (N, 3) with N > 0, got {xyz.shape}")
    first, inverse = _voxel_first(xyz, s.voxel)
    vox = xyz[first]
    inst_vox = np.zeros(len(vox), np.int64)
    scores = np.zeros(0, np.float32)
    region = object_region(vox, s)
    if region is not None:
        obj = np.flatnonzero(region)
        if len(obj):
            comp = _components(vox[obj], s.cluster_radius)
            sizes = np.bincount(comp)
            keep = [c for c in np.argsort(-sizes, kind="stable") if sizes[c] >= s.min_points]
            for k, c in enumerate(keep, start=1):
                inst_vox[obj[comp == c]] = k
            scores = _size_scores(sizes[keep])
    semantic_vox = np.where(inst_vox > 0, OBJECT_ID, BACKGROUND_ID).astype(np.int64)
    return SceneOutput(
        semantic=semantic_vox[inverse],
        instance=inst_vox[inverse],
        scores=scores,
        classes=np.full(len(scores), OBJECT_ID, np.int64),
        num_voxels=len(vox),
    )


@dataclass(frozen=True)
class GeometricSegmenter:
    """The baseline with `Segmenter.predict`'s signature (colour unused), for `tabletop segment --model geometric`."""

    settings: GeometricSettings = GeometricSettings()

    def predict(self, coord: np.ndarray, color: np.ndarray | None = None):
        return segment_geometric(coord, self.settings)
