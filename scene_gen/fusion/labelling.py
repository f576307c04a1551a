"""Exact labels: each fused point takes the labels of the nearest ground-truth surface.

Points farther than `max_distance` from every surface (fusion artefacts) get IGNORE_LABEL for
both semantic and instance, never a wrong object label.
"""

from __future__ import annotations

import numpy as np

from scene_gen.fusion.tsdf import FusedPoints
from scene_gen.geometry import SceneGeometry, pixels_of
from toolkit.contracts import LabelledCloud, Scene
from toolkit.conventions import IGNORE_LABEL
from toolkit.extras import require


def nearest_surface(geometry: SceneGeometry, xyz: np.ndarray, rs=None) -> tuple[np.ndarray, np.ndarray]:
    """(element index (N,) int64, distance (N,) float32 metres) of the nearest surface to each point."""
    o3d = require("open3d", "exact labelling")
    if len(xyz) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.float32)
    rs = rs if rs is not None else geometry.raycasting_scene()
    ans = rs.compute_closest_points(o3d.core.Tensor(np.ascontiguousarray(xyz, np.float32)))
    element = ans["geometry_ids"].numpy().astype(np.int64)
    dist = np.linalg.norm(ans["points"].numpy() - xyz, axis=1).astype(np.float32)
    return element, dist


def label_exact(scene: Scene, points: FusedPoints, max_distance: float = 0.01, geometry: SceneGeometry | None = None) -> LabelledCloud:
    """A LabelledCloud of `points` labelled from the nearest surface of `scene`'s meshes."""
    geometry = geometry or SceneGeometry.from_scene(scene)
    element, dist = nearest_surface(geometry, points.xyz)
    near = dist <= max_distance
    semantic = np.where(near, geometry.semantic_ids[element] if len(element) else 0, IGNORE_LABEL)
    instance = np.where(near, geometry.instance_ids[element] if len(element) else 0, IGNORE_LABEL)
    return LabelledCloud(
        xyz=points.xyz, color=points.color, normal=points.normal,
        semantic=semantic.astype(np.int32), instance=instance.astype(np.int32), distance=dist,
    )


def label_from_masks(
    points: FusedPoints,
    views,
    tolerance: float = 0.01,
    tolerance_z2: float = 0.012,
) -> LabelledCloud:
    """Labels voted by the views' instance masks, as a real annotation pipeline would (no meshes).

    Each point is projected into every view with the view's recorded pose (the tracked one when the scan
    has pose error) and looked up at the nearest pixel. The view votes for the instance id (and the class)
    of that pixel when the point is consistent with what the view measured there: the view's depth at the
    pixel is valid and within `tolerance + tolerance_z2 * z^2` metres of the point's depth z (the noise of
    a stereo camera grows with z^2; the default is 3 sigma of a D435 at 848x480). Votes are weighted by
    how well the depths agree (1 at equal depth, falling linearly to 0 at the tolerance); the heaviest
    (instance, class) wins, ties going to the lower instance id. A point no view agrees with (a fusion
    artefact) gets IGNORE_LABEL.

    views: RenderedViews whose `depth` is the measured depth and `instance`/`semantic` the 2D masks.
    Returns a LabelledCloud; `distance` holds the best depth residual (metres) of each point, or -1.
    """
    xyz = points.xyz.astype(np.float64)
    n = len(xyz)
    idx_all, key_all, w_all = [], [], []
    best = np.full(n, np.inf)
    for view in views:
        p, u, v, zf = pixels_of(xyz, view.camera)
        d = view.depth[v, u].astype(np.float64)
        inst = view.instance[v, u]
        tol = tolerance + tolerance_z2 * zf**2
        res = np.abs(d - zf)
        ok = (d > 0) & (res <= tol) & (inst != IGNORE_LABEL)
        p, inst, res, tol = p[ok], inst[ok], res[ok], tol[ok]
        sem = view.semantic[v[ok], u[ok]]
        idx_all.append(p)
        key_all.append((inst.astype(np.int64) << 32) | (sem.astype(np.int64) & 0xFFFFFFFF))
        w_all.append(1.0 - res / tol + 1e-6)
        np.minimum.at(best, p, res)
    instance = np.full(n, IGNORE_LABEL, np.int32)
    semantic = np.full(n, IGNORE_LABEL, np.int32)
    if idx_all and sum(len(i) for i in idx_all):
        idx = np.concatenate(idx_all)
        key = np.concatenate(key_all)
        w = np.concatenate(w_all)
        # total weight per (point, label): sort by point then label, sum runs
        order = np.lexsort((key, idx))
        idx, key, w = idx[order], key[order], w[order]
        new_run = np.ones(len(idx), bool)
        new_run[1:] = (idx[1:] != idx[:-1]) | (key[1:] != key[:-1])
        starts = np.flatnonzero(new_run)
        run_w = np.add.reduceat(w, starts)
        run_idx, run_key = idx[starts], key[starts]
        # per point: heaviest run; among equal weights the first (lowest key: lowest instance id)
        order = np.lexsort((run_key, -run_w, run_idx))
        first = np.ones(len(order), bool)
        first[1:] = run_idx[order][1:] != run_idx[order][:-1]
        win = order[first]
        instance[run_idx[win]] = (run_key[win] >> 32).astype(np.int32)
        semantic[run_idx[win]] = (run_key[win] & 0xFFFFFFFF).astype(np.uint32).astype(np.int32)
    distance = np.where(np.isfinite(best), best, -1.0).astype(np.float32)
    return LabelledCloud(xyz=points.xyz, color=points.color, normal=points.normal,
                         semantic=semantic, instance=instance, distance=distance)
