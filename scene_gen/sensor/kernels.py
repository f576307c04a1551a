"""Per-pixel loops of the sensor simulation, compiled with numba (one pass over the image each).

The ray-casting renderer (`raycast`) uses `build_rays` and `shade_hits`; the noise model (`noise`)
uses `incidence_cosine`, `stereo_hidden` and `depth_edges`. Numpy needs about ten whole-image passes
for what `shade_hits` does and spent nearly as long in them as Open3D spends casting the rays; each
loop here runs over image rows in parallel. Results equal the numpy formulations they replaced: the
same float32 operations in the same order.

Compiled on first use and cached on disk (numba `cache=True`), so a new process loads them in
milliseconds after the first run on a machine.
"""

from __future__ import annotations

import os
import threading

import numba
import numpy as np

if "NUMBA_THREADING_LAYER" not in os.environ:
    # numba tries TBB first and warns when it finds Open3D's older TBB; its own work queue needs no library
    numba.config.THREADING_LAYER = "workqueue"

# rows run in parallel (numba threads; every pixel is independent, so the result does not depend on them)
#: Held around every call of a parallel kernel of the package: numba's work-queue threading layer (the
#: package's default, see scene_gen/__init__.py) aborts the process when two threads launch parallel
#: regions at once, and the scan renders the next view in a helper thread (`scene_gen.sensor.scan`).
PARALLEL_LOCK = threading.Lock()
_JIT = {"cache": True, "nogil": True, "parallel": True, "fastmath": False, "boundscheck": False}


@numba.njit(cache=True, inline="always")
def _view_cosine(n0, n1, n2, R, xu, yv, iv):
    """|cos| between the world normal (n0, n1, n2) and the viewing ray of the pixel with camera-frame
    direction (xu, yv, 1) and 1 / |(xu, yv, 1)| = iv: |(R^T n) . (xu, yv, 1)| * iv, in float32."""
    d0 = n0 * R[0, 0] + n1 * R[1, 0] + n2 * R[2, 0]
    d1 = n0 * R[0, 1] + n1 * R[1, 1] + n2 * R[2, 1]
    d2 = n0 * R[0, 2] + n1 * R[1, 2] + n2 * R[2, 2]
    return abs(d0 * xu + d1 * yv + d2) * iv


@numba.njit(cache=True, inline="always")
def texel_index(corner_uv, f, b1, b2, start, w, h):
    """Row of `texels` holding the nearest texel of face f at barycentrics (b1, b2), repeat wrapping.

    The surface UV is corner_uv[f, 0] + b1 (uv1 - uv0) + b2 (uv2 - uv0) (v up); texel column
    floor(u W) mod W, row floor((1 - v) H) mod H (row 0 at the top of the image).
    """
    u0, v0 = corner_uv[f, 0, 0], corner_uv[f, 0, 1]
    tu = u0 + b1 * (corner_uv[f, 1, 0] - u0) + b2 * (corner_uv[f, 2, 0] - u0)
    tv = v0 + b1 * (corner_uv[f, 1, 1] - v0) + b2 * (corner_uv[f, 2, 1] - v0)
    ix = np.int64(np.floor(tu * np.float32(w))) % w
    iy = np.int64(np.floor((np.float32(1.0) - tv) * np.float32(h))) % h
    return start + iy * w + ix


