"""Seconds per generated scene, one worker, for the default scene and the three-source mix: warm and fresh.

    python benchmarks/bench_scene_speed.py [--scenes 8] [--configs defaults,room,mix] [KEY=VALUE ...]

Configurations (all `vanilla`, default D435i scan 848x480, 8 views, 4 mm fusion):
  defaults  the generator's defaults
  room      defaults + scene.room=true
  mix       defaults + scene.room=true + scene.sources=procedural:1,ycb:1,LIB:1, where LIB is a library
            that `tabletop assets import` makes from a folder in the layout real libraries ship
            (textured OBJ + shipped convex pieces + MJCF masses; tests/scene_gen/library_fixtures.py)

Each measurement runs in a new Python process, as `tabletop generate` would, and times every scene
(make + write) on its own:
  warm   the disk caches (CoACD hulls, resting poses, numba kernels) hold everything from a first run
         of the same scenes; the process memos start empty. Prints the median, mean and first scene.
  fresh  an empty cache folder (TABLETOP_CACHE): what a new machine's first run costs. Prints the mean.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {
    "defaults": (),
    "room": ("scene.room=true",),
    "mix": ("scene.room=true", "scene.sources=procedural:1,ycb:1,{LIB}:1"),
}


def child(overrides: list[str], scenes: int, out: Path, result: Path) -> None:
    """Generate `scenes` scenes in this process, timing each; write the list of seconds to `result`."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import DatasetPaths, _run_record, prepare_output, run_job, scene_jobs

    t0 = time.perf_counter()
    cfg = resolve_generate_config("vanilla", None, tuple(overrides))
    setup = time.perf_counter() - t0
    paths = DatasetPaths(root=out, variant=cfg.output.variant)
    prepare_output(out, _run_record(scenes, 1, "vanilla", cfg), paths, overwrite=False)
    times, failed = [], 0
    for job in scene_jobs(scenes, 1, cfg):
        t = time.perf_counter()
        outcome = run_job(job, cfg, 1, "vanilla", out)
        times.append(time.perf_counter() - t)
        failed += outcome.failure is not None
    result.write_text(json.dumps({"times": times, "setup": setup, "failed": failed}))


def run_child(overrides: list[str], scenes: int, cache: Path, out: Path) -> dict:
    result = out.with_suffix(".json")
    env = dict(os.environ, TABLETOP_CACHE=str(cache), PYTHONPATH=str(ROOT))
    t = time.perf_counter()
    subprocess.run([sys.executable, __file__, "--child", str(out), str(result), str(scenes), *overrides],
                   check=True, env=env)
    data = json.loads(result.read_text())
    data["process"] = time.perf_counter() - t
    return data


def make_library(tmp: Path) -> Path:
    sys.path.insert(0, str(ROOT / "tests" / "scene_gen"))
    from library_fixtures import write_real_library

    from scene_gen.assets.user_library import import_library

    src, lib = tmp / "lib_src", tmp / "lib"
    write_real_library(src)
    import_library(src, lib, layout="folders", collision=None, progress=False)
    return lib


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        out, result, scenes = Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4])
        child(sys.argv[5:], scenes, out, result)
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=8)
    ap.add_argument("--configs", default="defaults,room,mix")
    ap.add_argument("--no-fresh", action="store_true", help="skip the fresh-cache runs")
    ap.add_argument("overrides", nargs="*")
    a = ap.parse_args()
    print(f"{os.cpu_count()} CPUs; {a.scenes} scenes per run, 1 worker; extra overrides: {' '.join(a.overrides) or '(none)'}")
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        lib = make_library(tmp)
        for name in a.configs.split(","):
            overrides = [o.replace("{LIB}", str(lib)) for o in CONFIGS[name]] + list(a.overrides)
            warm_cache = tmp / f"cache_{name}"
            run_child(overrides, a.scenes, warm_cache, tmp / f"{name}_prime")
            warm = run_child(overrides, a.scenes, warm_cache, tmp / f"{name}_warm")
            t = warm["times"]
            line = (f"  {name:<9} warm:  median {statistics.median(t):.2f} s/scene, mean {statistics.mean(t):.2f}, "
                    f"first {t[0]:.2f}, process {warm['process']:.1f} s in all")
            if not a.no_fresh:
                fresh = run_child(overrides, a.scenes, tmp / f"cache_{name}_fresh", tmp / f"{name}_fresh")
                line += f"; fresh cache: mean {statistics.mean(fresh['times']):.2f} s/scene, first {fresh['times'][0]:.2f}"
            print(line + (f"  ({warm['failed']} failed)" if warm["failed"] else ""), flush=True)


if __name__ == "__main__":
    main()
