"""Cold-cache settle time: `tabletop generate` of a few scenes with an empty collision cache.

    TABLETOP_CACHE=$(mktemp -d) python benchmarks/bench_settle.py [--scenes 5] [--preset vanilla] [KEY=VALUE ...]

A fresh machine has no CoACD cache, so every new pool mesh that is not nearly convex used to be
decomposed on first use. Prints wall time per scene and every stage's seconds (CPU time in the worker),
1 worker. Set TABLETOP_CACHE to an empty folder for a cold run (the script refuses a non-empty one
unless --warm is given).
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
    ap.add_argument("--scenes", type=int, default=5)
    ap.add_argument("--preset", default="vanilla")
    ap.add_argument("--warm", action="store_true", help="allow a non-empty TABLETOP_CACHE")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cache = os.environ.get("TABLETOP_CACHE")
    if not cache:
        raise SystemExit("bench_settle: set TABLETOP_CACHE to an empty folder (TABLETOP_CACHE=$(mktemp -d))")
    if any(Path(cache).iterdir()) and not args.warm:
        raise SystemExit(f"bench_settle: TABLETOP_CACHE={cache} is not empty; pass --warm to time a warm cache")
    cfg = resolve_generate_config(args.preset, None, tuple(args.overrides))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        s = generate_dataset(Path(tmp) / "ds", args.scenes, seed=1, cfg=cfg, preset=args.preset, progress=False, workers=1)
        wall = time.perf_counter() - t
    print(f"{args.preset}: {args.scenes} scenes, {s.written} written, {s.failed} failed; wall {wall:.1f} s "
          f"= {wall / max(s.written, 1):.2f} s/scene")
    print("  stage seconds: " + ", ".join(f"{st} {s.seconds[st]:.2f}" for st in STAGES))


if __name__ == "__main__":
    main()
