"""Per-stage timings of `tabletop generate` for one scene at the default (vanilla) settings.

    python benchmarks/bench_pipeline.py [--scenes 3] [KEY=VALUE ...]

Prints, per stage, the median over scenes: compose (table + objects + placement), settle (MuJoCo,
including CoACD for pool meshes not yet in the cache: run twice for warm figures), render
(ms per view and rays/s), noise (ms per view), fuse (ms per integrated frame, extraction), label (us per point), write.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import (
    DatasetPaths,
    SceneResult,
    scene_jobs,
    tsdf_settings_of,
    write_scene,
)
from scene_gen.fusion.labelling import label_exact
from scene_gen.fusion.tsdf import TsdfFuser
from scene_gen.scenes.build import build_scene
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import intrinsics_of, scan_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cfg = resolve_generate_config("vanilla", None, tuple(args.overrides))
    s = cfg.sensor
    k = intrinsics_of(cfg.sensor)
    print(f"{os.cpu_count()} CPUs; {k.width}x{k.height} ({s.camera}, {s.renderer}, noise {s.noise.preset}), "
          f"{s.num_views} views, voxel {cfg.fusion.voxel_size * 1e3:.1f} mm")
    rows: dict[str, list[float]] = {k: [] for k in (
        "compose_s", "settle_s", "render_ms_per_view", "rays_per_s", "noise_ms_per_view", "integrate_ms_per_frame", "extract_ms",
        "label_us_per_point", "points", "triangles", "write_s", "total_s")}
    with tempfile.TemporaryDirectory() as tmp:
        paths = DatasetPaths(Path(tmp), cfg.output.variant)
        for job in scene_jobs(args.scenes, args.seed, cfg):
            t_all = time.perf_counter()
            built = build_scene(job.scene_id, job.seed, cfg)
            scene = built.scene
            rows["compose_s"].append(built.seconds["compose"])
            rows["settle_s"].append(built.seconds["settle"])
            renderer = make_renderer(s.renderer, scene)
            rows["triangles"].append(int(renderer.geometry.face_offset[-1]))
            scanned = list(scan_scene(scene, s, job.seed, renderer))
            views = [v.measured for v in scanned]
            cameras = tuple(v.clean.camera for v in scanned)
            render = statistics.fmean(v.render_seconds for v in scanned)
            rows["render_ms_per_view"].append(render * 1e3)
            rows["rays_per_s"].append(k.width * k.height / render)
            rows["noise_ms_per_view"].append(statistics.fmean(v.noise_seconds for v in scanned) * 1e3)
            fuser = TsdfFuser(tsdf_settings_of(cfg))
            t = time.perf_counter()
            for v in views:
                fuser.integrate(v)
            rows["integrate_ms_per_frame"].append((time.perf_counter() - t) / len(views) * 1e3)
            t = time.perf_counter()
            points = fuser.extract()
            rows["extract_ms"].append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            cloud = label_exact(scene, points, cfg.labels.max_distance, geometry=renderer.geometry)
            rows["label_us_per_point"].append((time.perf_counter() - t) / max(len(cloud), 1) * 1e6)
            rows["points"].append(len(cloud))
            result = SceneResult(job=job, scene=scene, cameras=cameras, cloud=cloud, skipped=())
            rows["write_s"].append(write_scene(result, cfg, args.seed, "vanilla", paths))
            rows["total_s"].append(time.perf_counter() - t_all)
    print(f"median over {args.scenes} scenes:")
    for name, values in rows.items():
        m = statistics.median(values)
        print(f"  {name:<24} {m:>12,.2f}" if m < 1e5 else f"  {name:<24} {m:>12,.0f}")


if __name__ == "__main__":
    main()
