"""Amodal masks: where each object would be in a view if nothing else were in the scene.

Each object's world-frame mesh goes into its own Open3D RaycastingScene; for a view only the pixels of
the object's projected bounding box (its 8 box corners, clipped to the image) are cast, with the very
rays the renderer casts (`scene_gen.sensor.raycast`: through pixel centres at integer coordinates,
OpenCV axes), so a visible pixel of the object (renderer instance id) is normally also an amodal one.
Given the clean instance and depth images of the view, only the pixels they leave open are cast (see
`AmodalCaster.mask`); the visible pixels are always in the mask, so `visible <= amodal` holds (BOP's
`px_count_visib <= px_count_all`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.contracts import Camera, SceneElement
from toolkit.extras import require


@dataclass(frozen=True, eq=False)
class AmodalMask:
    """An object's amodal mask in one view, cropped to the box it was cast over.

    Attributes:
        box: (u0, v0, u1, v1) int pixel bounds, u1/v1 exclusive ((0, 0, 0, 0) when the object is not in view).
        mask: (v1 - v0, u1 - u0) bool, True where a ray through the pixel hits the object.
    """

    box: tuple[int, int, int, int]
    mask: np.ndarray

    @property
    def count(self) -> int:
        return int(self.mask.sum())

    def full(self, height: int, width: int) -> np.ndarray:
        """(height, width) bool mask of the whole image."""
        out = np.zeros((height, width), bool)
        u0, v0, u1, v1 = self.box
        out[v0:v1, u0:u1] = self.mask
        return out


def _box_corners(element: SceneElement) -> np.ndarray:
    """(8, 3) world-frame corners of the element's asset-frame bounding box."""
    v = element.asset.vertices
    lo, hi = v.min(axis=0), v.max(axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], np.float64)
    T = element.T_world_from_object
    return corners @ T[:3, :3].T + T[:3, 3]


def pixel_box(element: SceneElement, camera: Camera) -> tuple[tuple[int, int, int, int], float]:
    """The pixel bounds (u0, v0, u1, v1), exclusive ends, of the element's bounding box in `camera`'s image
    (the whole image when a corner lies behind the camera, (0, 0, 0, 0) when the box is out of view), and
    the largest z-depth (m) of the box's corners (no point of the element is farther)."""
    k = camera.intrinsics
    T = camera.T_camera_from_world
    pc = _box_corners(element) @ T[:3, :3].T + T[:3, 3]
    zmax = float(pc[:, 2].max())
    if np.all(pc[:, 2] <= 1e-6):
        return (0, 0, 0, 0), zmax
    if np.any(pc[:, 2] <= 1e-6):
        return (0, 0, k.width, k.height), zmax
    u = k.fx * pc[:, 0] / pc[:, 2] + k.cx
    v = k.fy * pc[:, 1] / pc[:, 2] + k.cy
    u0, u1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 2, k.width)
    v0, v1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 2, k.height)
    if u0 >= u1 or v0 >= v1:
        return (0, 0, 0, 0), zmax
    return (u0, v0, u1, v1), zmax


class AmodalCaster:
    """Ray casts single objects of a scene (one RaycastingScene per object, built once)."""

    def __init__(self, objects: tuple[SceneElement, ...]) -> None:
        self._o3d = o3d = require("open3d", "amodal masks")
        self._objects = {e.instance_id: e for e in objects}
        self._scenes = {}
        for e in objects:
            rs = o3d.t.geometry.RaycastingScene()
            rs.add_triangles(o3d.core.Tensor(e.world_vertices().astype(np.float32)),
                             o3d.core.Tensor(e.asset.faces.astype(np.uint32)))
            self._scenes[e.instance_id] = rs

    def mask(self, instance_id: int, camera: Camera, instance: np.ndarray | None = None,
             depth: np.ndarray | None = None) -> AmodalMask:
        """The object's amodal mask in `camera`'s view (rays as the renderer builds them).

        instance / depth: the full scene's clean (H, W) instance ids and z-depth (m) in this view, if known.
        Then only the pixels whose answer they do not give are cast: a pixel showing the object is in the
        mask; one where nothing was hit, or whose visible surface lies beyond the object's farthest box
        corner (the object would be in front there, hence visible), is not."""
        box, zmax = pixel_box(self._objects[instance_id], camera)
        u0, v0, u1, v1 = box
        if u1 <= u0 or v1 <= v0:
            return AmodalMask((0, 0, 0, 0), np.zeros((0, 0), bool))
        k = camera.intrinsics
        m = np.zeros((v1 - v0, u1 - u0), bool)
        if instance is None:
            todo = np.ones_like(m)
        else:
            ids = instance[v0:v1, u0:u1]
            m |= ids == instance_id
            todo = (ids != instance_id) & (ids >= 0)
            if depth is not None:
                todo &= depth[v0:v1, u0:u1] <= zmax
        rows, cols = np.nonzero(todo)
        if len(rows):
            # the renderer's float32 ray factors: x = (u - cx) / fx, y = (v - cy) / fy
            x = ((cols + u0 - k.cx) / k.fx).astype(np.float32)
            y = ((rows + v0 - k.cy) / k.fy).astype(np.float32)
            R = np.asarray(camera.T_world_from_camera[:3, :3], np.float32)
            rays = np.empty((len(x), 6), np.float32)
            rays[:, :3] = np.asarray(camera.T_world_from_camera[:3, 3], np.float32)
            rays[:, 3:] = np.stack([x, y, np.ones_like(x)], axis=1) @ R.T
            hit = self._scenes[instance_id].cast_rays(self._o3d.core.Tensor.from_numpy(rays))
            m[rows, cols] = np.isfinite(hit["t_hit"].numpy())
        return AmodalMask(box, m)
