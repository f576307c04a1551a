"""Intel's depth-quality metrics on simulated frames, and the targets they are measured on.

Targets (world z up; the camera stands at height 1 m and looks along world +y, so a wall at y = z is
fronto-parallel at z-depth z):
* `wall_target(z)`: a large flat wall at distance z.
* `box_target(z_fg, z_bg)`: a box on a table whose front face is at z_fg, in front of a wall at z_bg.

Metrics on a central region of interest (`roi` = share of the width and height, Intel's tool uses 20-40 %):
* plane_fit_rms_mm: RMS of the orthogonal distances of the valid ROI points to their least-squares plane;
* subpixel_rms_px: RMS of the disparity residuals fx*B/z - fx*B/z_plane (should equal the model's sigma);
* fill_rate: share of valid pixels in the ROI (percent);
* z_accuracy_pct: median signed error against the true z-depth, percent of the true distance.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import trimesh

from scene_gen.sensor.camera_models import DepthCameraModel
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import Camera, CameraIntrinsics, MeshAsset, RenderedView, Scene, SceneElement
from toolkit.taxonomy import TABLE_ID, WALL_ID, tabletop_class

CAMERA_HEIGHT = 1.0
GREY = (170, 170, 170)


def _element(name: str, mesh: trimesh.Trimesh, class_id_: int, instance: int) -> SceneElement:
    colors = np.tile(np.array(GREY, np.uint8), (len(mesh.vertices), 1))
    return SceneElement(instance, MeshAsset(name, class_id_, mesh.vertices, mesh.faces, colors), np.eye(4))


def _wall(distance: float) -> SceneElement:
    size = 4.0 * distance + 2.0  # wider than the 87-degree field of view at that distance
    box = trimesh.creation.box((size, 0.02, size))
    box.apply_translation((0.0, distance + 0.01, CAMERA_HEIGHT))
    return _element(f"target/wall@{distance:.3f}", box, WALL_ID, 0)


def target_camera(intrinsics: CameraIntrinsics) -> Camera:
    """The fixed camera of the targets: at (0, 0, 1) looking along +y (image right = world +x)."""
    T = look_at(np.array([0.0, 0.0, CAMERA_HEIGHT]), np.array([0.0, 1.0, CAMERA_HEIGHT]))
    return Camera("target", intrinsics, T)


def wall_target(distance: float) -> Scene:
    return Scene("wall", 0, (), (_wall(distance),), CAMERA_HEIGHT - 0.3, (1.0, 1.0))


def box_target(z_fg: float, z_bg: float, box_size: float = 0.12) -> Scene:
    """A `box_size` cube on a table, its front face at depth z_fg and its centre on the optical axis."""
    top = CAMERA_HEIGHT - box_size / 2.0
    table = trimesh.creation.box((1.2, z_bg - 0.05, 0.04))
    table.apply_translation((0.0, (z_bg - 0.05) / 2.0, top - 0.02))
    cube = trimesh.creation.box((box_size, box_size, box_size))
    cube.apply_translation((0.0, z_fg + box_size / 2.0, CAMERA_HEIGHT))
    obj = _element("target/box", cube, tabletop_class("file_box").id, 1)
    return Scene("box", 0, (obj,), (_wall(z_bg), _element("target/table", table, TABLE_ID, 0)), top, (1.2, z_bg))


def roi_slices(intrinsics: CameraIntrinsics, roi: float) -> tuple[slice, slice]:
    h, w = intrinsics.height, intrinsics.width
    rh, rw = max(1, int(round(h * roi))), max(1, int(round(w * roi)))
    r0, c0 = (h - rh) // 2, (w - rw) // 2
    return slice(r0, r0 + rh), slice(c0, c0 + rw)


@dataclass(frozen=True)
class DepthQuality:
    """Intel depth-quality metrics of one frame (see the module docstring)."""

    distance: float
    plane_fit_rms_mm: float
    subpixel_rms_px: float
    fill_rate: float
    z_accuracy_pct: float
    theoretical_rms_mm: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def depth_quality(measured: np.ndarray, clean: RenderedView, sensor: DepthCameraModel, subpixel: float,
                  roi: float = 0.4) -> DepthQuality:
    """Metrics of a noisy depth image against its clean rendering, on the central ROI.

    measured: (H, W) float32 z-depth (m, 0 invalid) of the same camera as `clean`.
    """
    k = clean.camera.intrinsics
    rs, cs = roi_slices(k, roi)
    z = measured[rs, cs].astype(np.float64)
    z_true = clean.depth[rs, cs].astype(np.float64)
    valid = (z > 0) & (z_true > 0)
    fill = 100.0 * float(valid.mean())
    vv, uu = np.mgrid[rs, cs]
    x = (uu[valid] - k.cx) / k.fx * z[valid]
    y = (vv[valid] - k.cy) / k.fy * z[valid]
    pts = np.column_stack([x, y, z[valid]])
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    normal = vt[2]
    rms = float(np.sqrt(np.mean(((pts - centre) @ normal) ** 2)))
    # z of the fitted plane along each pixel's ray, then disparity residuals
    rays = np.column_stack([(uu[valid] - k.cx) / k.fx, (vv[valid] - k.cy) / k.fy, np.ones(valid.sum())])
    z_plane = (centre @ normal) / (rays @ normal)
    fb = k.fx * sensor.baseline
    sub = float(np.sqrt(np.mean((fb / z[valid] - fb / z_plane) ** 2)))
    acc = float(np.median((z[valid] - z_true[valid]) / z_true[valid]) * 100.0)
    dist = float(np.median(z_true[valid]))
    theory = dist**2 * subpixel / fb  # Intel's formula at this stream's focal length
    return DepthQuality(dist, rms * 1e3, sub, fill, acc, theory * 1e3)


def shadow_band_width(measured: np.ndarray, clean: RenderedView, instance: int = 1) -> tuple[float, float]:
    """Median widths (px) of the invalid runs just left and just right of an object, over its rows.

    For each image row crossing the object (its clean mask), counts the invalid pixels next to its
    leftmost (rightmost) pixel going outward, stopping at the first valid pixel or another surface's edge.
    """
    mask = clean.instance == instance
    left, right = [], []
    for r in np.flatnonzero(mask.any(axis=1)):
        cols = np.flatnonzero(mask[r])
        a, b = cols[0], cols[-1]
        row_valid = measured[r] > 0
        run = 0
        c = a - 1
        while c >= 0 and not row_valid[c]:
            run += 1
            c -= 1
        left.append(run)
        run = 0
        c = b + 1
        while c < len(row_valid) and not row_valid[c]:
            run += 1
            c += 1
        right.append(run)
    if not left:
        return 0.0, 0.0
    return float(np.median(left)), float(np.median(right))
