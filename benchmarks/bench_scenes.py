"""Scene composition and MuJoCo settling: placement and settle time per scene, both presets.

    python benchmarks/bench_scenes.py [--scenes 10] [--collision convex|auto|fast] [KEY=VALUE ...]

The first run with `auto`/`fast` collision also pays for CoACD on every new pool asset (cached on disk
afterwards); run twice to see the warm figures.
"""

from __future__ import annotations

import argparse
import statistics
import time

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.scenes.build import settle_settings_of
from scene_gen.scenes.compose import compose_scene
from scene_gen.scenes.settle import settle
from toolkit.seeding import derive_seed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--collision", default="convex")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    for preset in ("vanilla", "crowd"):
        cfg = resolve_generate_config(preset, None, (f"physics.collision={args.collision}", *args.overrides))
        place, settle_s, steps, objects = [], [], [], []
        for k in range(args.scenes):
            t0 = time.perf_counter()
            composed = compose_scene(f"id{k}", derive_seed(args.seed, "scene", k), cfg.scene)
            place.append(time.perf_counter() - t0)
            report = settle(composed.scene, settle_settings_of(cfg.physics))
            settle_s.append(report.wall_time)
            steps.append(report.steps)
            objects.append(len(composed.scene.objects))
        print(f"{preset:<8} {args.scenes} scenes, {statistics.median(objects):.0f} objects (median), collision {args.collision}")
        print(f"  placement  median {statistics.median(place) * 1e3:8.1f} ms   max {max(place) * 1e3:8.1f} ms")
        print(f"  settle     median {statistics.median(settle_s) * 1e3:8.1f} ms   max {max(settle_s) * 1e3:8.1f} ms"
              f"   ({statistics.median(steps):.0f} steps median)")


if __name__ == "__main__":
    main()
