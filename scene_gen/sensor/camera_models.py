"""Camera models of the depth sensors the toolkit simulates (Intel RealSense D435i, Kinect v1).

A `DepthCameraModel` is what a noise model and a scan need to know about a sensor: the depth
stream's pinhole intrinsics (the left IR imager is the reference: depth is in its frame), the stereo
(or projector) baseline along the reference camera's +x axis, the disparity search range, and the
colour camera with its pose relative to the depth camera.

Intrinsics follow the OpenCV convention of `toolkit.conventions` (pixel centres at integers).
Values are the nominal ones from the field of view (f = 0.5 * width / tan(HFOV / 2)); a calibrated
unit differs by a few per cent, and `with_intrinsics` swaps in a calibration.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from toolkit.contracts import CameraIntrinsics
from toolkit.errors import ConfigError


def _intrinsics(width: int, height: int, hfov_deg: float, vfov_deg: float | None = None) -> CameraIntrinsics:
    """Centred principal point; square pixels unless a vertical field of view is given."""
    fx = 0.5 * width / np.tan(np.deg2rad(hfov_deg) / 2.0)
    fy = fx if vfov_deg is None else 0.5 * height / np.tan(np.deg2rad(vfov_deg) / 2.0)
    return CameraIntrinsics(width, height, float(fx), float(fy), (width - 1) / 2.0, (height - 1) / 2.0)


def _translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


@dataclass(frozen=True, eq=False)
class DepthCameraModel:
    """A depth sensor: depth imager, stereo geometry and the registered colour camera.

    Attributes:
        name: preset name ("d435i_848x480", ...).
        depth: intrinsics of the depth stream (the reference imager), pixels.
        baseline: distance (m) from the reference imager to the second imager (or the projector) along
            the reference camera's +x axis; disparity d = fx * baseline / z (pixels).
        max_disparity: disparity search range in pixels (D435: 126), so the closest measurable depth is
            fx * baseline / max_disparity.
        color: intrinsics of the colour camera.
        T_depth_from_color: (4, 4) float64 pose of the colour camera in the depth camera's frame.
    """

    name: str
    depth: CameraIntrinsics
    baseline: float
    max_disparity: float
    color: CameraIntrinsics
    T_depth_from_color: np.ndarray

    @property
    def min_depth(self) -> float:
        """Closest measurable z (m): the disparity search limit."""
        return self.depth.fx * self.baseline / self.max_disparity

    def disparity(self, z: np.ndarray | float) -> np.ndarray:
        """Disparity in pixels of z-depth `z` (m)."""
        return self.depth.fx * self.baseline / np.asarray(z)

    def theoretical_rms(self, z: np.ndarray | float, subpixel: float) -> np.ndarray:
        """Intel's spatial-noise formula: RMS_z = z^2 * subpixel / (fx * baseline), metres."""
        return np.asarray(z) ** 2 * subpixel / (self.depth.fx * self.baseline)

    def with_intrinsics(self, depth: CameraIntrinsics) -> DepthCameraModel:
        """The same sensor with calibrated depth intrinsics."""
        return replace(self, depth=depth)


def _d435i(width: int, height: int) -> DepthCameraModel:
    # Depth: 87 x 58 deg at 16:9, 75 x 62 deg at 4:3 (Intel's datasheet). Colour: 69 x 42 deg at 16:9,
    # registered ~15 mm from the left imager along +x (the RGB module sits between the imagers).
    depth = _intrinsics(width, height, 87.0 if width / height > 1.5 else 75.0)
    color = _intrinsics(1920, 1080, 69.0, 42.0)
    return DepthCameraModel(
        name=f"d435i_{width}x{height}",
        depth=depth,
        baseline=0.050,
        max_disparity=126.0,
        color=color,
        T_depth_from_color=_translation(0.015),
    )


def _kinect_v1() -> DepthCameraModel:
    # Kinect v1: 640x480 depth, 57 x 43 deg, IR projector 75 mm from the IR camera; colour camera 25 mm away.
    depth = _intrinsics(640, 480, 57.0, 43.0)
    return DepthCameraModel(
        name="kinect_v1",
        depth=depth,
        baseline=0.075,
        max_disparity=1000.0,  # the structured-light minimum range (~0.4-0.5 m) is a range limit instead
        color=_intrinsics(640, 480, 62.0, 48.6),
        T_depth_from_color=_translation(0.025),
    )


CAMERA_MODELS = {
    "d435i_848x480": lambda: _d435i(848, 480),
    "d435i_640x480": lambda: _d435i(640, 480),
    "kinect_v1": _kinect_v1,
}


def camera_model(name: str) -> DepthCameraModel:
    """A sensor preset by name; ConfigError lists the known ones."""
    try:
        return CAMERA_MODELS[name]()
    except KeyError:
        raise ConfigError(f"config: unknown camera model {name!r}; available: {', '.join(CAMERA_MODELS)}") from None


def scaled(intrinsics: CameraIntrinsics, width: int, height: int) -> CameraIntrinsics:
    """Intrinsics of the same optics at another resolution (what a sensor's lower modes do)."""
    sx, sy = width / intrinsics.width, height / intrinsics.height
    return CameraIntrinsics(
        width, height, intrinsics.fx * sx, intrinsics.fy * sy,
        (intrinsics.cx + 0.5) * sx - 0.5, (intrinsics.cy + 0.5) * sy - 0.5,
    )
