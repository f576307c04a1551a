"""One progress policy for every `tabletop` command.

    mode "auto"  (the default) a bar with rate and ETA when stderr is a terminal, plain periodic lines
                 otherwise (a log file gets "scenes: 12/50 (24 %), 3.1 s/scene, ETA 2m 0s" at most every
                 `every_s` seconds and at the end, never carriage-return bar frames);
         "bar"   always the bar; "lines" always the lines; "off" nothing (`--quiet`).

Commands add the flags with `add_progress_flags(parser)` (`--quiet`: no progress and no chatter, only
errors and the command's result files; `--no-progress`: no progress, the summary still printed) and read
the mode with `progress_mode(args)`. `say(args, text)` prints a summary line unless `--quiet`.

    with progress(total=len(jobs), desc="scenes", unit="scene", mode=mode) as bar:
        for job in jobs:
            ...
            bar.update(1)

`progress(iterable, ...)` also wraps an iterable. All output goes to stderr (stdout stays clean for the
command's result). tqdm is imported only for the bar. The lines' period is `every_s`, by default 30 s
or `$TABLETOP_PROGRESS_EVERY` seconds (a log that wants a line per scene sets it to 0).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import IO, Any, Literal

ProgressMode = Literal["auto", "bar", "lines", "off"]
MODES: tuple[str, ...] = ("auto", "bar", "lines", "off")
EVERY_ENV = "TABLETOP_PROGRESS_EVERY"
DEFAULT_EVERY_S = 30.0


def default_every_s() -> float:
    """Seconds between plain progress lines: `$TABLETOP_PROGRESS_EVERY` if set (a number >= 0), else 30."""
    raw = os.environ.get(EVERY_ENV, "").strip()
    if not raw:
        return DEFAULT_EVERY_S
    try:
        value = float(raw)
    except ValueError:
        value = -1.0
    if not value >= 0:
        from toolkit.errors import ConfigError

        raise ConfigError(f"${EVERY_ENV} = {raw!r}: expected a number of seconds >= 0")
    return value


def format_duration(seconds: float) -> str:
    """A duration for people: '42s', '3m 05s', '2h 10m'."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m {s % 60:02d}s"
    return f"{s // 3600}h {(s % 3600) // 60:02d}m"


class _Quiet:
    """The 'off' mode: the tqdm calls used by the commands, doing nothing."""

    def __init__(self, iterable: Iterable | None = None, **_: Any) -> None:
        self.iterable = iterable
        self.n = 0

    def __iter__(self) -> Iterator:
        for item in self.iterable or ():
            yield item
            self.n += 1

    def update(self, n: int = 1) -> None:
        self.n += n

    def set_postfix(self, *_: Any, **__: Any) -> None:
        pass

    def set_postfix_str(self, *_: Any, **__: Any) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LineProgress(_Quiet):
    """The 'lines' mode: "desc: n/total (p %), rate, ETA" lines at most every `every_s` seconds, and a last
    line on close ("desc: 50/50 done in 2m 31s"). Times from `clock` (time.monotonic)."""

    def __init__(self, iterable: Iterable | None = None, total: int | None = None, desc: str = "", unit: str = "it",
                 initial: int = 0, every_s: float | None = None, file: IO[str] | None = None, clock=time.monotonic,
                 **_: Any) -> None:
        super().__init__(iterable)
        every_s = default_every_s() if every_s is None else every_s
        self.total = total if total is not None else (len(iterable) if hasattr(iterable, "__len__") else None)
        self.desc, self.unit, self.every_s, self.clock = desc, unit, every_s, clock
        self.file = file if file is not None else sys.stderr
        self.n = self.initial = initial
        self.start = self.last = clock()
        self.postfix = ""
        self.closed = False

    def _line(self, final: bool) -> str:
        elapsed = self.clock() - self.start
        done = self.n - self.initial
        head = f"{self.desc}: {self.n}" + (f"/{self.total}" if self.total else "") + f" {self.unit}"
        if self.total:
            head += f" ({100 * self.n / self.total:.0f} %)"
        if final:
            return f"{head}, done in {format_duration(elapsed)}"
        if done > 0:
            head += f", {elapsed / done:.1f} s/{self.unit}"
            if self.total:
                head += f", ETA {format_duration(elapsed / done * (self.total - self.n))}"
        return head + (f", {self.postfix}" if self.postfix else "")

    def update(self, n: int = 1) -> None:
        self.n += n
        now = self.clock()
        if now - self.last >= self.every_s and (self.total is None or self.n < self.total):
            self.last = now
            print(self._line(final=False), file=self.file, flush=True)

    def set_postfix(self, ordered_dict: dict | None = None, **kwargs: Any) -> None:
        items = {**(ordered_dict or {}), **kwargs}
        self.postfix = ", ".join(f"{k}={v}" for k, v in items.items())

    def set_postfix_str(self, s: str = "", **_: Any) -> None:
        self.postfix = s

    def __iter__(self) -> Iterator:
        for item in self.iterable or ():
            yield item
            self.update(1)
        self.close()  # like tqdm: a wrapped iterable that ran out ends with its final line

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            print(self._line(final=True), file=self.file, flush=True)


