"""`tabletop` subcommands contributed by scene_gen (registered through entry points)."""

from __future__ import annotations

import argparse
import sys

from scene_gen.dataset.backends import looks_like_ray_address
from toolkit.progress import add_progress_flags


class _RayOption(argparse.Action):
    """`--ray [ADDRESS]`: an ADDRESS only if it looks like one; any other word goes back to the overrides."""

    def __call__(self, parser, namespace, value, option_string=None):  # noqa: ANN001 - argparse's signature
        if value is None or looks_like_ray_address(value):
            namespace.ray = True if value is None else value
            return
        namespace.ray = True
        before = list(getattr(namespace, "overrides", None) or [])
        namespace.ray_swallowed = (len(before), value)  # where it stood among the overrides


def _overrides(args: argparse.Namespace) -> list[str]:
    """The KEY=VALUE overrides in command-line order, with the one `--ray` would have swallowed put back."""
    overrides = list(args.overrides)
    swallowed = getattr(args, "ray_swallowed", None)
    if swallowed is not None:
        at, value = swallowed
        overrides.insert(min(at, len(overrides)), value)
    return overrides


def _run_generate(args: argparse.Namespace) -> int:
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset
    from toolkit.errors import ConfigError
    from toolkit.progress import progress_mode, say

    if args.num_scenes < 1:
        raise ConfigError(f"--num-scenes must be >= 1, got {args.num_scenes}")
    if args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    ray = args.ray
    if args.ray_address is not None:
        if not looks_like_ray_address(args.ray_address):
            raise ConfigError(f"--ray-address {args.ray_address!r} is not a Ray address (auto, host:port or ray://host:port)")
        ray = args.ray_address
    cfg = resolve_generate_config(args.preset, args.config, tuple(_overrides(args)))
    summary = generate_dataset(args.out, args.num_scenes, args.seed, cfg, preset=args.preset,
                               overwrite=args.overwrite, progress=progress_mode(args),
                               workers=args.workers, ray=ray)
    say(args, summary.table(), file=sys.stderr)
    say(args, f"wrote {args.out}")
    return 1 if summary.failed and not (summary.written or summary.skipped_existing) else 0


def register_generate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "generate",
        help="make a synthetic TO-Scene dataset (compose, scan, fuse, label, write)",
        description="Make a synthetic TO-Scene dataset. Settings: preset <- --config FILE <- KEY=VALUE overrides "
        "(e.g. fusion.voxel_size=0.005 sensor.num_views=12).",
    )
    p.add_argument("--out", required=True, help="dataset root folder")
    p.add_argument("--num-scenes", type=int, default=1, help="number of scenes (default 1)")
    p.add_argument("--seed", type=int, default=0, help="run seed; scene k uses a seed derived from it (default 0)")
    p.add_argument("--preset", default="vanilla", help="preset name (default vanilla)")
    p.add_argument("--config", default=None, help="YAML file of settings applied over the preset")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1); output is the same for any count")
    p.add_argument("--ray", nargs="?", action=_RayOption, default=False, metavar="ADDRESS",
                   help="run one Ray task per scene: alone, on a local Ray cluster of --workers CPUs; with ADDRESS "
                   "('auto', 'host:6379', 'ray://host:10001') on that cluster, whose workers must share --out "
                   "(extra `distributed`); a word that is not an address stays a KEY=VALUE override")
    p.add_argument("--ray-address", default=None, metavar="ADDRESS",
                   help="the Ray cluster to join (implies --ray): 'auto', 'host:port' or 'ray://host:port'")
    p.add_argument("--overwrite", action="store_true", help="delete this run's earlier output in --out first")
    add_progress_flags(p)
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="dotted config overrides")
    p.set_defaults(func=_run_generate)


def _run_scenes(args: argparse.Namespace) -> int:
    import json
    from collections import Counter
    from pathlib import Path

    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.scenes.build import SceneFailed, build_scene
    from toolkit.contracts import save
    from toolkit.errors import ConfigError
    from toolkit.io import ensure_writable_dir, write_json_atomic, write_text_atomic
    from toolkit.progress import progress, progress_mode, say
    from toolkit.seeding import derive_seed
    from toolkit.taxonomy import class_name

    if args.num_scenes < 1:
        raise ConfigError(f"--num-scenes must be >= 1, got {args.num_scenes}")
    cfg = resolve_generate_config(args.preset, args.config, tuple(args.overrides))
    out = ensure_writable_dir(Path(args.out))
    counts, classes, failures, first_try, settle_s, coacd_s = [], Counter(), [], 0, [], 0.0
    for k in progress(range(args.num_scenes), desc="scenes", unit="scene", mode=progress_mode(args)):
        scene_id = f"id{k}"
        try:
            built = build_scene(scene_id, derive_seed(args.seed, "scene", k), cfg)
        except SceneFailed as exc:
            failures.append({"scene_id": scene_id, "reasons": list(exc.reasons)})
            continue
        coacd_s += built.seconds["coacd"]
        save(built.scene, out / f"{scene_id}.npz")
        report = built.settle
        write_json_atomic(out / f"{scene_id}.json", {
            "scene_id": scene_id, "seed": built.seed, "attempt": built.attempt, "failed_attempts": list(built.failures),
            "objects": [{"instance_id": o.instance_id, "class_name": class_name(o.class_id), "asset": o.asset.name}
                        for o in built.scene.objects],
            "skipped": list(built.skipped), "fell_off_table": list(report.removed) if report else [],
            "max_penetration_m": report.max_penetration if report else None,
            "max_speed_m_s": report.max_speed if report else None,
        })
        counts.append(len(built.scene.objects))
        classes.update(class_name(o.class_id) for o in built.scene.objects)
        first_try += built.attempt == 0
        if report:
            settle_s.append(built.seconds["settle"])
    write_text_atomic(out / "failures.jsonl", "".join(json.dumps(f, sort_keys=True) + "\n" for f in failures))
    made = len(counts)
    say(args, f"scenes: {made} of {args.num_scenes} ({first_try} on the first try, {len(failures)} failed)")
    if counts:
        say(args, f"objects per scene: min {min(counts)}, median {sorted(counts)[len(counts) // 2]}, max {max(counts)}")
        say(args, "classes: " + ", ".join(f"{c} {n}" for c, n in classes.most_common()))
    if settle_s:
        say(args, f"settle seconds per scene: median {sorted(settle_s)[len(settle_s) // 2]:.3f}, max {max(settle_s):.3f}")
    if coacd_s > 0:
        say(args, f"coacd seconds (convex decompositions into the cache, not in settle): {coacd_s:.3f}")
    return 0 if made else 1


def register_scenes(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scenes", help="compose and settle scenes (MuJoCo) and save their descriptions",
                       description="Compose tables with objects, settle them with MuJoCo, check them, and save each "
                       "scene as a Scene contract (.npz) with a readable .json summary.")
    p.add_argument("--out", required=True)
    p.add_argument("--num-scenes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--preset", default="vanilla", help="vanilla or crowd")
    p.add_argument("--config", default=None)
    add_progress_flags(p)
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE")
    p.set_defaults(func=_run_scenes)
