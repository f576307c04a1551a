"""tabletop-toolkit shared core: conventions, taxonomy, contracts, config, CLI."""

__version__ = "0.1.0"
