"""Memory over a long run: peak RSS after 20 scenes and after N scenes of one in-process run (1 worker).

    python benchmarks/bench_memory.py [--scenes 200] [KEY=VALUE ...]

The run is made in two calls on the same folder: 20 scenes, then (resuming) up to N, in this process, so
the second peak shows whether anything accumulates over the remaining scenes. Default settings are a
small scan (424x240, 4 views) so that 200 scenes take minutes; the pipeline's code paths are the same.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import generate_dataset

SMALL = ("sensor.width=424", "sensor.height=240", "sensor.num_views=4", "physics.collision=convex")


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=200)
    ap.add_argument("--first", type=int, default=20)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cfg = resolve_generate_config("vanilla", None, SMALL + tuple(args.overrides))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        generate_dataset(Path(tmp), args.first, seed=3, cfg=cfg, progress=False)
        first = peak_mb()
        print(f"after {args.first} scenes: peak RSS {first:.0f} MB ({time.perf_counter() - t:.0f} s)")
        s = generate_dataset(Path(tmp), args.scenes, seed=3, cfg=cfg, progress=False)
        last = peak_mb()
        print(f"after {args.scenes} scenes: peak RSS {last:.0f} MB ({time.perf_counter() - t:.0f} s, "
              f"{s.written} more written, {s.failed} failed)")
        print(f"growth: {100 * (last - first) / first:+.1f} % (acceptance: within 10 %)")


if __name__ == "__main__":
    main()
