"""Camera placement: look-at poses and orbit scans around a table."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.contracts import Camera, CameraIntrinsics
from toolkit.errors import ContractError


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_from_camera (4x4 float64) of an OpenCV camera at `eye` whose +z axis points at `target`.

    The camera's +y (image down) is as close to world -`up` as the viewing direction allows.
    """
    eye = np.asarray(eye, np.float64)
    z = np.asarray(target, np.float64) - eye
    norm = np.linalg.norm(z)
    if norm < 1e-9:
        raise ContractError("look_at: eye and target coincide")
    z /= norm
    x = np.cross(z, np.asarray(up, np.float64))
    if np.linalg.norm(x) < 1e-9:
        raise ContractError("look_at: viewing direction is parallel to the up vector")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


@dataclass(frozen=True)
class OrbitScan:
    """Views spread evenly in azimuth around the table, each aimed at a random point on its top.

    Attributes:
        num_views: number of views.
        distance: (min, max) camera-to-target distance, metres.
        elevation_deg: (min, max) angle of the viewing ray below the horizontal, degrees.
        target_spread: share (0-1) of the table half-size within which targets are sampled.
    """

    num_views: int
    distance: tuple[float, float]
    elevation_deg: tuple[float, float]
    target_spread: float = 0.6

    def cameras(
        self,
        rng: np.random.Generator,
        intrinsics: CameraIntrinsics,
        table_top_height: float,
        table_top_size: tuple[float, float],
    ) -> tuple[Camera, ...]:
        phase = rng.uniform(0.0, 2.0 * np.pi)
        step = 2.0 * np.pi / self.num_views
        half = np.asarray(table_top_size) / 2.0
        cams = []
        for i in range(self.num_views):
            azimuth = phase + i * step + rng.uniform(-0.25, 0.25) * step
            elevation = np.deg2rad(rng.uniform(*self.elevation_deg))
            dist = rng.uniform(*self.distance)
            target = np.array([*(rng.uniform(-1, 1, 2) * half * self.target_spread), table_top_height])
            offset = dist * np.array(
                [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
            )
            cams.append(Camera(name=f"view{i:03d}", intrinsics=intrinsics, T_world_from_camera=look_at(target + offset, target)))
        return tuple(cams)
