"""Fusion and labelling speed on a D435i-noise scan of one vanilla scene at 848x480, 4 mm voxels.

    python benchmarks/bench_fusion.py [--views 8] [--seed 123] [KEY=VALUE ...]

Prints ms per frame for the depth pre-filter, for VoxelBlockGrid integration alone and for the whole
`TsdfFuser.integrate` (filter + integration), the extraction, and us per point for exact labelling,
realistic (mask-vote) labelling and density resampling, plus the quality report's seconds.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import tsdf_settings_of
from scene_gen.fusion.density import resample_density
from scene_gen.fusion.labelling import label_exact, label_from_masks
from scene_gen.fusion.quality import cloud_quality
from scene_gen.fusion.tsdf import TsdfFuser
from scene_gen.scenes.build import build_scene
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=8)
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cfg = resolve_generate_config("vanilla", None, ("physics.collision=convex", f"sensor.num_views={args.views}",
                                                    *args.overrides))
    scene = build_scene("bench", args.seed, cfg).scene
    renderer = make_renderer("raycast", scene)
    views = list(scan_scene(scene, cfg.sensor, args.seed, renderer))
    measured = [v.measured for v in views]
    k = measured[0].camera.intrinsics
    settings = tsdf_settings_of(cfg)
    print(f"{os.cpu_count()} CPUs; {k.width}x{k.height}, {len(views)} views, noise {cfg.sensor.noise.preset}, "
          f"voxel {settings.voxel_size * 1e3:.0f} mm, filter {settings.depth_filter}")

    fuser = TsdfFuser(settings)
    t = time.perf_counter()
    for v in measured:
        fuser.filtered_depth(v.depth)
    filt = (time.perf_counter() - t) / len(measured) * 1e3
    raw = TsdfFuser(dataclasses.replace(settings, depth_filter="none"))
    t = time.perf_counter()
    for v in measured:
        raw.integrate(v)
    integ = (time.perf_counter() - t) / len(measured) * 1e3
    t = time.perf_counter()
    for v in measured:
        fuser.integrate(v)
    whole = (time.perf_counter() - t) / len(measured) * 1e3
    t = time.perf_counter()
    points = fuser.extract()
    extract = (time.perf_counter() - t) * 1e3
    n = len(points.xyz)
    t = time.perf_counter()
    exact = label_exact(scene, points, cfg.labels.max_distance, geometry=renderer.geometry)
    exact_us = (time.perf_counter() - t) / n * 1e6
    t = time.perf_counter()
    realistic = label_from_masks(points, measured, cfg.labels.vote_tolerance, cfg.labels.vote_tolerance_z2)
    real_us = (time.perf_counter() - t) / n * 1e6
    t = time.perf_counter()
    thin = resample_density(exact, cfg.density, args.seed)
    dens_us = (time.perf_counter() - t) / n * 1e6
    t = time.perf_counter()
    q = cloud_quality(exact, renderer.geometry, [v.clean for v in views], depth_max=settings.depth_max, realistic=realistic)
    quality_s = time.perf_counter() - t
    print(f"  depth pre-filter                 {filt:8.1f} ms/frame")
    print(f"  VoxelBlockGrid.integrate alone   {integ:8.1f} ms/frame")
    print(f"  TsdfFuser.integrate (filter+int) {whole:8.1f} ms/frame   (target <= 50)")
    print(f"  extract                          {extract:8.1f} ms ({n:,} points)")
    print(f"  exact labelling                  {exact_us:8.2f} us/point (target <= 3)")
    print(f"  realistic (mask-vote) labelling  {real_us:8.2f} us/point")
    print(f"  density resampling               {dens_us:8.2f} us/point ({len(thin):,} points kept)")
    print(f"  quality report                   {quality_s:8.2f} s: accuracy median {q.accuracy_median * 1e3:.2f} mm, "
          f"completeness {q.completeness:.3f}, realistic-vs-exact {q.label_agreement:.4f}")


if __name__ == "__main__":
    main()
