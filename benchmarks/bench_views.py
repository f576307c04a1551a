"""Cost of issue 18's per-view outputs: per-scene seconds of a default `vanilla` scene with and without
`output.views` (make + write, same scenes, same seeds, caches warmed by a first scene left out of the
figures), and the added share. Each scene is made `--repeats` times per setting, the settings interleaved,
and the fastest kept (other processes on the machine only ever add time). Single-threaded unless the
environment says otherwise.

    python benchmarks/bench_views.py [--scenes 4] [--repeats 2] [--views frames,bop,coco] [KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import DatasetPaths, make_scene, scene_jobs, write_scene


def per_scene(cfg, jobs, root: Path) -> list[tuple[float, dict[str, float]]]:
    """(seconds of make + write, the stages' seconds) per job."""
    paths = DatasetPaths(root=root, variant=cfg.output.variant)
    out = []
    for job in jobs:
        t0 = time.perf_counter()
        result = make_scene(job, cfg)
        write_s = write_scene(result, cfg, 0, "vanilla", paths)
        out.append((time.perf_counter() - t0, {**result.seconds, "write": write_s}))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--views", default="frames,bop,coco")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    base = resolve_generate_config("vanilla", None, tuple(args.overrides))
    more = resolve_generate_config("vanilla", None, (*args.overrides, f"output.views=[{args.views}]"))
    jobs = scene_jobs(args.scenes + 1, 0, base)
    with tempfile.TemporaryDirectory() as tmp:
        per_scene(base, jobs[:1], Path(tmp) / "warm")  # pool, caches, compiled kernels
        rows: dict[str, list] = {"off": [], args.views: []}
        for job in jobs[1:]:
            runs: dict[str, list] = {"off": [], args.views: []}
            for r in range(args.repeats):
                for name, cfg in (("off", base), (args.views, more)):
                    runs[name] += per_scene(cfg, [job], Path(tmp) / f"{name.replace(',', '_')}{r}")
            for name in rows:
                rows[name].append(min(runs[name], key=lambda row: row[0]))
    off = [t for t, _ in rows["off"]]
    on = [t for t, _ in rows[args.views]]
    print(f"{args.scenes} default vanilla scenes ({base.sensor.num_views} views, "
          f"{base.sensor.width or 'camera'}x{base.sensor.height or 'camera'}), seconds per scene (make + write):")
    for (a, sa), (b, sb), job in zip(rows["off"], rows[args.views], jobs[1:], strict=True):
        print(f"  {job.scene_id}: views off {a:6.2f}  views {args.views} {b:6.2f}  (+{100 * (b - a) / a:5.1f} %; "
              f"views stage {sb.get('views', 0):.2f} s, write {sa['write']:.2f} -> {sb['write']:.2f} s)")
    m_off, m_on = statistics.mean(off), statistics.mean(on)
    print(f"mean: off {m_off:.2f} s, on {m_on:.2f} s, added {100 * (m_on - m_off) / m_off:.1f} % (limit 30 %)")
    direct = statistics.mean(sb.get("views", 0) + sb["write"] - sa["write"] for (_, sa), (_, sb) in zip(rows["off"], rows[args.views], strict=True))
    print(f"the views' own stages (views + extra write): {direct:.2f} s per scene = {100 * direct / m_off:.1f} % of off")


if __name__ == "__main__":
    main()
