"""`tabletop train --config FILE [KEY=VALUE ...] [--out DIR] [--resume]`.

Under torchrun (`torchrun --nproc_per_node N $(which tabletop) train ...`) every process runs this
command; they join one process group (gloo on CPU, nccl on CUDA) and rank 0 writes the files.
Progress (rank 0, stderr): a bar per epoch with the loss and the whole run's ETA on a terminal, a plain
line every 30 s otherwise, and one summary line per epoch (`val mIoU52 ...`: the class count of the
label map); `--no-progress` keeps only the summary lines, `--quiet` prints nothing but errors.
"""

from __future__ import annotations

import argparse
import os


def run_train(args: argparse.Namespace) -> int:
    from toolkit.progress import progress_mode, say
    from training.config import load_train_config
    from training.distributed import shutdown
    from training.train import train

    cfg = load_train_config(args.config, tuple(args.overrides))
    try:
        result = train(cfg, out_dir=args.out, resume=args.resume, progress=progress_mode(args),
                       quiet=bool(getattr(args, "quiet", False)))
    finally:
        shutdown()
    last = result.metrics[-1] if result.metrics else {}
    if result.world_size == 1 or int(os.environ.get("RANK", "0")) == 0:
        say(args, f"trained {len(result.epochs)} epoch(s) into {result.out_dir} "
                  f"(last loss {last.get('train_loss', float('nan')):.4f}, best {result.miou_name} {result.best_miou:.4f})")
    return 0


def register_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train the Point Transformer + MNFS segmentation model (CPU, CUDA, torchrun DDP)",
        description="Train the segmentation model. Settings: defaults <- --config FILE <- KEY=VALUE overrides "
        "(e.g. train.epochs=2 model.mnfs=false). Every key is documented in training/config.py.",
    )
    p.add_argument("--config", default=None, help="YAML file of settings (see training/configs/)")
    p.add_argument("--out", default=None, help="output folder (default: train.out_dir)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from checkpoints/last.pt")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="dotted config overrides")
    from toolkit.progress import add_progress_flags

    add_progress_flags(p)  # a bar per epoch with the run's ETA; --no-progress, --quiet
    p.set_defaults(func=run_train)