def resolve_mode(mode: ProgressMode | bool | None, stream: IO[str] | None = None) -> str:
    """'bar', 'lines' or 'off' for a requested mode (True = "auto", False/None = "off"), given whether
    `stream` (default stderr) is a terminal."""
    if mode is True:
        mode = "auto"
    if mode is False or mode is None:
        return "off"
    if mode not in MODES:
        raise ValueError(f"progress mode {mode!r}: expected one of {', '.join(MODES)}")
    if mode != "auto":
        return mode
    stream = sys.stderr if stream is None else stream
    return "bar" if getattr(stream, "isatty", lambda: False)() else "lines"


def progress(iterable: Iterable | None = None, *, total: int | None = None, desc: str = "", unit: str = "it",
             mode: ProgressMode | bool | None = "auto", initial: int = 0, every_s: float | None = None,
             min_total: int = 0) -> Any:
    """A progress reporter in the policy's mode (a tqdm bar, a LineProgress or a silent one), with the
    tqdm methods update / set_postfix / set_postfix_str / close and iteration. Totals below `min_total`
    get no progress at all (a 3-frame fusion needs no bar)."""
    kind = resolve_mode(mode)
    n = total if total is not None else (len(iterable) if hasattr(iterable, "__len__") else None)
    if kind == "off" or (n is not None and n < min_total):
        return _Quiet(iterable)
    if kind == "lines":
        return LineProgress(iterable, total=total, desc=desc, unit=unit, initial=initial, every_s=every_s)
    from tqdm import tqdm

    # a terminal that reports 0 columns (a pty nobody sized: `script`, some CI runners) would get an empty bar
    sized = _columns(sys.stderr) > 0
    return tqdm(iterable, total=total, desc=desc, unit=unit, initial=initial, file=sys.stderr,
                dynamic_ncols=sized, ncols=None if sized else 100, nrows=None if sized else 20)


def _columns(stream: IO[str]) -> int:
    """The terminal width of `stream` (0 when it is unknown)."""
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0


def add_progress_flags(parser: argparse.ArgumentParser) -> None:
    """`--quiet` and `--no-progress` (and `--progress MODE`) on a subcommand's parser."""
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="print nothing but errors (no progress, no summary)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar or lines (summary still printed)")
    parser.add_argument("--progress", choices=MODES, default="auto",
                        help="auto (default): a bar on a terminal, a line every 30 s otherwise; bar; lines; off")


def progress_mode(args: argparse.Namespace) -> str:
    """The progress mode the flags of `add_progress_flags` ask for."""
    if getattr(args, "quiet", False) or getattr(args, "no_progress", False):
        return "off"
    default_every_s()  # a bad $TABLETOP_PROGRESS_EVERY stops the command before it does anything
    return getattr(args, "progress", "auto")


def say(args: argparse.Namespace, *parts: object, file: IO[str] | None = None) -> None:
    """print(*parts) unless `--quiet`."""
    if not getattr(args, "quiet", False):
        print(*parts, file=file if file is not None else sys.stdout)


def quietable(func):
    """A command's `run(args)` that honours `--quiet` by discarding what it prints (stdout and stderr). Its
    errors still reach the user: the CLI's guard prints them after the command has returned."""

    @functools.wraps(func)
    def run(args: argparse.Namespace):
        if not getattr(args, "quiet", False):
            return func(args)
        with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            return func(args)

    return run
