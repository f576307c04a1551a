"""Procedural MeshAssets: a class's generator, sized around the dataset's mean, with materials,
palette colours and (for printed things) a procedural texture; see scene_gen.assets.appearance."""

from __future__ import annotations

import numpy as np

from scene_gen.assets.appearance import dress, sample_appearance
from scene_gen.assets.convex_split import cached_split_convex
from scene_gen.assets.materials import draw_color
from scene_gen.assets.procedural import generate_mesh, generator_names
from toolkit.contracts import MeshAsset
from toolkit.errors import ConfigError
from toolkit.taxonomy import tabletop_class

__all__ = ["part_colors", "procedural_asset", "procedural_class_names", "sample_appearance", "sample_color"]


def procedural_class_names() -> tuple[str, ...]:
    """Tabletop classes that have a procedural generator."""
    return generator_names()


def sample_color(rng: np.random.Generator, class_name: str) -> np.ndarray:
    """(3,) uint8 RGB body colour drawn from the class's palette of plausible colours (materials.py)."""
    return draw_color(rng, class_name, 0)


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
    """A new procedural instance of `class_name` (canonical frame, metres).

    Materials per part and palette colours (one-colour meshes), a UV texture atlas for printed classes
    (scene_gen.assets.appearance.TEXTURED). With `collision`, the asset carries its convex collision
    parts (`MeshAsset.collision`, from `scene_gen.assets.convex_split`, cached on disk by mesh content),
    so physics needs no CoACD.
    """
    if class_name not in generator_names():
        raise ConfigError(
            f"config: class {class_name!r} has no procedural generator; available: {', '.join(generator_names())}"
        )
    cls = tabletop_class(class_name)
    mesh = generate_mesh(class_name, rng, cls.mean_size)
    looks = dress(rng, class_name, mesh.vertices, mesh.faces, part_colors(mesh))
    return MeshAsset(
        name=f"procedural/{class_name}/{tag}" if tag else f"procedural/{class_name}",
        class_id=cls.id,
        source=f"procedural:{class_name}",
        collision=cached_split_convex(mesh.vertices, mesh.faces) if collision else (),
        license="procedural",
        **looks,
    )
