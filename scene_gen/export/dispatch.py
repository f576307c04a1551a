"""`export_scene`: one entry point for every export format, chosen by name or by the output's suffix."""

from __future__ import annotations

import os
from pathlib import Path

from toolkit.contracts import Scene
from toolkit.errors import ConfigError

#: Format name -> output suffixes it accepts (the first one is the usual one).
FORMATS: dict[str, tuple[str, ...]] = {
    "usd": (".usda", ".usdc", ".usd"),
    "mjcf": (".xml", ".mjcf"),
    "glb": (".glb",),
}


def infer_format(path: str | os.PathLike[str]) -> str:
    """The format whose suffixes include `path`'s suffix; ConfigError naming the file otherwise."""
    suffix = Path(path).suffix.lower()
    for fmt, suffixes in FORMATS.items():
        if suffix in suffixes:
            return fmt
    known = ", ".join(s for suffixes in FORMATS.values() for s in suffixes)
    raise ConfigError(f"{path}: cannot tell the export format from the suffix {suffix or '(none)'!r}; "
                      f"use one of {known} or name the format ({', '.join(FORMATS)})")


def resolve_format(path: str | os.PathLike[str], fmt: str | None = None) -> str:
    """`fmt` checked (or inferred from `path`); ConfigError for an unknown format or a mismatched suffix."""
    if fmt is None:
        return infer_format(path)
    name = str(fmt).strip().lower()
    if name not in FORMATS:
        raise ConfigError(f"{path}: unknown export format {fmt!r}; known: {', '.join(FORMATS)}")
    suffix = Path(path).suffix.lower()
    if name == "usd" and suffix not in FORMATS["usd"]:
        raise ConfigError(f"{path}: USD output needs a suffix in {', '.join(FORMATS['usd'])} (it picks text or binary)")
    return name


def export_scene(scene: Scene, path: str | os.PathLike[str], fmt: str | None = None, *,
                 cache=None, preset: str = "fast") -> Path:
    """Write `scene` to `path` as `fmt` ("usd", "mjcf" or "glb"; None = from the suffix). Returns the path.

    `cache` (a DecompositionCache or cache root) and `preset` (CoACD quality) apply to MJCF only.
    """
    name = resolve_format(path, fmt)
    if name == "glb":
        from scene_gen.export.glb import export_glb

        return export_glb(scene, path)
    if name == "usd":
        from scene_gen.export.usd import export_usd

        return export_usd(scene, path)
    from scene_gen.assets.collision import preset as decomposition_preset
    from scene_gen.export.mjcf import export_mjcf

    decomposition_preset(preset)  # a bad preset fails before anything is computed
    return export_mjcf(scene, path, cache=cache, preset=preset)
