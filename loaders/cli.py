"""`tabletop convert SRC DST --to toscene|pointcept|ply [--from ...]`."""

from __future__ import annotations

import argparse

from loaders.convert import FORMATS, convert_dataset
from loaders.names import show
from loaders.settings import DEFAULT_LIMITS, ReadLimits
from toolkit.cli.args import positive


def run_convert(args: argparse.Namespace) -> int:
    limits = ReadLimits(
        max_points=args.max_points,
        max_total_bytes=int(args.max_gb * 1024**3),
        max_ratio=args.max_ratio,
    )
    result = convert_dataset(args.src, args.dst, to=args.to, from_=args.from_, progress=not args.no_progress,
                             limits=limits)
    print(
        f"converted {result.scenes} scene(s) {result.source_format} -> {result.target_format} into "
        f"{show(result.destination)} ({result.copied_meta_files} meta_data file(s) copied"
        + (f"; {len(result.renamed)} unsafe name(s) renamed, see the warnings" if result.renamed else "")
        + ")"
    )
    return 0


def register_convert(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "convert",
        help="convert scenes or whole datasets between TO-Scene, Pointcept folders and PLY (lossless)",
        description="Convert a scene file/folder or a dataset root (its TO-<variant>/<split> tree and meta_data/).",
    )
    p.add_argument("src", help="a .npz/.ply scene, a Pointcept scene folder, or a dataset root")
    p.add_argument("dst", help="output file or folder (dataset roots mirror their layout here)")
    p.add_argument("--to", required=True, choices=FORMATS, help="target format")
    p.add_argument("--from", dest="from_", choices=FORMATS, default=None, help="source format (default: detected)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--max-points", type=positive(int), default=DEFAULT_LIMITS.max_points, metavar="N",
                   help="refuse TO-Scene files declaring more points (ReadLimits.max_points; default %(default)s)")
    p.add_argument("--max-gb", type=positive(float), default=DEFAULT_LIMITS.max_total_bytes / 1024**3, metavar="GB",
                   help="refuse files whose arrays decompress to more (ReadLimits.max_total_bytes; default %(default)s)")
    p.add_argument("--max-ratio", type=positive(float), default=DEFAULT_LIMITS.max_ratio, metavar="R",
                   help="refuse members of >= 32 MiB compressed more than R:1 (ReadLimits.max_ratio; default "
                        "%(default)s)")
    p.set_defaults(func=run_convert)
