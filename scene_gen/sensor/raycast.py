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
def _ray_factors(k: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x = (u - cx) / fx as (1, W), y = (v - cy) / fy as (H, 1) and 1 / |(x, y, 1)| as (H, W), float32.

    The unit camera-frame viewing ray of pixel (u, v) is (x, y, 1) / |(x, y, 1)|.
    """
    x = ((np.arange(k.width, dtype=np.float64) - k.cx) / k.fx)[None, :]
    y = ((np.arange(k.height, dtype=np.float64) - k.cy) / k.fy)[:, None]
    inv = 1.0 / np.sqrt(x**2 + y**2 + 1.0)
    out = (x.astype(np.float32), y.astype(np.float32), inv.astype(np.float32))
    for a in out:
        a.setflags(write=False)
    return out


def _dot_rows(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N,) a @ v for (N, 3) a and a 3-vector v, as three multiply-adds (small matmuls are slow in numpy)."""
    return a[:, 0] * v[0] + a[:, 1] * v[1] + a[:, 2] * v[2]


class RaycastRenderer:
    """Renders colour, z-depth, instance/semantic ids and normals of one scene for any camera.

    Per-pixel outputs are computed on whole images with lookup tables that carry one extra "miss" entry
    (geometry id INVALID maps to it), so no pixel list is gathered or scattered.
    """

    name = "raycast"

    def __init__(self, scene: Scene) -> None:
        self._o3d = require("open3d", "the raycast renderer")
        self.geometry = g = SceneGeometry.from_scene(scene)
        self._rs = g.raycasting_scene()
        n_elements = len(g.instance_ids)
        self._miss = n_elements  # lookup index of "nothing hit"
        self._instance_lut = np.append(g.instance_ids, IGNORE_LABEL).astype(np.int32)
        self._semantic_lut = np.append(g.semantic_ids, IGNORE_LABEL).astype(np.int32)
        self._face_start = np.append(g.face_offset[:-1], g.face_offset[-1]).astype(np.uint32)  # miss -> the black row
        corners = g.face_vertex_colors()  # (F, 3, 3)
        # Faces whose three corners share one colour (all of them, for one-colour assets) need no
        # barycentric interpolation: a per-face lookup is several times cheaper.
        self._flat = bool(np.all(corners == corners[:, :1]))
        # gathered as bytes (4x less memory traffic than float); a last black row for missed pixels
        self._face_rgb = np.vstack([corners[:, 0], np.zeros((1, 3))]).astype(np.uint8)
        rgba = np.zeros((len(self._face_rgb), 4), np.uint8)
        rgba[:, :3] = self._face_rgb
        self._face_rgb32 = rgba.view(np.uint32).ravel()
        self._corner_rgb = np.concatenate([corners, np.zeros((1, 3, 3), np.float32)]).astype(np.uint8)

    def render(self, camera: Camera) -> RenderedView:
        o3d, k = self._o3d, camera.intrinsics
        h, w = k.height, k.width
        R = camera.T_world_from_camera[:3, :3].astype(np.float32)
        x, y, inv = _ray_factors(k)
        rays = np.empty((h, w, 6), np.float32)
        rays[..., :3] = camera.T_world_from_camera[:3, 3]
        for c in range(3):  # world direction = R @ (x, y, 1), separable in rows and columns (no BLAS call)
            rays[..., 3 + c] = x * R[c, 0] + y * R[c, 1] + R[c, 2]
        rays = rays.reshape(-1, 6)
        hit = self._rs.cast_rays(o3d.core.Tensor.from_numpy(rays))
        gid = hit["geometry_ids"].numpy()
        t = hit["t_hit"].numpy()  # inf where nothing is hit
        is_hit = gid != INVALID_GEOMETRY_ID
        g = np.minimum(gid, np.uint32(self._miss))  # valid ids are < miss; INVALID (0xFFFFFFFF) -> miss

        t[~is_hit] = 0.0  # inf where nothing is hit -> 0 (the array is ours: Open3D's result buffer)
        depth = t
        instance = self._instance_lut[g]
        semantic = self._semantic_lut[g]
        normal = hit["primitive_normals"].numpy()  # Open3D gives zeros where nothing is hit

        prim = hit["primitive_ids"].numpy()
        prim[~is_hit] = 0
        face = self._face_start[g] + prim  # uint32: the miss row for nothing hit
        if self._flat:
            albedo = self._face_rgb32[face].view(np.uint8).reshape(-1, 4)[:, :3]  # RGBA-packed, one 4-byte gather
        else:
            uv = hit["primitive_uvs"].numpy()
            c = self._corner_rgb[face].astype(np.float32)  # (N, 3 corners, 3 channels)
            b1, b2 = uv[:, 0:1], uv[:, 1:2]
            albedo = (c[:, 0] + b1 * (c[:, 1] - c[:, 0]) + b2 * (c[:, 2] - c[:, 0]) + 0.5).astype(np.uint8)  # barycentric
        # headlight Lambert: |cos| between the surface normal and the (unit) viewing ray
        lambert = np.abs(_dot_rows(normal, R[:, 0]).reshape(h, w) * x + _dot_rows(normal, R[:, 1]).reshape(h, w) * y
                         + _dot_rows(normal, R[:, 2]).reshape(h, w)) * inv
        # shade in 1/256 steps (0 where nothing is hit), applied in integers: colour = albedo * shade, rounded
        shade = ((AMBIENT + (1.0 - AMBIENT) * lambert) * np.float32(256.0) * is_hit.reshape(h, w)).astype(np.uint16)
        rgb = (albedo.reshape(h, w, 3).astype(np.uint16) * shade[..., None] + 128) >> 8
        out = {"color": rgb.astype(np.uint8), "depth": depth.reshape(h, w), "instance": instance.reshape(h, w),
               "semantic": semantic.reshape(h, w), "normal": normal.reshape(h, w, 3)}
        for a in (*out.values(), depth, instance, semantic, normal):
            a.setflags(write=False)  # fresh buffers nobody else holds: the view may keep them without a copy
        return RenderedView(camera=camera, **out)
