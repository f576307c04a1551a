"""`python -m toolkit` is the `tabletop` command."""

from toolkit.cli.main import main

raise SystemExit(main())
