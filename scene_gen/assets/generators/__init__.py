"""Procedural generators, grouped by kind of object. Importing this package registers them all."""

from scene_gen.assets.generators import basic, electronics, kitchen, misc  # noqa: F401
