"""Asset costs: procedural generation time per class, the same with appearance (materials, textures),
convex collision parts (convex_split) per mesh, and CoACD decomposition time per preset.

    python benchmarks/bench_assets.py [--samples 20] [--decompose mug,book,can] [--presets fast,default]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np

from scene_gen.assets.appearance import TEXTURED
from scene_gen.assets.collision import PRESETS, DecompositionCache
from scene_gen.assets.convex_split import split_convex
from scene_gen.assets.library import procedural_asset
from scene_gen.assets.procedural import generate_mesh, generator_names
from toolkit.taxonomy import tabletop_class


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--decompose", default="mug,book,bowl")
    ap.add_argument("--presets", default="fast,default")
    args = ap.parse_args()

    print(f"procedural generation, {args.samples} samples per class (ms per mesh, faces, watertight share)")
    times = []
    for name in generator_names():
        rng = np.random.default_rng(0)
        prior = tabletop_class(name).mean_size
        t0 = time.perf_counter()
        meshes = [generate_mesh(name, rng, prior) for _ in range(args.samples)]
        ms = (time.perf_counter() - t0) / args.samples * 1e3
        times.append(ms)
        faces = int(np.median([len(m.faces) for m in meshes]))
        tight = np.mean([m.is_watertight for m in meshes])
        print(f"  {name:<16} {ms:7.2f} ms  {faces:6d} faces  {tight:5.0%}")
    print(f"  median over {len(times)} classes: {statistics.median(times):.2f} ms, max {max(times):.2f} ms")

    print(f"procedural assets with appearance (materials, palette colours, texture atlas), no collision: "
          f"{args.samples} per class")
    full = []
    for name in generator_names():
        rng = np.random.default_rng(0)
        t0 = time.perf_counter()
        for _ in range(args.samples):
            procedural_asset(name, rng, collision=False)
        full.append((time.perf_counter() - t0) / args.samples * 1e3)
    print(f"  median over {len(full)} classes: {statistics.median(full):.2f} ms, max {max(full):.2f} ms per asset "
          f"(textured classes: {', '.join(sorted(TEXTURED))})")

    print("convex collision parts (convex_split, uncached), one mesh per class: ms per mesh, parts")
    split_ms, counts = [], []
    for name in generator_names():
        mesh = generate_mesh(name, np.random.default_rng(1), tabletop_class(name).mean_size)
        t0 = time.perf_counter()
        parts = split_convex(mesh.vertices, mesh.faces)
        split_ms.append((time.perf_counter() - t0) * 1e3)
        counts.append(len(parts))
    print(f"  median {statistics.median(split_ms):.0f} ms, mean {statistics.mean(split_ms):.0f} ms, max {max(split_ms):.0f} ms; "
          f"parts median {int(statistics.median(counts))}, max {max(counts)}")

    print("CoACD decomposition (s per mesh, hulls; then cache-hit ms)")
    with tempfile.TemporaryDirectory() as tmp:
        cache = DecompositionCache(tmp)
        for preset in args.presets.split(","):
            for name in args.decompose.split(","):
                mesh = generate_mesh(name, np.random.default_rng(1), tabletop_class(name).mean_size)
                t0 = time.perf_counter()
                d = cache.decompose(mesh.vertices, mesh.faces, PRESETS[preset])
                miss = time.perf_counter() - t0
                t0 = time.perf_counter()
                cache.decompose(mesh.vertices, mesh.faces, PRESETS[preset])
                hit = (time.perf_counter() - t0) * 1e3
                print(f"  {preset:<8} {name:<10} {len(mesh.faces):5d} faces  {miss:6.2f} s  {len(d):3d} hulls  hit {hit:5.1f} ms")


if __name__ == "__main__":
    main()
