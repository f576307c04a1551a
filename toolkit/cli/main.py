"""Entry point of the `tabletop` command.

`toolkit` imports none of the other packages: each package declares its subcommands as entry points
in the group `tabletop.commands` (see pyproject.toml); an entry point names a function
`register(subparsers)` that adds one subcommand parser whose `func(args) -> int` runs it.

One rule for every command (`guarded_call`):
- a ToolkitError (the user's input or output location) is printed as one line, exit status 2;
- an OSError (read-only folder, disk or inode exhaustion, too many open files, permission, a path that
  is not what it should be) is printed as one line naming the path and the problem, exit status 2;
- any other exception is a bug: one line "internal error: ... (run with --debug for the traceback)",
  exit status 1;
- `--debug` (a global flag, before or after the command) prints the full traceback of either kind as well.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import NoReturn

from toolkit import __version__
from toolkit.cli import registry
from toolkit.errors import ToolkitError

EXIT_USAGE = 2
EXIT_INTERNAL = 1
DEBUG_HINT = "run with --debug for the traceback"


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (and still exit with status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _one_line(text: str) -> str:
    """`text` on one line: newlines and other control characters shown escaped, at most 400 characters."""
    out = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in str(text))
    return out if len(out) <= 400 else out[:397] + "..."


def _shown_path(name: object) -> str:
    """A path as the user can read it: non-UTF-8 bytes shown as \\xNN escapes, control characters escaped."""
    if isinstance(name, bytes):
        raw = name
    else:
        try:
            raw = os.fsencode(str(name))
        except (UnicodeError, TypeError):
            return _one_line(repr(name))
    return _one_line(raw.decode("utf-8", errors="backslashreplace"))


def describe_os_error(exc: OSError) -> str:
    """One line for an OSError: the path(s) and the problem ('/x/y: Read-only file system')."""
    problem = exc.strerror or str(exc) or type(exc).__name__
    paths = [p for p in (exc.filename, exc.filename2) if p is not None]
    if not paths:
        return _one_line(problem)
    return _one_line(" -> ".join(_shown_path(p) for p in paths) + f": {problem}")


def guarded_call(func: Callable[[], int], label: str, debug: bool = False) -> int:
    """Run `func` under the one rule of the module docstring; returns the exit status."""

    def fail(message: str, status: int) -> int:
        if debug:
            traceback.print_exc()
        print(f"{label}: {message}", file=sys.stderr)
        return status

    try:
        return int(func() or 0)
    except KeyboardInterrupt:
        print(f"{label}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (`tabletop ... | head`): stop quietly
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except ToolkitError as exc:
        return fail(f"error: {_one_line(exc)}", EXIT_USAGE)
    except OSError as exc:
        return fail(f"error: {describe_os_error(exc)}", EXIT_USAGE)
    except MemoryError:
        return fail("error: out of memory (the input is too large for this machine)", EXIT_USAGE)
    except Exception as exc:  # noqa: BLE001 - the top-level guard: a bug is one line, never a bare traceback
        return fail(f"internal error: {_one_line(f'{type(exc).__name__}: {exc}')} ({DEBUG_HINT})", EXIT_INTERNAL)


def _builtin_commands() -> dict[str, object]:
    from toolkit.cli import info

    return {"info": info.register}


def discover_commands() -> tuple[dict[str, object], dict[str, str]]:
    """(register functions by name, load errors by name): the built-in commands, then the plug-ins."""
    plugins, failures = registry.discover_plugins(skip=set(_builtin_commands()))
    return {**_builtin_commands(), **plugins}, failures


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, str]]:
    parser = OneLineParser(
        prog="tabletop",
        description="Make, convert and use 3D datasets of tabletop scenes (TO-Scene compatible).",
    )
    parser.add_argument("--version", action="version", version=f"tabletop-toolkit {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback of an error (before or after the command)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    commands, failures = discover_commands()
    for register in commands.values():
        register(sub)  # type: ignore[operator]
    return parser, failures


def _command_word(argv: list[str]) -> str | None:
    """The subcommand named in argv (its first word, unless that is an option)."""
    return argv[0] if argv and not argv[0].startswith("-") else None


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    head = argv[: argv.index("--")] if "--" in argv else argv
    debug = "--debug" in head
    if debug:  # global: accepted before or after the command
        argv = [w for w in head if w != "--debug"] + argv[len(head):]
    word = _command_word(argv)
    built: list = []
    status = guarded_call(lambda: built.append(build_parser()), "tabletop", debug)  # a registration bug too
    if status:
        return status
    parser, failures = built[0]
    if word is not None and word in failures:
        print(f"tabletop: error: the command {word!r} cannot load: {failures[word]}", file=sys.stderr)
        return EXIT_USAGE
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    return guarded_call(lambda: args.func(args), f"tabletop {args.command}", debug)

if __name__ == "__main__":
    raise SystemExit(main())
