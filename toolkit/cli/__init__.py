"""The `tabletop` command line. Subcommands come from the `tabletop.commands` entry points."""
