"""From a finished (settled) scene to its labelled TO-Scene cloud: scan, fuse, label, crop, resample.

`scan_and_fuse` is the one implementation of these stages: `tabletop generate` (through
`scene_gen.dataset.runner.make_scene`) and the Python API (`scene_gen.api`) both call it, so a scene
composed by hand goes through exactly the stages a generated one does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scene_gen.fusion.crop import crop_to_table
from scene_gen.fusion.density import resample_density
from scene_gen.fusion.labelling import label_exact, label_from_masks
from scene_gen.fusion.prethin import thin_far_background
from scene_gen.fusion.quality import cloud_quality
from scene_gen.fusion.tsdf import TsdfFuser, TsdfSettings
from scene_gen.scenes.build import SceneFailed
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene
from toolkit.contracts import Camera, LabelledCloud, RenderedView, Scene


@dataclass(frozen=True, eq=False)
class ScannedScene:
    """What scanning and fusing one scene gives.

    Attributes:
        cloud: the labelled cloud as written to TO-Scene (world frame, metres, z up).
        cameras: the true camera of every view (T_world_from_camera, OpenCV axes).
        tracked_cameras: the poses fusion used (== cameras without simulated pose error).
        views: the measured views (RGB, float32 z-depth in metres, instance masks) when `keep_views`
            (or the config's realistic labels / quality report need them), else ().
        quality: CloudQuality.as_dict() when `output.quality_report` is on, else None.
        seconds: wall seconds per stage: render, noise, fuse, label.
    """

    cloud: LabelledCloud
    cameras: tuple[Camera, ...]
    tracked_cameras: tuple[Camera, ...]
    views: tuple[RenderedView, ...] = ()
    quality: dict[str, Any] | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    clean_views: tuple[RenderedView, ...] = ()  # the renderer's views at the true poses, when `keep_views`


def tsdf_settings_of(cfg) -> TsdfSettings:
    """The TSDF settings of a GenerateConfig's `fusion` section."""
    f = cfg.fusion
    return TsdfSettings(voxel_size=f.voxel_size, trunc_voxels=f.trunc_voxels, depth_max=f.depth_max,
                        min_views=f.min_views, device=f.device, depth_filter=f.depth_filter,
                        filter_kernel=f.filter_kernel, filter_sigma=f.filter_sigma,
                        filter_spatial_sigma=f.filter_spatial_sigma)


def label_points(scene: Scene, points, views, cfg, geometry) -> LabelledCloud:
    """Labels of the fused points by the configured method (views: the measured views, for mask votes)."""
    if cfg.labels.method == "realistic":
        return label_from_masks(points, views, cfg.labels.vote_tolerance, cfg.labels.vote_tolerance_z2)
    return label_exact(scene, points, cfg.labels.max_distance, geometry=geometry)


def scan_and_fuse(scene: Scene, cfg, seed: int, keep_views: bool = False) -> ScannedScene:
    """Scan `scene` with `cfg.sensor` (views and noise drawn from `seed`), fuse the views (TSDF), label the
    points, crop to the table and resample the density, under a GenerateConfig `cfg`. Same inputs -> same
    bytes. SceneFailed when fusion gives fewer than `fusion.min_points` points."""
    renderer = make_renderer(cfg.sensor.renderer, scene)
    fuser = TsdfFuser(tsdf_settings_of(cfg))
    render_s = noise_s = fuse_s = 0.0
    cameras, tracked = [], []
    keep = keep_views or cfg.labels.method == "realistic" or cfg.output.quality_report
    measured, clean = [], []
    views_with_depth = 0
    try:
        for view in scan_scene(scene, cfg.sensor, seed, renderer):
            views_with_depth += bool(np.any(view.measured.depth > 0))
            render_s += view.render_seconds
            noise_s += view.noise_seconds
            cameras.append(view.clean.camera)
            tracked.append(view.measured.camera)
            if keep:
                measured.append(view.measured)
                clean.append(view.clean)
            tb = time.perf_counter()
            fuser.integrate(view.measured)
            fuse_s += time.perf_counter() - tb
        t2 = time.perf_counter()
        points = fuser.extract()
        fuse_s += time.perf_counter() - t2
    finally:
        fuser.release()  # its grid serves the next scene of this process (scene_gen.fusion.tsdf: grid pool)
    if len(points.xyz) < cfg.fusion.min_points:
        raise SceneFailed(scene.scene_id, [f"fusion gave {len(points.xyz)} points (< fusion.min_points = "
                                           f"{cfg.fusion.min_points}); views with valid depth: "
                                           f"{views_with_depth} of {len(cameras)}"])

    t3 = time.perf_counter()
    if cfg.labels.method == "exact" and not cfg.output.quality_report:
        # identical output, fewer closest-surface queries (scene_gen.fusion.prethin)
        points = thin_far_background(points, scene, cfg.labels.max_distance, cfg.density.background_voxel,
                                     cfg.density.crop_margin)
    cloud = label_points(scene, points, measured, cfg, renderer.geometry)
    quality = None
    if cfg.output.quality_report:
        exact = cloud if cfg.labels.method == "exact" else label_exact(scene, points, cfg.labels.max_distance,
                                                                       renderer.geometry)
        realistic = cloud if cfg.labels.method == "realistic" else label_from_masks(
            points, measured, cfg.labels.vote_tolerance, cfg.labels.vote_tolerance_z2)
        quality = cloud_quality(exact, renderer.geometry, clean, depth_max=cfg.fusion.depth_max,
                                realistic=realistic, seed=seed).as_dict()
    cloud = resample_density(crop_to_table(cloud, scene, cfg.density.crop_margin), cfg.density, seed)
    seconds = {"render": render_s, "noise": noise_s, "fuse": fuse_s, "label": time.perf_counter() - t3}
    return ScannedScene(cloud=cloud, cameras=tuple(cameras), tracked_cameras=tuple(tracked),
                        views=tuple(measured) if keep_views else (), quality=quality, seconds=seconds,
                        clean_views=tuple(clean) if keep_views else ())
