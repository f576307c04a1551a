"""`tabletop` subcommands contributed by scene_gen (registered through entry points)."""

from __future__ import annotations

import argparse
import sys


def _run_generate(args: argparse.Namespace) -> int:
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset
    from toolkit.errors import ConfigError

    if args.num_scenes < 1:
        raise ConfigError(f"--num-scenes must be >= 1, got {args.num_scenes}")
    cfg = resolve_generate_config(args.preset, args.config, tuple(args.overrides))
    summary = generate_dataset(args.out, args.num_scenes, args.seed, cfg, preset=args.preset,
                               overwrite=args.overwrite, progress=None if not args.quiet else False)
    if not args.quiet:
        print(summary.table(), file=sys.stderr)
    print(f"wrote {args.out}")
    return 0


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
    p.add_argument("--overwrite", action="store_true", help="delete this run's earlier output in --out first")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="dotted config overrides")
    p.set_defaults(func=_run_generate)
