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

import numpy as np

from scene_gen.geometry import pixels_of
from toolkit.contracts import Camera


def colors_from_views(xyz: np.ndarray, normal: np.ndarray, fallback: np.ndarray,
                      views: list[tuple[Camera, np.ndarray, np.ndarray]], depth_tolerance: float) -> np.ndarray:
    """(N, 3) uint8 colours of world points xyz (N, 3) with unit normals (N, 3).

    views: (camera, colour (H, W, 3) uint8, depth (H, W) float32 metres, 0 = none) as integrated;
    depth_tolerance: metres a view's depth may differ from the point's z and still count as seeing it.
    fallback: (N, 3) uint8 colours of points no view sees.
    """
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
