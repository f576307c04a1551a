"""Colour of fused points straight from the views that saw them (instead of the TSDF's blended voxels).

A TSDF voxel's colour is the average of the pixels its centre projects to over all views; centres sit
up to the truncation band off the surface, so across oblique views they land on different texels and a
sharp texture edge comes out as a band of blended colour one to two voxels wide (a 16x16 checker on a
0.3 m box fused at 2 mm: 23 % of the points in a third colour). Here every point takes the pixel of the
one view that sees it best: its depth there agrees with the point (it is not hidden), and among those
the view that looks at it most squarely (|cos| between its normal and the viewing ray) from closest.
Points no view confirms keep the TSDF colour.
"""

from __future__ import annotations

import numba
import numpy as np

from scene_gen.geometry import pixels_of
from scene_gen.sensor.kernels import PARALLEL_LOCK
from toolkit.contracts import Camera

_JIT = {"cache": True, "nogil": True, "parallel": True, "fastmath": False, "boundscheck": False}


@numba.njit(**_JIT)
def _recolor_view(xyz, normal, T, eye, fx, fy, cx, cy, color, depth, tol, best, out):  # pragma: no cover (compiled)
    """One view's pass of `colors_from_views` for every point (parallel over points; each point is
    touched by one thread only, so `best` and `out` need no locks)."""
    h, w = depth.shape
    for i in numba.prange(xyz.shape[0]):
        x, y, z0 = np.float64(xyz[i, 0]), np.float64(xyz[i, 1]), np.float64(xyz[i, 2])
        pz = T[2, 0] * x + T[2, 1] * y + T[2, 2] * z0 + T[2, 3]
        if pz <= 1e-6:
            continue
        px = T[0, 0] * x + T[0, 1] * y + T[0, 2] * z0 + T[0, 3]
        py = T[1, 0] * x + T[1, 1] * y + T[1, 2] * z0 + T[1, 3]
        u = np.int64(np.rint(fx * px / pz + cx))
        v = np.int64(np.rint(fy * py / pz + cy))
        if u < 0 or u >= w or v < 0 or v >= h:
            continue
        d = np.float64(depth[v, u])
        if not (d > 0 and abs(d - pz) <= tol):
            continue
        r0, r1, r2 = x - eye[0], y - eye[1], z0 - eye[2]
        dot = r0 * normal[i, 0] + r1 * normal[i, 1] + r2 * normal[i, 2]
        score = abs(dot) / max(np.sqrt(r0 * r0 + r1 * r1 + r2 * r2), 1e-12) / pz
        if score > best[i]:
            best[i] = score
            out[i, 0] = color[v, u, 0]
            out[i, 1] = color[v, u, 1]
            out[i, 2] = color[v, u, 2]


def colors_from_views(xyz: np.ndarray, normal: np.ndarray, fallback: np.ndarray,
                      views: list[tuple[Camera, np.ndarray, np.ndarray]], depth_tolerance: float) -> np.ndarray:
    """(N, 3) uint8 colours of world points xyz (N, 3) with unit normals (N, 3).

    views: (camera, colour (H, W, 3) uint8, depth (H, W) float32 metres, 0 = none) as integrated;
    depth_tolerance: metres a view's depth may differ from the point's z and still count as seeing it.
    fallback: (N, 3) uint8 colours of points no view sees.
    """
    out = np.array(fallback, np.uint8, copy=True)
    best = np.zeros(len(xyz), np.float64)
    xyz = np.ascontiguousarray(xyz, np.float32)
    normal = np.ascontiguousarray(normal, np.float32)
    for camera, color, depth in views:
        k = camera.intrinsics
        eye = np.ascontiguousarray(camera.T_world_from_camera[:3, 3])
        with PARALLEL_LOCK:  # one parallel numba region at a time (scene_gen.sensor.kernels)
            _recolor_view(xyz, normal, np.ascontiguousarray(camera.T_camera_from_world), eye, k.fx, k.fy, k.cx,
                          k.cy, np.ascontiguousarray(color), np.ascontiguousarray(depth, np.float32),
                          float(depth_tolerance), best, out)
    return out


def colors_from_views_numpy(xyz: np.ndarray, normal: np.ndarray, fallback: np.ndarray,
                            views: list[tuple[Camera, np.ndarray, np.ndarray]], depth_tolerance: float) -> np.ndarray:
    """The same choice in plain numpy (the reference the compiled loop is tested against)."""
    out = np.array(fallback, np.uint8, copy=True)
    best = np.zeros(len(xyz), np.float64)
    for camera, color, depth in views:
        idx, u, v, z = pixels_of(xyz, camera)
        d = depth[v, u]
        seen = (d > 0) & (np.abs(d - z) <= depth_tolerance)
        idx, u, v, z = idx[seen], u[seen], v[seen], z[seen]
        ray = xyz[idx].astype(np.float64) - camera.T_world_from_camera[:3, 3]
        cos = np.abs(np.sum(ray * normal[idx], axis=1)) / np.maximum(np.linalg.norm(ray, axis=1), 1e-12)
        score = cos / z
        better = score > best[idx]
        best[idx[better]] = score[better]
        out[idx[better]] = color[v[better], u[better]]
    return out
