"""Procedural MeshAssets: a class's generator, sized around the dataset's mean, with a colour."""

from __future__ import annotations

import colorsys

import numpy as np

from scene_gen.assets.convex_split import cached_split_convex
from scene_gen.assets.procedural import generate_mesh, generator_names
from toolkit.contracts import MeshAsset
from toolkit.errors import ConfigError
from toolkit.taxonomy import tabletop_class

# (hue range, saturation range, value range) in 0-1 per class; others use any hue.
_PALETTES: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "book": ((0.0, 1.0), (0.35, 0.85), (0.35, 0.9)),
    "can": ((0.0, 1.0), (0.5, 0.95), (0.5, 0.95)),
    "bowl": ((0.0, 1.0), (0.0, 0.45), (0.6, 0.98)),
    "mug": ((0.0, 1.0), (0.0, 0.8), (0.4, 0.98)),
    "plate": ((0.0, 1.0), (0.0, 0.2), (0.8, 0.98)),
    "file_box": ((0.0, 1.0), (0.1, 0.6), (0.3, 0.85)),
}
_DEFAULT_PALETTE = ((0.0, 1.0), (0.2, 0.9), (0.3, 0.95))


def procedural_class_names() -> tuple[str, ...]:
    """Tabletop classes that have a procedural generator."""
    return generator_names()


def sample_color(rng: np.random.Generator, class_name: str) -> np.ndarray:
    """(3,) uint8 RGB drawn from the class's palette."""
    (h0, h1), (s0, s1), (v0, v1) = _PALETTES.get(class_name, _DEFAULT_PALETTE)
    rgb = colorsys.hsv_to_rgb(rng.uniform(h0, h1), rng.uniform(s0, s1), rng.uniform(v0, v1))
    return np.rint(np.array(rgb) * 255).astype(np.uint8)


def part_colors(mesh) -> np.ndarray | None:
    """(V, 3) uint8 per-vertex colours a generator painted on its parts, or None if it painted none."""
    visual = getattr(mesh, "visual", None)
    if visual is None or getattr(visual, "kind", None) != "vertex":
        return None
    colors = np.asarray(visual.vertex_colors)
    if colors.shape != (len(mesh.vertices), 4):
        return None
    return colors[:, :3].astype(np.uint8)


def procedural_asset(class_name: str, rng: np.random.Generator, tag: str = "", collision: bool = True) -> MeshAsset:
    """A new procedural instance of `class_name` (canonical frame, metres, one colour).

    With `collision`, the asset carries its convex collision parts (`MeshAsset.collision`, from
    `scene_gen.assets.convex_split`, cached on disk by mesh content), so physics needs no CoACD.
    """
    if class_name not in generator_names():
        raise ConfigError(
            f"config: class {class_name!r} has no procedural generator; available: {', '.join(generator_names())}"
        )
    cls = tabletop_class(class_name)
    mesh = generate_mesh(class_name, rng, cls.mean_size)
    rgb = sample_color(rng, class_name)  # drawn even when unused, so the rng stream does not depend on it
    colors = part_colors(mesh)
    if colors is None:
        colors = np.broadcast_to(rgb, (len(mesh.vertices), 3))
    return MeshAsset(
        name=f"procedural/{class_name}/{tag}" if tag else f"procedural/{class_name}",
        class_id=cls.id,
        vertices=mesh.vertices,
        faces=mesh.faces,
        vertex_colors=colors,
        source=f"procedural:{class_name}",
        collision=cached_split_convex(mesh.vertices, mesh.faces) if collision else (),
        license="procedural",
    )
