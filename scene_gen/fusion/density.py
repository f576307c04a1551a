"""Point density like TO-Scene's: objects dense, furniture and floor sparser, a cap per scene.

TO-Scene's clouds were fused at a small voxel size and the small objects' points resampled with
farthest-point sampling, so objects are much denser than furniture. Here, after labelling:

1. background points (instance 0 and unlabelled) are thinned to one point per `background_voxel`
   (the point nearest the voxel centre; 0 keeps them all);
2. each object instance is thinned to one point per `object_voxel` (0 keeps them) and, with
   `object_max_points` > 0, reduced to that many points by farthest-point sampling (Open3D's, which
   starts from the instance's first point in the cloud's sorted order);
3. with `max_points` > 0 and the cloud still larger, background points are dropped at random (seeded)
   down to the cap, then, if objects alone exceed it, objects are sampled by FPS in proportion.

The result keeps the cloud's (x, y, z) sort order, so the same input gives the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numba
import numpy as np
from scipy.spatial import cKDTree

from toolkit.config import in_range
from toolkit.contracts import LabelledCloud
from toolkit.extras import require
from toolkit.seeding import make_rng


@dataclass(frozen=True)
class DensityConfig:
    """Resampling after fusion (lengths in metres; 0 disables a step)."""

    # background points farther than this beyond the table top's edges (x, y) are dropped, like TO-Scene's
    # crops around a table (scene_gen.fusion.crop); 0 keeps all
    crop_margin: float = field(default=0.8, metadata=in_range(0.0, 10.0))
    background_voxel: float = field(default=0.008, metadata=in_range(0.0, 0.2))
    object_voxel: float = field(default=0.0, metadata=in_range(0.0, 0.2))
    object_max_points: int = field(default=0, metadata=in_range(0, 10_000_000))
    max_points: int = field(default=0, metadata=in_range(0, 100_000_000))
    method: Literal["fps", "random"] = "fps"


def voxel_representatives(xyz: np.ndarray, voxel: float) -> np.ndarray:
    """Sorted indices of one point per occupied voxel: the one nearest its voxel's centre."""
    if voxel <= 0 or len(xyz) == 0:
        return np.arange(len(xyz))
    p = xyz.astype(np.float64) / voxel
    cells = np.floor(p).astype(np.int64)
    off = np.sum((p - cells - 0.5) ** 2, axis=1)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    if float(span[0]) * float(span[1]) * float(span[2]) < 2.0**62:  # one int64 key, ordered like (c0, c1, c2)
        key = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
        order = np.argsort(key, kind="stable")  # within a cell: input order
        return np.sort(_nearest_per_run(key[order], off[order], order))
    order = np.lexsort((off, cells[:, 2], cells[:, 1], cells[:, 0]))
    c = cells[order]
    first = np.ones(len(order), bool)
    first[1:] = np.any(c[1:] != c[:-1], axis=1)
    return np.sort(order[first])


@numba.njit(cache=True, nogil=True)
def _nearest_per_run(key: np.ndarray, off: np.ndarray, order: np.ndarray) -> np.ndarray:
    """order[j] of the smallest off in each run of equal (sorted) key, the first such j on ties: the row
    that np.lexsort((off, key)) would put first in the run."""
    n = key.shape[0]
    out = np.empty(n, np.int64)
    m = 0
    j = 0
    while j < n:
        best = j
        k = j + 1
        while k < n and key[k] == key[j]:
            if off[k] < off[best]:
                best = k
            k += 1
        out[m] = order[best]
        m += 1
        j = k
    return out[:m]


def farthest_points(xyz: np.ndarray, count: int) -> np.ndarray:
    """Sorted indices of `count` points chosen by farthest-point sampling (deterministic)."""
    if count >= len(xyz):
        return np.arange(len(xyz))
    o3d = require("open3d", "farthest-point sampling")
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz.astype(np.float64)))
    sub = np.asarray(pcd.farthest_point_down_sample(count).points)
    # the chosen points are exact copies of input rows (fused points are distinct): each finds itself
    _, idx = cKDTree(xyz.astype(np.float64)).query(sub)
    return np.sort(idx.astype(np.int64))


def _subsample(xyz: np.ndarray, count: int, method: str, rng: np.random.Generator) -> np.ndarray:
    if count >= len(xyz):
        return np.arange(len(xyz))
    if method == "fps":
        return farthest_points(xyz, count)
    return np.sort(rng.choice(len(xyz), size=count, replace=False))


def select(cloud: LabelledCloud, keep: np.ndarray) -> LabelledCloud:
    return LabelledCloud(xyz=cloud.xyz[keep], color=cloud.color[keep], normal=cloud.normal[keep],
                         semantic=cloud.semantic[keep], instance=cloud.instance[keep], distance=cloud.distance[keep])


def resample_density(cloud: LabelledCloud, cfg: DensityConfig, seed: int = 0) -> LabelledCloud:
    """The cloud thinned as configured (see the module docstring)."""
    rng = make_rng(seed, "density")
    background = np.flatnonzero(cloud.instance <= 0)
    keep = [background[voxel_representatives(cloud.xyz[background], cfg.background_voxel)]]
    objects: dict[int, np.ndarray] = {}
    for iid in np.unique(cloud.instance[cloud.instance >= 1]):
        mine = np.flatnonzero(cloud.instance == iid)
        mine = mine[voxel_representatives(cloud.xyz[mine], cfg.object_voxel)]
        if cfg.object_max_points > 0:
            mine = mine[_subsample(cloud.xyz[mine], cfg.object_max_points, cfg.method, rng)]
        objects[int(iid)] = mine
    bg = keep[0]
    obj_total = sum(len(v) for v in objects.values())
    if cfg.max_points > 0 and len(bg) + obj_total > cfg.max_points:
        room = max(cfg.max_points - obj_total, 0)
        bg = np.sort(rng.choice(bg, size=room, replace=False)) if room < len(bg) else bg
        if obj_total > cfg.max_points:
            share = cfg.max_points / obj_total
            for iid, mine in objects.items():
                objects[iid] = mine[_subsample(cloud.xyz[mine], max(1, int(len(mine) * share)), cfg.method, rng)]
    final = np.sort(np.concatenate([bg, *objects.values()]).astype(np.int64))
    return select(cloud, final)
