"""A scene's triangles in the world frame, flattened for ray casting and closest-point queries.

Element order is `Scene.elements` (background first, then objects); Open3D geometry id g of a
RaycastingScene built by `raycasting_scene` is element g.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.contracts import Scene
from toolkit.contracts.types import DEFAULT_MATERIAL, Material, Texture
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
        textures: per element its `Texture` (uv per vertex, image) or None (vertex colours).
        materials: per element its materials (MeshAsset.materials).
        face_materials: per element (F_i,) uint8 index into its materials.
    """

    vertices: tuple[np.ndarray, ...]
    faces: tuple[np.ndarray, ...]
    vertex_colors: tuple[np.ndarray, ...]
    face_offset: np.ndarray
    instance_ids: np.ndarray
    semantic_ids: np.ndarray
    textures: tuple[Texture | None, ...] = ()
    materials: tuple[tuple[Material, ...], ...] = ()
    face_materials: tuple[np.ndarray, ...] = ()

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
            textures=tuple(e.asset.texture for e in elements),
            materials=tuple(e.asset.materials for e in elements),
            face_materials=tuple(e.asset.face_materials() for e in elements),
        )

    @property
    def has_textures(self) -> bool:
        return any(t is not None for t in self.textures)

    def face_corner_uv(self) -> np.ndarray:
        """(F_total, 3, 2) float32 UV (v up) of each face's three corners; zeros on untextured elements."""
        out = []
        for t, f in zip(self._textures(), self.faces, strict=True):
            out.append(t.uv[f] if t is not None else np.zeros((len(f), 3, 2), np.float32))
        return np.concatenate(out).astype(np.float32)

    def texture_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The scene's texture images packed for compiled lookups.

        Returns (face_texture, texels, info): face_texture (F_total,) int32 index of each face's texture
        (-1: the face uses vertex colours); texels (N, 3) uint8 every image's pixels, row-major, row 0
        at the top, images one after another (one black texel when there is none); info (T, 3) int64
        (first texel, width, height) of each image. Elements sharing one image object share its entry.
        """
        face_tex, chunks, info, index_of = [], [], [], {}
        start = 0
        for t, f in zip(self._textures(), self.faces, strict=True):
            if t is None:
                face_tex.append(np.full(len(f), -1, np.int32))
                continue
            key = id(t.image)
            if key not in index_of:
                h, w = t.image.shape[:2]
                index_of[key] = len(info)
                info.append((start, w, h))
                chunks.append(t.image.reshape(-1, 3))
                start += h * w
            face_tex.append(np.full(len(f), index_of[key], np.int32))
        texels = np.concatenate(chunks) if chunks else np.zeros((1, 3), np.uint8)
        info_arr = np.array(info, np.int64).reshape(-1, 3) if info else np.zeros((1, 3), np.int64)
        return np.concatenate(face_tex) if face_tex else np.zeros(0, np.int32), np.ascontiguousarray(texels), info_arr

    def face_material_params(self) -> np.ndarray:
        """(F_total, 3) float32 (roughness, specular, metallic) of every face's material."""
        out = []
        for mats, fm in zip(self._materials(), self._face_materials(), strict=True):
            table = np.array([(m.roughness, m.specular, m.metallic) for m in mats], np.float32)
            out.append(table[fm])
        return np.concatenate(out).astype(np.float32)

    def _textures(self) -> tuple[Texture | None, ...]:
        return self.textures or (None,) * len(self.faces)

    def _materials(self) -> tuple[tuple[Material, ...], ...]:
        return self.materials or ((DEFAULT_MATERIAL,),) * len(self.faces)

    def _face_materials(self) -> tuple[np.ndarray, ...]:
        return self.face_materials or tuple(np.zeros(len(f), np.uint8) for f in self.faces)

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
