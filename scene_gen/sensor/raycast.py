"""The GL-free renderer: Open3D ray casting (Embree) of a scene into RenderedViews.

Rays go through pixel centres at integer coordinates (OpenCV). Each ray's camera-frame direction
is ((u - cx) / fx, (v - cy) / fy, 1), so the hit distance along it *is* the z-depth.
Colour: the albedo is the texel of the mesh's UV texture at the hit point (triangle id + barycentric
coordinates -> interpolated UV -> nearest texel, repeat wrapping) or else the interpolated vertex
colour. With no scene lights it is shaded by a headlight Lambert term (`AMBIENT` + the view cosine);
with `Scene.lights` by the lights (diffuse + Blinn-Phong specular per face material, inverse-square,
ambient `Scene.ambient`, in linear RGB) with shadow rays toward every light that casts shadows
(`scene_gen.sensor.lit_kernels`, `scene_gen.sensor.lighting`).
"""

from __future__ import annotations

import functools

import numpy as np

from scene_gen.geometry import SceneGeometry
from scene_gen.sensor import kernels, lit_kernels
from scene_gen.sensor.lighting import blinn_phong_params, srgb_tables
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


class RaycastRenderer:
    """Renders colour, z-depth, instance/semantic ids and normals of one scene for any camera.

    Open3D casts the rays; two compiled loops (`scene_gen.sensor.kernels`) build the rays and turn the hits into
    images in one pass each, reading lookup tables that carry one extra "miss" entry for pixels that
    hit nothing.
    """

    name = "raycast"
    #: `scan_scene` may render the next view in a helper thread (the kernels and Open3D release the GIL;
    #: one render at a time: the shadow-ray buffers are per renderer)
    render_in_thread = True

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
        # barycentric interpolation: the kernel then reads one corner.
        self._flat = bool(np.all(corners == corners[:, :1]))
        self._corner_rgb = np.concatenate([corners, np.zeros((1, 3, 3), np.float32)]).astype(np.uint8)  # + miss row
        self._no_uvs = np.zeros((1, 2), np.float32)
        face_tex, self._texels, self._tex_info = g.texture_table()
        self._face_tex = np.append(face_tex, -1).astype(np.int32)
        self._textured = bool(np.any(face_tex >= 0))
        self._corner_uv = (np.concatenate([g.face_corner_uv(), np.zeros((1, 3, 2), np.float32)]) if self._textured
                           else np.zeros((len(self._face_tex), 3, 2), np.float32))
        self._lights = tuple(scene.lights)
        self._ambient = float(scene.ambient)
        if self._lights:
            mats = []
            for m, fm in zip(g._materials(), g._face_materials(), strict=True):
                mats.append(blinn_phong_params(m)[fm])
            self._face_mat = np.concatenate([*mats, np.zeros((1, 3), np.float32)]).astype(np.float32)
            self._light_pos = np.array([lt.position for lt in self._lights], np.float32)
            self._light_rgb = np.array([np.asarray(lt.color) * lt.intensity for lt in self._lights], np.float32)
            self._casts = np.array([lt.shadows for lt in self._lights], np.bool_)
            self._shadow_buf: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def render(self, camera: Camera) -> RenderedView:
        o3d, k = self._o3d, camera.intrinsics
        h, w = k.height, k.width
        n = h * w
        R = np.ascontiguousarray(camera.T_world_from_camera[:3, :3], np.float32)
        origin = camera.T_world_from_camera[:3, 3].astype(np.float32)
        x, y, inv = _ray_factors(k)
        x, y = x.ravel(), y.ravel()
        rays = np.empty((n, 6), np.float32)
        with kernels.PARALLEL_LOCK:
            kernels.build_rays(origin, R, x, y, rays)
        hit = self._rs.cast_rays(o3d.core.Tensor.from_numpy(rays))
        uvs = hit["primitive_uvs"].numpy() if not self._flat or self._textured else self._no_uvs
        depth = np.empty(n, np.float32)
        instance = np.empty(n, np.int32)
        semantic = np.empty(n, np.int32)
        color = np.empty((n, 3), np.uint8)
        normal = np.empty((n, 3), np.float32)  # ours, not Open3D's buffer: the view can keep it without a copy
        gid, t_hit, prim = hit["geometry_ids"].numpy(), hit["t_hit"].numpy(), hit["primitive_ids"].numpy()
        normals = hit["primitive_normals"].numpy()
        if not self._lights:
            with kernels.PARALLEL_LOCK:
                kernels.shade_hits(gid, t_hit, prim, uvs, normals, R, x, y, inv, self._miss, self._instance_lut,
                                   self._semantic_lut, self._face_start, self._corner_rgb, self._flat, AMBIENT,
                                   self._face_tex, self._corner_uv, self._texels, self._tex_info,
                                   depth, instance, semantic, color, normal)
        else:
            visible = self._visibility(gid, t_hit, normals, origin, R, x, y)
            to_linear, to_srgb = srgb_tables()
            with kernels.PARALLEL_LOCK:
                lit_kernels.shade_lit(gid, t_hit, prim, uvs, normals, origin, R, x, y, self._miss, self._instance_lut,
                                      self._semantic_lut, self._face_start, self._corner_rgb, self._flat,
                                      self._face_tex, self._corner_uv, self._texels, self._tex_info, self._face_mat,
                                      self._light_pos, self._light_rgb, visible, self._ambient, to_linear, to_srgb,
                                      depth, instance, semantic, color, normal)
        out = {"color": color.reshape(h, w, 3), "depth": depth.reshape(h, w), "instance": instance.reshape(h, w),
               "semantic": semantic.reshape(h, w), "normal": normal.reshape(h, w, 3)}
        for a in (*out.values(), depth, instance, semantic, color, normal):
            a.setflags(write=False)  # fresh buffers nobody else holds: the view may keep them without a copy
        return RenderedView(camera=camera, **out)

    def _visibility(self, gid, t_hit, normals, origin, R, x, y) -> np.ndarray:
        """(N, L) uint8: 0 where pixel i's surface point lies in light j's shadow (see lit_kernels.shadow_rays)."""
        n, n_lights = gid.shape[0], len(self._lights)
        visible = np.full((n, n_lights), lit_kernels.UNTESTED, np.uint8)
        if not self._casts.any():
            return visible
        if n not in self._shadow_buf:
            cap = n * n_lights  # row v's scratch block starts at v * W * L
            self._shadow_buf[n] = (np.empty((cap, 6), np.float32), np.empty(cap, np.int32), np.empty(cap, np.int32))
        rays, ray_pixel, ray_light = self._shadow_buf[n]
        row_count = np.empty(len(y), np.int64)
        for coarse in (True, False):
            with kernels.PARALLEL_LOCK:
                k = lit_kernels.shadow_rays(gid, t_hit, normals, origin, R, x, y, self._miss, self._light_pos,
                                            self._casts, row_count, rays, ray_pixel, ray_light, visible, coarse)
            if k:
                occluded = self._rs.test_occlusions(self._o3d.core.Tensor.from_numpy(rays[:k]), tnear=0.0, tfar=1.0).numpy()
                lit_kernels.mark_shadowed(occluded, ray_pixel[:k], ray_light[:k], visible)
        return visible
