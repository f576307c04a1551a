"""Progress of a training run: a bar per epoch (its batches) and an ETA for the whole run.

Output follows the shared policy of `toolkit.progress` (mode "auto": a tqdm bar on a terminal, plain
lines every `every_s` seconds otherwise; "off" for `--no-progress` / `--quiet`), on stderr, rank 0 only:

    epoch 3/14: 40/120 batch (33 %), 1.9 s/batch, ETA 2m 32s, loss 1.2345, run ETA 41m 10s
    epoch 3/14 loss 1.2345 (seg ... ) val mIoU53 0.0812 mAcc53 0.1700 OA53 0.6400 lr 0.05 230.1s, run ETA 38m 40s

The first kind is the epoch's progress (bar postfix or periodic line); the second is the epoch's summary
line, printed unless quiet. The run ETA is

    (batches left in the run) * (wall seconds per batch so far, validation excluded)
  + (validations left) * (mean seconds of the validations so far)

counted from the first batch of this call (a resumed run counts its own epochs only). Before the first
validation its cost is unknown and left out. Times come from `clock` (time.monotonic), so tests can
drive them.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import IO, Any

from toolkit.progress import format_duration, progress


class RunProgress:
    """Progress of epochs `first..last` of `batches` batches each.

    Args:
        mode: a `toolkit.progress` mode ("auto", "bar", "lines", "off").
        first, last: the epochs this call runs (1-based, inclusive).
        batches: batches per epoch.
        val_epochs: the epochs that end with a validation.
        enabled: False on ranks other than 0 (nothing printed at all).
        quiet: no summary lines either (`--quiet`).
        every_s: seconds between plain progress lines (None: `toolkit.progress.default_every_s`, 30 s or
            $TABLETOP_PROGRESS_EVERY).
    """

    def __init__(self, mode: str, first: int, last: int, batches: int, val_epochs: set[int] | frozenset[int],
                 enabled: bool = True, quiet: bool = False, every_s: float | None = None,
                 clock: Callable[[], float] = time.monotonic, file: IO[str] | None = None) -> None:
        self.mode = mode if enabled and not quiet else "off"
        self.first, self.last, self.batches = int(first), int(last), int(batches)
        self.val_epochs = frozenset(e for e in val_epochs if first <= e <= last)
        self.enabled, self.quiet, self.every_s, self.clock = enabled, quiet, every_s, clock
        self.file = file
        self.start: float | None = None
        self.done = 0
        self.val_seconds: list[float] = []
        self.bar: Any = None
        self.epoch = first

    # ------------------------------------------------------------------ estimates

    def batches_left(self) -> int:
        return max(0, (self.last - self.first + 1) * self.batches - self.done)

    def vals_left(self) -> int:
        return sum(1 for e in self.val_epochs if e > self.epoch) + (
            1 if self.epoch in self.val_epochs and len(self.val_seconds) < self._vals_due() else 0)

    def _vals_due(self) -> int:
        return sum(1 for e in self.val_epochs if e <= self.epoch)

    def eta(self) -> float | None:
        """Seconds left in the run, or None before the first batch."""
        if self.start is None or self.done == 0:
            return None
        train_s = self.clock() - self.start - sum(self.val_seconds)
        per_val = sum(self.val_seconds) / len(self.val_seconds) if self.val_seconds else 0.0
        return train_s / self.done * self.batches_left() + per_val * self.vals_left()

    def eta_text(self) -> str:
        left = self.eta()
        if left is None:
            return "run ETA -"
        if self.batches_left() == 0 and self.vals_left() == 0:
            return f"run done in {format_duration(self.clock() - self.start)}"
        return f"run ETA {format_duration(left)}"

    # ------------------------------------------------------------------ events

    def start_epoch(self, epoch: int) -> None:
        """Open the epoch's bar (or line reporter)."""
        self.epoch = int(epoch)
        if self.start is None:
            self.start = self.clock()
        self.bar = progress(total=self.batches, desc=f"epoch {epoch}/{self.last}", unit="batch", mode=self.mode,
                            every_s=self.every_s)
        if hasattr(self.bar, "clock"):
            self.bar.clock = self.clock
            self.bar.start = self.bar.last = self.clock()
        if self.file is not None and hasattr(self.bar, "file"):
            self.bar.file = self.file

    def step(self, loss: float) -> None:
        """One batch done with this (global-batch) loss."""
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(f"loss {loss:.4f}, {self.eta_text()}")
            self.bar.update(1)

    def end_epoch(self) -> None:
        """Close the epoch's bar (before the validation and the summary line)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def validated(self, seconds: float) -> None:
        self.val_seconds.append(float(seconds))

    def say(self, text: str) -> None:
        """A summary line (rank 0, unless quiet), on stderr."""
        if self.enabled and not self.quiet:
            print(text, file=self.file if self.file is not None else sys.stderr, flush=True)
