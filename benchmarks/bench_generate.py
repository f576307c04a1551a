"""Scenes per hour of `tabletop generate` on this machine, for both presets, and the 1 -> 2 worker speed-up.

    python benchmarks/bench_generate.py [--scenes 6] [--presets vanilla,crowd] [--workers 1,2] [KEY=VALUE ...]

Each run starts from an empty folder with a warm CoACD cache (the same scenes are made once first) at the
default scan (D435i 848x480, 8 views, d435i noise, 4 mm voxels). Prints s/scene, scenes/hour and the
per-stage share of the time for every (preset, workers) pair, then the speed-up of 2 workers over 1.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import STAGES, generate_dataset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=6)
    ap.add_argument("--presets", default="vanilla,crowd")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    print(f"{os.cpu_count()} CPUs; {args.scenes} scenes per run; overrides: {' '.join(args.overrides) or '(none)'}")
    for preset in args.presets.split(","):
        cfg = resolve_generate_config(preset, None, tuple(args.overrides))
        with tempfile.TemporaryDirectory() as tmp:  # the same scenes once first: every pool mesh's CoACD hulls cached
            generate_dataset(Path(tmp) / "warm", args.scenes, seed=1, cfg=cfg, preset=preset, progress=False, workers=2)
        per_scene = {}
        for w in (int(x) for x in args.workers.split(",")):
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                s = generate_dataset(Path(tmp) / "ds", args.scenes, seed=1, cfg=cfg, preset=preset, progress=False, workers=w)
                wall = time.perf_counter() - t
            per_scene[w] = wall / max(s.written, 1)
            total = sum(s.seconds.values()) or 1.0
            shares = ", ".join(f"{st} {100 * s.seconds[st] / total:.0f}%" for st in STAGES)
            print(f"  {preset:<8} workers {w}: {per_scene[w]:5.2f} s/scene = {3600 / per_scene[w]:6.0f} scenes/hour "
                  f"({s.written} written, {s.failed} failed, {s.points / max(s.written, 1):,.0f} points/scene)")
            print(f"           stage share (CPU time in the workers): {shares}")
        if 1 in per_scene and 2 in per_scene:
            print(f"  {preset:<8} speed-up 1 -> 2 workers: x{per_scene[1] / per_scene[2]:.2f}")


if __name__ == "__main__":
    main()
