"""One scene's scan: cameras along a trajectory, rendered, made noisy per view, poses as tracked.

`scan_scene(scene, cfg, seed)` yields `ScannedView`s; their generators are fixed by the scene seed:
cameras from make_rng(seed, "cameras"), tracking error from make_rng(seed, "pose-error"), the noise of
view i from noise.view_rng(seed, i). So a view's bytes do not depend on which other views are made.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, replace

from scene_gen.sensor.camera_models import DepthCameraModel, camera_model, scaled
from scene_gen.sensor.config import SensorConfig
from scene_gen.sensor.noise import apply_noise, view_rng
from scene_gen.sensor.renderer import Renderer, make_renderer
from scene_gen.sensor.trajectory import HandheldArc, HemisphereScan, OrbitScan, PoseError
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView, Scene
from toolkit.seeding import make_rng
from toolkit.taxonomy import class_name


def sensor_of(cfg: SensorConfig) -> DepthCameraModel:
    return camera_model(cfg.camera)


def intrinsics_of(cfg: SensorConfig) -> CameraIntrinsics:
    """Depth-stream intrinsics at the configured resolution (the camera's own when width = height = 0)."""
    k = sensor_of(cfg).depth
    if (cfg.width or k.width, cfg.height or k.height) == (k.width, k.height):
        return k
    return scaled(k, cfg.width or k.width, cfg.height or k.height)


def trajectory_of(cfg: SensorConfig):
    if cfg.trajectory == "orbit":
        return OrbitScan(cfg.num_views, cfg.distance, cfg.elevation_deg, cfg.target_spread)
    if cfg.trajectory == "hemisphere":
        return HemisphereScan(cfg.num_views, cfg.distance, cfg.elevation_deg, cfg.target_spread)
    return HandheldArc(cfg.num_views, cfg.distance, cfg.elevation_deg, cfg.arc_deg, position_jitter=cfg.handheld_jitter)


def pose_error_of(cfg: SensorConfig) -> PoseError:
    p = cfg.pose_error
    return PoseError(p.translation_jitter, p.rotation_jitter_deg, p.translation_drift, p.rotation_drift_deg)


def plan_cameras(scene: Scene, cfg: SensorConfig, seed: int) -> tuple[tuple[Camera, ...], tuple[Camera, ...]]:
    """(true cameras, cameras as tracked) of a scene's scan."""
    cams = trajectory_of(cfg).cameras(make_rng(seed, "cameras"), intrinsics_of(cfg), scene.table_top_height,
                                      scene.table_top_size)
    return cams, pose_error_of(cfg).apply(cams, make_rng(seed, "pose-error"))


def material_by_instance(scene: Scene, cfg: SensorConfig) -> dict[int, str]:
    """Instance id -> material name for the objects whose class the noise config names."""
    by_class = cfg.noise.material_of()
    if not by_class:
        return {}
    return {o.instance_id: by_class[class_name(o.class_id)] for o in scene.objects if class_name(o.class_id) in by_class}


@dataclass(frozen=True, eq=False)
class ScannedView:
    """One view of a scan.

    clean: the renderer's output at the true pose (ground-truth depth, ids, normals).
    measured: what the sensor reports: noisy depth (and colour) with the tracked camera pose; its
        instance/semantic/normal images are the clean ones (ground truth of the surface per pixel).
    """

    index: int
    clean: RenderedView
    measured: RenderedView
    render_seconds: float = 0.0
    noise_seconds: float = 0.0


def _timed_render(renderer: Renderer, camera: Camera) -> tuple[RenderedView, float]:
    t0 = time.perf_counter()
    view = renderer.render(camera)
    return view, time.perf_counter() - t0


def scan_scene(scene: Scene, cfg: SensorConfig, seed: int, renderer: Renderer | None = None) -> Iterator[ScannedView]:
    """Render and corrupt every view of the scene's scan, one at a time.

    With a renderer that may render from another thread (`render_in_thread`: the ray caster, whose
    kernels release the GIL), view i + 1 is rendered in a helper thread while view i is made noisy
    and consumed (fused) by the caller: the single-threaded stages then overlap the render. Each
    view's bytes are those of a serial scan (a view depends only on its camera and its own noise
    generator), and the views come out in order."""
    renderer = renderer or make_renderer(cfg.renderer, scene)
    sensor = sensor_of(cfg)
    materials = material_by_instance(scene, cfg)
    cameras, tracked = plan_cameras(scene, cfg, seed)
    if not cameras:
        return
    pool = None
    if getattr(renderer, "render_in_thread", False) and len(cameras) > 1:
        from concurrent.futures import ThreadPoolExecutor

        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="scan-render")
    try:
        pending = pool.submit(_timed_render, renderer, cameras[0]) if pool else None
        for i, (cam, seen) in enumerate(zip(cameras, tracked, strict=True)):
            if pool is not None:
                clean, render_s = pending.result()
                if i + 1 < len(cameras):
                    pending = pool.submit(_timed_render, renderer, cameras[i + 1])
            else:
                clean, render_s = _timed_render(renderer, cam)
            t1 = time.perf_counter()
            measured = apply_noise(clean, sensor, cfg.noise, view_rng(seed, i), materials)
            if seen is not cam:
                measured = replace(measured, camera=seen)
            yield ScannedView(i, clean, measured, render_s, time.perf_counter() - t1)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
