"""Thin the fused background that labelling would only see thinned away, before labelling it.

A fused scene has a few hundred thousand points at 4 mm voxels, most of them table, floor and room,
and `resample_density` keeps one background point per `background_voxel` cell (8 mm by default)
after `crop_to_table`. Labelling every point (a closest-surface query each) is then mostly work for
points that are dropped. This module drops them first, with a result that is identical point for
point to labelling everything:

* A point is labelled an object point only when an object's surface lies within `max_distance` of
  it, so it lies inside that object's world box grown by `max_distance`. A background cell (of
  `background_voxel`, on the grid `resample_density` uses) whose whole box misses every grown
  object box therefore holds only background or ignored points (instance <= 0), whatever the
  labels turn out to be: a "far" cell.
* Of a far cell `crop_to_table` keeps the points inside the table's surroundings (a test on x, y, z
  alone for background points) and `resample_density` then keeps the one nearest the cell centre
  (`voxel_representatives`). Both only look at the cell's own points, so doing them here for the
  far cells picks the same point.

Points of the other ("near") cells are left as they are. The result keeps the input's order.
World frame, metres.
"""

from __future__ import annotations

import numpy as np

from scene_gen.fusion.density import voxel_representatives
from scene_gen.fusion.tsdf import FusedPoints
from toolkit.contracts import Scene


def object_boxes(scene: Scene) -> np.ndarray:
    """(K, 2, 3) float64 world axis-aligned boxes (min, max) of the scene's objects."""
    boxes = [(v.min(axis=0), v.max(axis=0)) for v in (e.world_vertices() for e in scene.objects)]
    return np.asarray(boxes, np.float64).reshape(-1, 2, 3)


def far_cells(xyz: np.ndarray, voxel: float, boxes: np.ndarray, grow: float) -> np.ndarray:
    """(N,) bool: point i's cell of size `voxel` (cells floor(xyz / voxel), as `voxel_representatives`)
    lies wholly outside every box of `boxes` (K, 2, 3) grown by `grow` metres."""
    far = np.ones(len(xyz), bool)
    if len(boxes) == 0 or len(xyz) == 0:
        return far
    cells = np.floor(xyz.astype(np.float64) / voxel)
    lo, hi = cells * voxel, (cells + 1.0) * voxel
    a, b = boxes[:, 0] - grow - 1e-9, boxes[:, 1] + grow + 1e-9  # a 1e-9 m guard: touching counts as near
    # only cells that meet the union of the grown boxes can meet one of them
    near_union = np.flatnonzero(np.all((hi >= a.min(axis=0)) & (lo <= b.max(axis=0)), axis=1))
    lo, hi = lo[near_union], hi[near_union]
    hit = np.zeros(len(near_union), bool)
    for box_lo, box_hi in zip(a, b, strict=True):
        hit |= np.all((hi >= box_lo) & (lo <= box_hi), axis=1)
    far[near_union[hit]] = False
    return far


def thin_far_background(points: FusedPoints, scene: Scene, max_distance: float, background_voxel: float,
                        crop_margin: float, crop_height: float = 1.2) -> FusedPoints:
    """`points` without the far-cell points that `crop_to_table(..., crop_margin)` followed by
    `resample_density` (background voxel `background_voxel`) would drop for any labels of `max_distance`
    (module docstring). background_voxel <= 0 returns `points` unchanged."""
    if background_voxel <= 0 or len(points.xyz) == 0:
        return points
    xyz = points.xyz
    far = far_cells(xyz, background_voxel, object_boxes(scene), max_distance)
    if not far.any():
        return points
    far_idx = np.flatnonzero(far)
    if crop_margin > 0:  # crop_to_table's test for background points
        hx = scene.table_top_size[0] / 2 + crop_margin
        hy = scene.table_top_size[1] / 2 + crop_margin
        f = xyz[far_idx]
        inside = (np.abs(f[:, 0]) <= hx) & (np.abs(f[:, 1]) <= hy) & (f[:, 2] <= scene.table_top_height + crop_height)
        far_idx = far_idx[inside]
    kept_far = far_idx[voxel_representatives(xyz[far_idx], background_voxel)]
    keep = np.sort(np.concatenate([np.flatnonzero(~far), kept_far]))
    return FusedPoints(xyz[keep], points.color[keep], points.normal[keep])
