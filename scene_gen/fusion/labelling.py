"""Exact labels: each fused point takes the labels of the nearest ground-truth surface.

Points farther than `max_distance` from every surface (fusion artefacts) get IGNORE_LABEL for
both semantic and instance, never a wrong object label.
"""

from __future__ import annotations

import numpy as np

from scene_gen.fusion.tsdf import FusedPoints
from scene_gen.geometry import SceneGeometry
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
