"""The GL-free renderer: Open3D ray casting (Embree) of a scene into RenderedViews.

Rays go through pixel centres at integer coordinates (OpenCV). Each ray's camera-frame direction
is ((u - cx) / fx, (v - cy) / fy, 1), so the hit distance along it *is* the z-depth.
Colour is the interpolated vertex colour under a headlight Lambertian shading.
"""

from __future__ import annotations

import functools

import numpy as np

from scene_gen.geometry import INVALID_GEOMETRY_ID, SceneGeometry
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView, Scene
from toolkit.conventions import IGNORE_LABEL
from toolkit.extras import require

AMBIENT = 0.35  # share of the colour that does not depend on the light


@functools.lru_cache(maxsize=8)
def _camera_frame_directions(intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(H*W, 3) float32 camera-frame directions with z = 1, and the same normalised to unit length."""
    k = intrinsics
    u = (np.arange(k.width, dtype=np.float64) - k.cx) / k.fx
    v = (np.arange(k.height, dtype=np.float64) - k.cy) / k.fy
    d = np.empty((k.height, k.width, 3))
    d[..., 0] = u[None, :]
    d[..., 1] = v[:, None]
    d[..., 2] = 1.0
    d = d.reshape(-1, 3)
    unit = d / np.linalg.norm(d, axis=1, keepdims=True)
    d.setflags(write=False)
    unit.setflags(write=False)
    return d.astype(np.float32), unit.astype(np.float32)


def camera_ray_directions(camera: Camera) -> np.ndarray:
    """(H, W, 3) float32 world-frame ray directions whose camera-frame z component is 1."""
    k = camera.intrinsics
    d, _ = _camera_frame_directions(k)
    return (d @ camera.T_world_from_camera[:3, :3].T.astype(np.float32)).reshape(k.height, k.width, 3)


class RaycastRenderer:
    """Renders colour, z-depth, instance/semantic ids and normals of one scene for any camera."""

    name = "raycast"

    def __init__(self, scene: Scene) -> None:
        self._o3d = require("open3d", "the raycast renderer")
        self.geometry = SceneGeometry.from_scene(scene)
        self._rs = self.geometry.raycasting_scene()
        corners = self.geometry.face_vertex_colors()  # (F, 3, 3)
        # Faces whose three corners share one colour (all of them, for one-colour assets) need no
        # barycentric interpolation: a per-face lookup is several times cheaper.
        self._flat = bool(np.all(corners == corners[:, :1]))
        self._face_rgb = np.ascontiguousarray(corners[:, 0])
        self._corner_rgb = corners

    def render(self, camera: Camera) -> RenderedView:
        k = camera.intrinsics
        h, w = k.height, k.width
        R = camera.T_world_from_camera[:3, :3].T.astype(np.float32)
        d_cam, unit_cam = _camera_frame_directions(k)
        dirs = d_cam @ R
        rays = np.empty((h * w, 6), np.float32)
        rays[:, :3] = camera.T_world_from_camera[:3, 3]
        rays[:, 3:] = dirs
        hit = self._rs.cast_rays(self._o3d.core.Tensor(rays))
        gid = hit["geometry_ids"].numpy()
        t = hit["t_hit"].numpy()
        idx = np.flatnonzero((gid != INVALID_GEOMETRY_ID) & np.isfinite(t))  # only hit pixels are shaded
        g = gid[idx].astype(np.int64)

        depth = np.zeros(h * w, np.float32)
        depth[idx] = t[idx]
        instance = np.full(h * w, IGNORE_LABEL, np.int32)
        instance[idx] = self.geometry.instance_ids[g]
        semantic = np.full(h * w, IGNORE_LABEL, np.int32)
        semantic[idx] = self.geometry.semantic_ids[g]
        n_hit = hit["primitive_normals"].numpy()[idx]
        normal = np.zeros((h * w, 3), np.float32)
        normal[idx] = n_hit

        face = self.geometry.face_offset[g] + hit["primitive_ids"].numpy()[idx].astype(np.int64)
        if self._flat:
            albedo = self._face_rgb[face]
        else:
            uv = hit["primitive_uvs"].numpy()[idx]
            bary = np.stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)
            albedo = np.einsum("nk,nkc->nc", bary, self._corner_rgb[face])
        # headlight Lambert: |cos| between the surface normal and the (unit) viewing ray
        lambert = np.abs(np.einsum("nc,nc->n", n_hit, unit_cam[idx] @ R))
        shade = AMBIENT + (1.0 - AMBIENT) * lambert
        rgb = albedo * shade[:, None]
        rgb += 0.5  # round half up; albedo <= 255 and shade <= 1, so no clipping is needed
        color = np.zeros((h * w, 3), np.uint8)
        color[idx] = rgb.astype(np.uint8)
        return RenderedView(
            camera=camera,
            color=color.reshape(h, w, 3),
            depth=depth.reshape(h, w),
            instance=instance.reshape(h, w),
            semantic=semantic.reshape(h, w),
            normal=normal.reshape(h, w, 3),
        )
