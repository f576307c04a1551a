"""Procedural generators: electronics classes (filled in by their author)."""

from __future__ import annotations
