"""A scene's triangles in the world frame, flattened for ray casting and closest-point queries.

Element order is `Scene.elements` (background first, then objects); Open3D geometry id g of a
RaycastingScene built by `raycasting_scene` is element g.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.contracts import Scene
from toolkit.extras import require

#: Open3D's "no geometry" id (RaycastingScene.INVALID_ID).
INVALID_GEOMETRY_ID = np.uint32(0xFFFFFFFF)


@dataclass(frozen=True, eq=False)
class SceneGeometry:
    """World-frame triangle soup of a scene with per-element labels.

    Attributes:
        vertices: list of (V_i, 3) float32 world-frame vertices per element.
        faces: list of (F_i, 3) uint32 per element (indices into that element's vertices).
        vertex_colors: list of (V_i, 3) uint8 per element.
        face_offset: (E + 1,) int64 cumulative face counts (element e owns faces face_offset[e]:face_offset[e+1]).
        instance_ids: (E,) int32 instance id of each element.
        semantic_ids: (E,) int32 raw semantic id of each element.
    """

    vertices: tuple[np.ndarray, ...]
    faces: tuple[np.ndarray, ...]
    vertex_colors: tuple[np.ndarray, ...]
    face_offset: np.ndarray
    instance_ids: np.ndarray
    semantic_ids: np.ndarray

    @classmethod
    def from_scene(cls, scene: Scene) -> SceneGeometry:
        elements = scene.elements
        verts = tuple(e.world_vertices().astype(np.float32) for e in elements)
        faces = tuple(e.asset.faces.astype(np.uint32) for e in elements)
        colors = tuple(e.asset.vertex_colors for e in elements)
        offset = np.concatenate([[0], np.cumsum([len(f) for f in faces])]).astype(np.int64)
        return cls(
            vertices=verts,
            faces=faces,
            vertex_colors=colors,
            face_offset=offset,
            instance_ids=np.array([e.instance_id for e in elements], np.int32),
            semantic_ids=np.array([e.class_id for e in elements], np.int32),
        )

    def face_vertex_colors(self) -> np.ndarray:
        """(F_total, 3, 3) float32: the RGB (0-255) of each face's three corners, all elements stacked."""
        return np.concatenate([c[f].astype(np.float32) for c, f in zip(self.vertex_colors, self.faces, strict=True)])

    def raycasting_scene(self):
        """An `open3d.t.geometry.RaycastingScene` holding every element (geometry id = element index)."""
        o3d = require("open3d", "ray casting")
        rs = o3d.t.geometry.RaycastingScene()
        for i, (v, f) in enumerate(zip(self.vertices, self.faces, strict=True)):
            gid = rs.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(f))
            assert gid == i, "Open3D geometry ids must follow insertion order"
        return rs


def pixels_of(points: np.ndarray, camera) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where world points land in a camera's image, at the nearest pixel (OpenCV, centres at integers).

    points: (N, 3) world-frame metres. Returns (idx, u, v, z): the indices of the points in front of the
    camera and inside its image, their pixel column and row (int64), and their z-depth (float64, metres).
    """
    k = camera.intrinsics
    T = camera.T_camera_from_world
    pc = np.asarray(points, np.float64) @ T[:3, :3].T + T[:3, 3]
    front = np.flatnonzero(pc[:, 2] > 1e-6)
    z = pc[front, 2]
    u = np.rint(k.fx * pc[front, 0] / z + k.cx).astype(np.int64)
    v = np.rint(k.fy * pc[front, 1] / z + k.cy).astype(np.int64)
    inside = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    return front[inside], u[inside], v[inside], z[inside]
