"""Errors that the user can fix. The CLI prints them as one line and exits with status 2."""

from __future__ import annotations


class ToolkitError(Exception):
    """Base class of every error caused by the user's input (files, configs, arguments)."""


class ConfigError(ToolkitError):
    """A configuration key is unknown or a value is invalid. The message names the dotted key."""


class ContractError(ToolkitError):
    """A stage-boundary object (scene, camera, view, cloud) breaks its documented shape or range."""


class FormatError(ToolkitError):
    """A file does not hold what its format promises. The message names the file and the field."""


class OutputError(ToolkitError):
    """An output location cannot be written (missing permissions, not a folder, disk full)."""


class MissingExtraError(ToolkitError, ImportError):
    """An optional dependency is not installed; the message names the extra that brings it."""
