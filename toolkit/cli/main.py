"""Entry point of the `tabletop` command.

`toolkit` imports none of the other packages: each package declares its subcommands as entry points
in the group `tabletop.commands` (see pyproject.toml); an entry point names a function
`register(subparsers)` that adds one subcommand parser whose `func(args) -> int` runs it.
A ToolkitError raised by a command is printed as one line and the process exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import NoReturn

from toolkit import __version__
from toolkit.errors import ToolkitError

ENTRY_POINT_GROUP = "tabletop.commands"
EXIT_USAGE = 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (and still exit with status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")





def _builtin_commands() -> dict[str, object]:
    from toolkit.cli import info

    return {"info": info.register}


def discover_commands() -> tuple[dict[str, object], dict[str, str]]:
    """(register functions by name, load errors by name) from built-ins and entry points."""
    commands = dict(_builtin_commands())
    failures: dict[str, str] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if ep.name in commands:
            continue
        try:
            commands[ep.name] = ep.load()
        except Exception as exc:  # a broken plug-in must not take the whole CLI down
            failures[ep.name] = f"{type(exc).__name__}: {exc}"
    return commands, failures


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, str]]:
    parser = OneLineParser(
        prog="tabletop",
        description="Make, convert and use 3D datasets of tabletop scenes (TO-Scene compatible).",
    )
    parser.add_argument("--version", action="version", version=f"tabletop-toolkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    commands, failures = discover_commands()
    for register in commands.values():
        register(sub)  # type: ignore[operator]
    return parser, failures


def main(argv: Sequence[str] | None = None) -> int:
    parser, failures = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in failures:
        print(f"tabletop: error: the command {argv[0]!r} cannot load: {failures[argv[0]]}", file=sys.stderr)
        return EXIT_USAGE
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except ToolkitError as exc:
        print(f"tabletop {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"tabletop {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
