"""Where `tabletop` subcommands come from: the entry-point group `tabletop.commands`.

Each package declares its subcommands as entry points in this group (see pyproject.toml); an entry point
names a function `register(subparsers)` that adds one subcommand parser whose `func(args) -> int` runs it.
This module imports nothing else from `toolkit.cli`, so `main` and `info` can both use it without a circle.
"""

from __future__ import annotations

from importlib.metadata import entry_points

ENTRY_POINT_GROUP = "tabletop.commands"


def discover_plugins(skip: set[str] = frozenset()) -> tuple[dict[str, object], dict[str, str]]:
    """(register functions by name, load errors by name) of the entry points, sorted by name.

    Names in `skip` (built-in commands) are left out. A plug-in that fails to load is reported in the
    second dict ("ImportError: ...") instead of raising: one broken package must not take the CLI down.
    """
    commands: dict[str, object] = {}
    failures: dict[str, str] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        if ep.name in skip:
            continue
        try:
            commands[ep.name] = ep.load()
        except Exception as exc:  # noqa: BLE001 - reported, not raised
            failures[ep.name] = f"{type(exc).__name__}: {exc}"
    return commands, failures
