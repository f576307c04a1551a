"""Configuration of a scan: which sensor, which renderer, which path, which noise and tracking error."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from scene_gen.sensor.camera_models import CAMERA_MODELS
from scene_gen.sensor.noise import DepthNoiseConfig, expand_noise_preset
from toolkit.config import check, in_range, non_negative, ordered_pair


@dataclass(frozen=True)
class PoseErrorConfig:
    """Tracking error of the recorded camera poses (see trajectory.PoseError). Metres and degrees."""

    translation_jitter: float = field(default=0.0, metadata=in_range(0.0, 0.5))
    rotation_jitter_deg: float = field(default=0.0, metadata=in_range(0.0, 30.0))
    translation_drift: float = field(default=0.0, metadata=in_range(0.0, 0.5))
    rotation_drift_deg: float = field(default=0.0, metadata=in_range(0.0, 30.0))


@dataclass(frozen=True)
class SensorConfig:
    """The scan of one scene.

    camera: a preset of scene_gen.sensor.camera_models (D435i depth stream at 848x480 by default).
    width/height: 0 = the camera's own resolution; otherwise its optics scaled to this size.
    trajectory: orbit (even azimuths), hemisphere (golden-angle spiral over an elevation band) or
        handheld (one continuous arc with jitter, `arc_deg` long).
    distance: camera-to-target distance range (m); elevation_deg: range above the horizontal (deg).
    renderer: raycast (Open3D, no GL) or pyrender (OpenGL, extra `gl`).
    noise: the depth noise model; `noise.preset` (ideal, d435i, kinect_v1) fills every field not given.
    pose_error: tracking error of the poses given to fusion (the views are rendered at the true poses).
    """

    camera: str = field(default="d435i_848x480", metadata=check(lambda v: v in CAMERA_MODELS, f"one of {', '.join(CAMERA_MODELS)}"))
    width: int = field(default=0, metadata=check(lambda v: v == 0 or 16 <= v <= 8192, "0 or a width in [16, 8192]"))
    height: int = field(default=0, metadata=check(lambda v: v == 0 or 16 <= v <= 8192, "0 or a height in [16, 8192]"))
    trajectory: Literal["orbit", "hemisphere", "handheld"] = "orbit"
    num_views: int = field(default=8, metadata=in_range(1, 1000))
    distance: tuple[float, float] = field(default=(0.4, 1.0), metadata=ordered_pair(0.1, 10.0))
    elevation_deg: tuple[float, float] = field(default=(35.0, 65.0), metadata=ordered_pair(5.0, 89.0))
    target_spread: float = field(default=0.6, metadata=in_range(0.0, 1.0))
    arc_deg: float = field(default=270.0, metadata=in_range(10.0, 720.0))
    handheld_jitter: float = field(default=0.01, metadata=non_negative())
    renderer: Literal["raycast", "pyrender"] = "raycast"
    noise: DepthNoiseConfig = DepthNoiseConfig()
    pose_error: PoseErrorConfig = PoseErrorConfig()


def expand_sensor_presets(data: dict[str, Any]) -> dict[str, Any]:
    """Fill `sensor.noise` of a whole-config mapping from its preset (explicit keys win)."""
    sensor = data.get("sensor", {})
    if not isinstance(sensor, dict) or not isinstance(sensor.get("noise", {}), dict):
        return data  # not a mapping: the config loader reports it with the key's name
    return {**data, "sensor": {**sensor, "noise": expand_noise_preset(dict(sensor.get("noise", {})))}}
