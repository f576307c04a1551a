"""The GL-free renderer: Open3D ray casting (Embree) of a scene into RenderedViews.

Rays go through pixel centres at integer coordinates (OpenCV). Each ray's camera-frame direction
is ((u - cx) / fx, (v - cy) / fy, 1), so the hit distance along it *is* the z-depth.
Colour is the interpolated vertex colour under a headlight Lambertian shading.
"""

from __future__ import annotations

import numpy as np

from scene_gen.geometry import INVALID_GEOMETRY_ID, SceneGeometry
from toolkit.contracts import Camera, RenderedView, Scene
from toolkit.conventions import IGNORE_LABEL
from toolkit.extras import require

AMBIENT = 0.35  # share of the colour that does not depend on the light


def camera_ray_directions(camera: Camera) -> np.ndarray:
    """(H, W, 3) float64 world-frame ray directions whose camera-frame z component is 1."""
    k = camera.intrinsics
    u = (np.arange(k.width, dtype=np.float64) - k.cx) / k.fx
    v = (np.arange(k.height, dtype=np.float64) - k.cy) / k.fy
    d_cam = np.empty((k.height, k.width, 3))
    d_cam[..., 0] = u[None, :]
    d_cam[..., 1] = v[:, None]
    d_cam[..., 2] = 1.0
    return d_cam @ camera.T_world_from_camera[:3, :3].T


class RaycastRenderer:
    """Renders colour, z-depth, instance/semantic ids and normals of one scene for any camera."""

    name = "raycast"

    def __init__(self, scene: Scene) -> None:
        self._o3d = require("open3d", "the raycast renderer")
        self.geometry = SceneGeometry.from_scene(scene)
        self._rs = self.geometry.raycasting_scene()
        self._face_colors = self.geometry.face_vertex_colors()

    def render(self, camera: Camera) -> RenderedView:
        k = camera.intrinsics
        dirs = camera_ray_directions(camera)
        rays = np.empty((k.height, k.width, 6), np.float32)
        rays[..., :3] = camera.T_world_from_camera[:3, 3]
        rays[..., 3:] = dirs
        hit = self._rs.cast_rays(self._o3d.core.Tensor(rays))
        t = hit["t_hit"].numpy()
        gid = hit["geometry_ids"].numpy()
        valid = (gid != INVALID_GEOMETRY_ID) & np.isfinite(t)
        g = np.where(valid, gid, 0).astype(np.int64)

        depth = np.where(valid, t, 0.0).astype(np.float32)
        instance = np.where(valid, self.geometry.instance_ids[g], IGNORE_LABEL).astype(np.int32)
        semantic = np.where(valid, self.geometry.semantic_ids[g], IGNORE_LABEL).astype(np.int32)
        normal = np.where(valid[..., None], hit["primitive_normals"].numpy(), 0.0).astype(np.float32)

        face = self.geometry.face_offset[g] + np.where(valid, hit["primitive_ids"].numpy(), 0).astype(np.int64)
        uv = hit["primitive_uvs"].numpy()
        bary = np.stack([1.0 - uv[..., 0] - uv[..., 1], uv[..., 0], uv[..., 1]], axis=-1)
        albedo = np.einsum("hwk,hwkc->hwc", bary, self._face_colors[face])
        unit_dirs = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
        lambert = np.abs(np.einsum("hwc,hwc->hw", normal, unit_dirs))
        shade = AMBIENT + (1.0 - AMBIENT) * lambert
        color = np.where(valid[..., None], albedo * shade[..., None], 0.0)
        color = np.clip(np.rint(color), 0, 255).astype(np.uint8)
        return RenderedView(camera=camera, color=color, depth=depth, instance=instance, semantic=semantic, normal=normal)
