"""Camera placement: look-at poses and orbit scans around a table."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from toolkit.contracts import Camera, CameraIntrinsics
from toolkit.vis.splat import look_at  # noqa: F401 - the one OpenCV look-at pose, re-exported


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


def _aim_targets(rng: np.random.Generator, n: int, table_top_height: float, table_top_size: tuple[float, float],
                 spread: float) -> np.ndarray:
    """(n, 3) random aim points on the table top within `spread` of its half-size."""
    half = np.asarray(table_top_size) / 2.0
    xy = rng.uniform(-1, 1, (n, 2)) * half * spread
    return np.column_stack([xy, np.full(n, table_top_height)])


def _spherical(azimuth: np.ndarray, elevation: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """(n, 3) offsets at the given azimuths/elevations (radians) and distances."""
    return dist[:, None] * np.column_stack(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
    )


def _cameras(names_eyes_targets, intrinsics: CameraIntrinsics, roll: np.ndarray | None = None) -> tuple[Camera, ...]:
    cams = []
    for i, (eye, target) in enumerate(names_eyes_targets):
        T = look_at(eye, target)
        if roll is not None and roll[i] != 0.0:
            T[:3, :3] = T[:3, :3] @ _rot_z(roll[i])
        cams.append(Camera(name=f"view{i:03d}", intrinsics=intrinsics, T_world_from_camera=T))
    return tuple(cams)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class HemisphereScan:
    """Views spread evenly over a band of the hemisphere above the table (golden-angle spiral).

    Attributes:
        num_views: number of views.
        distance: (min, max) camera-to-target distance, metres.
        elevation_deg: (min, max) elevation of the camera above the target, degrees; views are spaced
            evenly in sin(elevation) (equal-area on the sphere) and by the golden angle in azimuth.
        target_spread: share (0-1) of the table half-size within which targets are sampled.
    """

    num_views: int
    distance: tuple[float, float]
    elevation_deg: tuple[float, float]
    target_spread: float = 0.6

    def cameras(self, rng: np.random.Generator, intrinsics: CameraIntrinsics, table_top_height: float,
                table_top_size: tuple[float, float]) -> tuple[Camera, ...]:
        n = self.num_views
        lo, hi = np.sin(np.deg2rad(self.elevation_deg))
        frac = (np.arange(n) + rng.uniform(0.25, 0.75, n)) / n
        elevation = np.arcsin(lo + (hi - lo) * frac)
        azimuth = rng.uniform(0, 2 * np.pi) + np.arange(n) * np.pi * (3.0 - np.sqrt(5.0))
        dist = rng.uniform(*self.distance, n)
        targets = _aim_targets(rng, n, table_top_height, table_top_size, self.target_spread)
        eyes = targets + _spherical(azimuth, elevation, dist)
        return _cameras(zip(eyes, targets, strict=True), intrinsics)


@dataclass(frozen=True)
class HandheldArc:
    """A hand-held sweep: one continuous arc around the table with smooth height/distance changes and jitter.

    Attributes:
        num_views: frames along the arc (evenly spaced in time).
        distance: (min, max) distance to the table centre, metres; varies smoothly along the arc.
        elevation_deg: (min, max) elevation, degrees; varies smoothly along the arc.
        arc_deg: length of the arc in azimuth, degrees (360 = all the way round).
        position_jitter: sigma (m) of the hand's shake added to each frame's position.
        aim_jitter: sigma (m) of the aim point on the table around its centre.
        roll_jitter_deg: sigma (deg) of the camera's roll about its optical axis.
    """

    num_views: int
    distance: tuple[float, float]
    elevation_deg: tuple[float, float]
    arc_deg: float = 270.0
    position_jitter: float = 0.01
    aim_jitter: float = 0.05
    roll_jitter_deg: float = 3.0

    def cameras(self, rng: np.random.Generator, intrinsics: CameraIntrinsics, table_top_height: float,
                table_top_size: tuple[float, float]) -> tuple[Camera, ...]:
        n = self.num_views
        t = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
        start = rng.uniform(0, 2 * np.pi)
        direction = rng.choice([-1.0, 1.0])
        azimuth = start + direction * np.deg2rad(self.arc_deg) * t
        phase = rng.uniform(0, 2 * np.pi, 2)
        wave = 0.5 + 0.5 * np.sin(2 * np.pi * t[:, None] * np.array([1.0, 1.5]) + phase)  # (n, 2) in 0-1
        dist = self.distance[0] + (self.distance[1] - self.distance[0]) * wave[:, 0]
        elevation = np.deg2rad(self.elevation_deg[0] + (self.elevation_deg[1] - self.elevation_deg[0]) * wave[:, 1])
        targets = np.array([0.0, 0.0, table_top_height]) + np.column_stack(
            [rng.normal(0, self.aim_jitter, (n, 2)), np.zeros(n)])
        eyes = targets + _spherical(azimuth, elevation, dist) + rng.normal(0, self.position_jitter, (n, 3))
        roll = np.deg2rad(rng.normal(0, self.roll_jitter_deg, n))
        return _cameras(zip(eyes, targets, strict=True), intrinsics, roll)


@dataclass(frozen=True)
class PoseError:
    """Camera tracking error: what fusion is told differs from where the camera was.

    Drift is a random walk accumulated over the sequence (each view adds a step); jitter is
    independent per view. Translations in metres, rotations in degrees (as rotation-vector sigmas).
    """

    translation_jitter: float = 0.0
    rotation_jitter_deg: float = 0.0
    translation_drift: float = 0.0
    rotation_drift_deg: float = 0.0

    @property
    def is_zero(self) -> bool:
        return not (self.translation_jitter or self.rotation_jitter_deg or self.translation_drift or self.rotation_drift_deg)

    def apply(self, cameras: tuple[Camera, ...], rng: np.random.Generator) -> tuple[Camera, ...]:
        """The cameras as a tracker would report them (same names and intrinsics, perturbed poses)."""
        if self.is_zero:
            return cameras
        n = len(cameras)
        dt = np.cumsum(rng.normal(0, self.translation_drift, (n, 3)), axis=0) + rng.normal(0, self.translation_jitter, (n, 3))
        dr = (np.cumsum(rng.normal(0, np.deg2rad(self.rotation_drift_deg), (n, 3)), axis=0)
              + rng.normal(0, np.deg2rad(self.rotation_jitter_deg), (n, 3)))
        out = []
        for cam, t, r in zip(cameras, dt, dr, strict=True):
            T = cam.T_world_from_camera.copy()
            T[:3, :3] = Rotation.from_rotvec(r).as_matrix() @ T[:3, :3]
            T[:3, 3] += t
            out.append(Camera(name=cam.name, intrinsics=cam.intrinsics, T_world_from_camera=T))
        return tuple(out)
