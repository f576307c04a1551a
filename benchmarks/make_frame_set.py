"""Build a single-frame training set with held-out classes from generated sidecar scenes.

    python benchmarks/make_frame_set.py --sidecars /work/r19/van/data/c10{1..6}/sidecar/TO-vanilla \
        --hold-out globe cap mug file_box camera fruit bottle doll --out /work/r20/frames

Every sidecar scene (`idN/scene.npz` + `scene.json`) whose objects include NONE of the held-out classes is
rescanned (`scene_gen.views.frame_clouds.sidecar_views`: the generator's own scan, same seed, sensor noise
on), and each chosen measured view becomes one levelled, labelled cloud exactly as `tabletop segment`'s frame
path sees it (`frame_cloud`), written as a TO-Scene file `OUT/<split>/<set>_<idN>_v<k>.npz` (split: the
scene's own `split` in scene.json, train or val), so `tabletop train data.train=[OUT/train]
data.val=[OUT/val]` reads it unchanged. `--fused` also links the same scenes' fused TO-Scene clouds into
`OUT/fused_<split>/` (mixed training). `OUT/frame_set.json` records the held-out classes, the scenes kept
and skipped, frames whose levelling failed, and the cost. Deterministic: same sidecars -> same bytes.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def scene_folders(roots: list[str]) -> list[Path]:
    """Sidecar scene folders under the roots, in (root, numeric id) order."""
    out = []
    for r in roots:
        found = [p for p in Path(r).iterdir() if (p / "scene.npz").is_file() and (p / "scene.json").is_file()]
        out += sorted(found, key=lambda q: (len(q.name), q.name))
    return out


def set_name(sidecar: Path) -> str:
    """`c101` for `.../c101/sidecar/TO-vanilla/id3` (the generated set's folder), else the parent's name."""
    parts = sidecar.resolve().parts
    return parts[-4] if len(parts) >= 4 and parts[-3] == "sidecar" else sidecar.parent.name


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sidecars", nargs="+", required=True, help="folders of sidecar scene folders")
    p.add_argument("--hold-out", nargs="+", required=True, help="class names no kept scene may contain")
    p.add_argument("--views", type=int, nargs="+", default=None, help="view indices (default: all)")
    p.add_argument("--out", required=True)
    p.add_argument("--fused", action="store_true", help="also link the kept scenes' fused clouds")
    p.add_argument("--max-scenes", type=int, default=None)
    from toolkit.progress import add_progress_flags, progress, progress_mode, say

    add_progress_flags(p)
    args = p.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from loaders.rgbd.level import LevelError
    from scene_gen.views.frame_clouds import frame_cloud, sidecar_classes, sidecar_views, write_frame_cloud
    from toolkit.errors import ConfigError
    from toolkit.io import write_json_atomic
    from toolkit.taxonomy import tabletop_classes

    names = {c.name for c in tabletop_classes()}
    bad = sorted(set(args.hold_out) - names)
    if bad:
        raise ConfigError(f"--hold-out: unknown class names {bad} (the 52 tabletop classes: toolkit.taxonomy)")
    held = set(args.hold_out)
    out = Path(args.out)
    folders = scene_folders(args.sidecars)
    kept = [f for f in folders if not (sidecar_classes(f) & held)]
    if args.max_scenes is not None:
        kept = kept[: args.max_scenes]
    say(args, f"{len(kept)} of {len(folders)} scenes hold none of {sorted(held)}")
    t0 = time.perf_counter()
    frames, failed, per_split = 0, [], {}
    import json

    with progress(total=len(kept), desc="scenes", unit="scene", mode=progress_mode(args)) as bar:
        for sc in kept:
            split = json.loads((sc / "scene.json").read_text()).get("split", "train")
            tag = f"{set_name(sc)}_{sc.name}"
            for sv in sidecar_views(sc, args.views):
                try:
                    cloud = frame_cloud(sv.view)
                except LevelError as exc:
                    failed.append({"scene": str(sc), "view": sv.index, "error": str(exc)})
                    continue
                write_frame_cloud(out / split / f"{tag}_v{sv.index}.npz", cloud)
                frames += 1
                per_split[split] = per_split.get(split, 0) + 1
            if args.fused:
                src = sc.parents[2] / sc.parent.name / split / f"{sc.name}.npz"
                if src.is_file():
                    link = out / f"fused_{split}" / f"{tag}.npz"
                    link.parent.mkdir(parents=True, exist_ok=True)
                    if not link.exists():
                        link.symlink_to(src.resolve())
            bar.update(1)
    seconds = time.perf_counter() - t0
    record = {"held_out": sorted(held), "sidecars": [str(s) for s in args.sidecars], "views": args.views,
              "scenes_total": len(folders), "scenes_kept": len(kept), "frames": frames, "frames_per_split": per_split,
              "level_failures": failed, "seconds": round(seconds, 1),
              "seconds_per_frame": round(seconds / max(frames, 1), 3),
              "scenes": [f"{set_name(s)}/{s.name}" for s in kept]}
    write_json_atomic(out / "frame_set.json", record)
    say(args, f"{frames} frames ({per_split}) from {len(kept)} scenes in {seconds:.0f} s "
        f"({record['seconds_per_frame']} s/frame), {len(failed)} levelling failures -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
