"""`tabletop convert SRC DST --to toscene|pointcept|ply [--from ...] [--label-map M] [--skip-invalid]`."""

from __future__ import annotations

import argparse
import sys

from loaders.settings import DEFAULT_LIMITS, ReadLimits
from toolkit.cli.args import positive
from toolkit.progress import add_progress_flags, progress_mode, say

EXIT_REFUSED = 2
# The parser needs only these names; numpy and the converters load when the command runs (fast --help).
# tests/loaders/test_convert.py checks they equal loaders.convert.FORMATS and loaders.pointcept's.
FORMATS = ("toscene", "pointcept", "ply")
DEFAULT_LABEL_MAP = "toscene52"
LABEL_MAP_CHOICES = ("toscene52", "toscene53", "toscene72", "toscene73", "raw")


def run_convert(args: argparse.Namespace) -> int:
    from loaders.convert import ConvertRefused, convert_dataset
    from loaders.names import show

    limits = ReadLimits(
        max_points=args.max_points,
        max_total_bytes=int(args.max_gb * 1024**3),
        max_ratio=args.max_ratio,
    )
    label_map = args.label_map
    if label_map is None and args.to == "pointcept":
        label_map = DEFAULT_LABEL_MAP
    try:
        result = convert_dataset(args.src, args.dst, to=args.to, from_=args.from_, progress=progress_mode(args),
                                 limits=limits, label_map=label_map, skip_invalid=args.skip_invalid)
    except ConvertRefused as exc:  # every bad file, grouped by reason: more than the one-line error holds
        lines = exc.lines()
        print(f"tabletop convert: error: {lines[0]}", file=sys.stderr)
        for line in lines[1:]:
            print(line, file=sys.stderr)
        return EXIT_REFUSED
    say(
        args,
        f"converted {result.scenes} scene(s) {result.source_format} -> {result.target_format} into "
        f"{show(result.destination)} ({result.copied_meta_files} meta_data file(s) copied"
        + (f"; segment.npy: label map {result.label_map}" if result.label_map else "")
        + (f"; {len(result.renamed)} unsafe name(s) renamed, see the warnings" if result.renamed else "")
        + ")",
    )
    if result.report is not None:
        say(args, f"skipped {len(result.skipped)} invalid scene file(s); report: {show(result.report)}")
        for item in result.skipped:
            say(args, f"  skipped {show(item.path)}: {item.reason}")
    return 0


def register_convert(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "convert",
        help="convert scenes or whole datasets between TO-Scene, Pointcept folders and PLY (lossless)",
        description="Convert a scene file/folder or a dataset root (its TO-<variant>/<split> tree and meta_data/). "
                    "All or nothing: every scene is validated, and if any is invalid nothing is written and every "
                    "bad file is named (exit 2), unless --skip-invalid.",
    )
    p.add_argument("src", help="a .npz/.ply scene, a Pointcept scene folder, or a dataset root")
    p.add_argument("dst", help="output file or folder (dataset roots mirror their layout here)")
    p.add_argument("--to", required=True, choices=FORMATS, help="target format")
    p.add_argument("--from", dest="from_", choices=FORMATS, default=None, help="source format (default: detected)")
    p.add_argument("--label-map", default=None, metavar="MAP",
                   help=f"--to pointcept only: what segment.npy holds: {', '.join(LABEL_MAP_CHOICES)} (raw = the "
                        f"TO-Scene ids as they are) or a .yaml/.csv remap; default {DEFAULT_LABEL_MAP} (indices "
                        f"0..51, -1 = ignore, as Pointcept configs expect)")
    p.add_argument("--skip-invalid", action="store_true",
                   help="convert the valid scenes, skip the invalid ones and list them in DST/convert_report.json")
    add_progress_flags(p)
    p.add_argument("--max-points", type=positive(int), default=DEFAULT_LIMITS.max_points, metavar="N",
                   help="refuse TO-Scene files declaring more points (ReadLimits.max_points; default %(default)s)")
    p.add_argument("--max-gb", type=positive(float), default=DEFAULT_LIMITS.max_total_bytes / 1024**3, metavar="GB",
                   help="refuse files whose arrays decompress to more (ReadLimits.max_total_bytes; default %(default)s)")
    p.add_argument("--max-ratio", type=positive(float), default=DEFAULT_LIMITS.max_ratio, metavar="R",
                   help="refuse members of >= 32 MiB compressed more than R:1 (ReadLimits.max_ratio; default "
                        "%(default)s)")
    p.set_defaults(func=run_convert)