@numba.njit(**_JIT)
def build_rays(origin: np.ndarray, R: np.ndarray, x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """Fill `out` (H*W, 6) float32 with world rays [origin, R @ (x_u, y_v, 1)] of every pixel (row-major).

    origin: (3,) float32 camera centre in the world; R: (3, 3) float32 world-from-camera rotation;
    x: (W,) float32 (u - cx) / fx; y: (H,) float32 (v - cy) / fy. The directions are not unit length:
    their camera z is 1, so Open3D's hit distance along them is the z-depth.
    """
    w, h = x.shape[0], y.shape[0]
    for v in numba.prange(h):
        yv = y[v]
        b0, b1, b2 = yv * R[0, 1], yv * R[1, 1], yv * R[2, 1]
        row = v * w
        for u in range(w):
            xu = x[u]
            i = row + u
            out[i, 0] = origin[0]
            out[i, 1] = origin[1]
            out[i, 2] = origin[2]
            out[i, 3] = (xu * R[0, 0] + b0) + R[0, 2]
            out[i, 4] = (xu * R[1, 0] + b1) + R[1, 2]
            out[i, 5] = (xu * R[2, 0] + b2) + R[2, 2]


@numba.njit(**_JIT)
def shade_hits(gid: np.ndarray, t_hit: np.ndarray, prim: np.ndarray, uvs: np.ndarray, normal: np.ndarray,
               R: np.ndarray, x: np.ndarray, y: np.ndarray, inv: np.ndarray, miss: int,
               instance_lut: np.ndarray, semantic_lut: np.ndarray, face_start: np.ndarray,
               corner_rgb: np.ndarray, flat: bool, ambient: float,
               face_tex: np.ndarray, corner_uv: np.ndarray, texels: np.ndarray, tex_info: np.ndarray,
               depth: np.ndarray, instance: np.ndarray, semantic: np.ndarray, color: np.ndarray,
               normal_out: np.ndarray) -> None:
    """Turn Open3D's per-ray hits into the rendered images (every output is (H*W, ...), row-major).

    gid (N,) uint32 geometry ids (0xFFFFFFFF: nothing hit), t_hit (N,) float32, prim (N,) uint32
    triangle index within its geometry, uvs (N, 2) float32 barycentrics, normal (N, 3) float32 world
    normals. Ids >= `miss` read the luts' last ("miss") entry. corner_rgb: (F + 1, 3, 3) uint8 corner
    colours of every face (last row black); `flat` takes the first corner's colour without
    interpolation. face_tex (F + 1,) int32 texture of each face (-1: vertex colours), corner_uv
    (F + 1, 3, 2) float32 corner UVs, texels/tex_info the images (see `texel_index`): textured faces
    take the nearest texel at the interpolated UV instead (uvs must then be real barycentrics).
    Writes depth (N,) float32 z-depth (0 where nothing is hit), instance and semantic
    (N,) int32, color (N, 3) uint8 (albedo under a headlight Lambert term, shaded in 1/256 steps) and
    normal_out (N, 3) float32 (the normals, zero where nothing is hit), a buffer the caller owns.
    """
    h, w = y.shape[0], x.shape[0]
    one_minus = np.float32(1.0 - ambient)
    amb = np.float32(ambient)
    for v in numba.prange(h):
        for u in range(w):
            i = v * w + u
            g = gid[i]
            hit = g < miss
            e = g if hit else miss
            instance[i] = instance_lut[e]
            semantic[i] = semantic_lut[e]
            if not hit:
                depth[i] = np.float32(0.0)
                color[i, 0] = 0
                color[i, 1] = 0
                color[i, 2] = 0
                normal_out[i, 0] = np.float32(0.0)
                normal_out[i, 1] = np.float32(0.0)
                normal_out[i, 2] = np.float32(0.0)
                continue
            depth[i] = t_hit[i]
            f = face_start[e] + prim[i]
            n0, n1, n2 = normal[i, 0], normal[i, 1], normal[i, 2]
            normal_out[i, 0], normal_out[i, 1], normal_out[i, 2] = n0, n1, n2
            lam = _view_cosine(n0, n1, n2, R, x[u], y[v], inv[v, u])
            shade = np.int64(np.uint16((amb + one_minus * lam) * np.float32(256.0)))
            t = face_tex[f]
            if t >= 0:
                j = texel_index(corner_uv, f, uvs[i, 0], uvs[i, 1], tex_info[t, 0], tex_info[t, 1], tex_info[t, 2])
                for c in range(3):
                    color[i, c] = np.uint8((np.int64(texels[j, c]) * shade + 128) >> 8)
                continue
            for c in range(3):
                if flat:
                    a = np.int64(corner_rgb[f, 0, c])
                else:
                    c0 = np.float32(corner_rgb[f, 0, c])
                    c1 = np.float32(corner_rgb[f, 1, c])
                    c2 = np.float32(corner_rgb[f, 2, c])
                    a = np.int64(np.uint8(c0 + uvs[i, 0] * (c1 - c0) + uvs[i, 1] * (c2 - c0) + np.float32(0.5)))
                color[i, c] = np.uint8((a * shade + 128) >> 8)


@numba.njit(**_JIT)
def incidence_cosine(normal: np.ndarray, R: np.ndarray, x: np.ndarray, y: np.ndarray, inv: np.ndarray,
                     out: np.ndarray) -> None:
    """Fill `out` (H, W) float32 with |cos| between each pixel's world normal and its viewing ray.

    normal: (H*W, 3) float32 world normals (row-major pixels); R, x, y and inv as in `shade_hits`
    (the same `_view_cosine`: the renderer's headlight term and the noise model's grazing angle agree).
    """
    h, w = y.shape[0], x.shape[0]
    for v in numba.prange(h):
        for u in range(w):
            i = v * w + u
            out[v, u] = _view_cosine(normal[i, 0], normal[i, 1], normal[i, 2], R, x[u], y[v], inv[v, u])


@numba.njit(**_JIT)
def stereo_hidden(depth: np.ndarray, fb: np.float32, out: np.ndarray) -> None:
    """Fill `out` (H, W) bool: pixels the second imager (at +baseline along x) cannot see, and the left band.

    depth: (H, W) float32 z-depth (0 = nothing, which hides nothing); fb: fx * baseline (px m). A valid
    pixel is hidden when its second-image column u - fb / z is at or right of the smallest such column
    among the pixels to its right, or falls left of the image (< 0).
    """
    h, w = depth.shape
    for v in numba.prange(h):
        right_min = np.float32(np.inf)
        for u in range(w - 1, -1, -1):
            z = depth[v, u]
            if z > 0:
                ur = np.float32(u) - fb / z
                out[v, u] = ur >= right_min or ur < np.float32(0.0)
                if ur < right_min:
                    right_min = ur
            else:
                out[v, u] = False


@numba.njit(**_JIT)
def depth_edges(depth: np.ndarray, jump: np.float32, out: np.ndarray) -> None:
    """Fill `out` (H, W) bool: valid pixels with a 4-neighbour whose depth differs by more than jump * max(z)."""
    h, w = depth.shape
    for v in numba.prange(h):
        for u in range(w):
            z = depth[v, u]
            edge = False
            if z > 0:
                for dv, du in ((0, -1), (0, 1), (-1, 0), (1, 0)):
                    vv, uu = v + dv, u + du
                    if 0 <= vv < h and 0 <= uu < w:
                        n = depth[vv, uu]
                        if abs(z - n) > jump * max(z, n):
                            edge = True
            out[v, u] = edge
