"""Procedural generators: misc classes (filled in by their author)."""

from __future__ import annotations
