"""`tabletop evaluate --pred DIR --gt DIR [--out DIR]`: semantic mIoU/mAcc/OA and instance AP.

The prediction format is described in `training.evaluation.predictions` (one `<scene>.npz` per
scene with `semantic` raw ids per point and optionally per-point `instance` or overlapping
`instance_indices`/`instance_offsets` masks, with `scores`, `classes`); the ground truth is every
layout `tabletop segment` reads (TO-Scene .npz files, Pointcept scene folders, folders of either,
searched recursively). Ground truth without a prediction is an error unless `--allow-missing`;
predictions without ground truth are scored nowhere but named (a warning on stderr, the summary and
evaluation.json "unpaired").
"""

from __future__ import annotations

import argparse

from toolkit.errors import ConfigError
from training.evaluation.instance import InstanceEvalConfig
from training.evaluation.report import summary_table, write_report
from training.evaluation.runner import evaluate_folder


def run_evaluate(args: argparse.Namespace) -> int:
    import sys

    from toolkit.progress import progress, progress_mode, say

    if args.min_region_size < 1:
        raise ConfigError(f"--min-region-size must be >= 1, got {args.min_region_size}")
    cfg = InstanceEvalConfig(min_region_size=args.min_region_size, background_void=not args.strict_background)
    warn = None if args.quiet else (lambda text: print(text, file=sys.stderr))
    bar = None

    def step(name: str, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = progress(total=total, desc="evaluate", unit="scene", mode=progress_mode(args), min_total=2)
        bar.set_postfix_str(name)
        bar.update(1)

    try:
        result = evaluate_folder(args.pred, args.gt, cfg, allow_missing=args.allow_missing, progress=step, warn=warn)
    finally:
        if bar is not None:
            bar.close()
    say(args, summary_table(result).rstrip("\n"))
    if args.out is not None:
        written = write_report(result, args.out)
        say(args, f"report written to {args.out}: {', '.join(sorted(p.name for p in written.values()))}")
    return 0


def register_evaluate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="score per-scene predictions against TO-Scene ground truth (mIoU 52/53, mAcc, OA, instance AP)",
        description=(
            "Semantic metrics over 52 tabletop classes (background ignored) and 53 (with background), and "
            "ScanNet-protocol instance AP (IoU 0.50:0.05:0.90, AP50, AP25; ground truth under 100 points "
            "ignored). "
            "Predictions: PRED/<scene>.npz with 'semantic' (raw TO-Scene id per point) and optionally "
            "'instance' (per point, 0 = none) or 'instance_indices' + 'instance_offsets' (overlapping masks), "
            "'scores' and 'classes' (raw ids) per instance. Ground truth: TO-Scene .npz files, Pointcept scene "
            "folders, or folders searched recursively for both. Predictions without ground truth are named "
            "(warning + report), not scored."
        ),
    )
    p.add_argument("--pred", required=True, help="folder of <scene>.npz prediction files")
    p.add_argument(
        "--gt", required=True, help="ground truth: a TO-Scene .npz, a Pointcept scene folder, or a folder searched "
        "recursively for both (a variant or split folder, a `convert --to pointcept` output)"
    )
    p.add_argument(
        "--out", default=None, help="write evaluation.json, confusion_53.csv/.png and summary.txt here"
    )
    p.add_argument(
        "--allow-missing",
        action="store_true",
        help="evaluate only the ground-truth scenes that have a prediction (the others are named in a warning "
        "and the report)",
    )
    p.add_argument(
        "--strict-background",
        action="store_true",
        help="count predicted instances on background (table, floor) as false positives "
        "(ScanNet treats them as void)",
    )
    p.add_argument(
        "--min-region-size",
        type=int,
        default=100,
        help="ground-truth instances smaller than this are ignored (default 100, ScanNet)",
    )
    from toolkit.progress import add_progress_flags

    add_progress_flags(p)  # progress over the scenes; --quiet: only the --out files (and errors)
    p.set_defaults(func=run_evaluate)
