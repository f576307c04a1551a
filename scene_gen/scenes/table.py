"""Procedural tables and the floor under them (background elements, instance id 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from toolkit.contracts import MeshAsset, SceneElement
from toolkit.taxonomy import FLOOR_ID, TABLE_ID

# Surface colours (RGB 0-255): table tops from light to dark wood and painted white/grey, floors.
TABLE_COLORS = np.array([[196, 160, 118], [160, 112, 70], [112, 74, 46], [226, 222, 212], [128, 128, 132]])
FLOOR_COLORS = np.array([[150, 140, 128], [90, 92, 98], [176, 150, 110], [120, 100, 80]])


@dataclass(frozen=True)
class TableSpec:
    """A four-legged rectangular table. Metres.

    Attributes:
        top_size: (dx, dy) of the top.  height: floor to top surface.  top_thickness: slab thickness.
        leg_width: square leg section.  leg_inset: legs' distance from the top's edges.
    """

    top_size: tuple[float, float]
    height: float
    top_thickness: float
    leg_width: float
    leg_inset: float


def sample_table_spec(rng: np.random.Generator, size_x: tuple[float, float], size_y: tuple[float, float],
                      height: tuple[float, float]) -> TableSpec:
    sx, sy = rng.uniform(*size_x), rng.uniform(*size_y)
    return TableSpec(
        top_size=(float(max(sx, sy)), float(min(sx, sy))),
        height=float(rng.uniform(*height)),
        top_thickness=float(rng.uniform(0.025, 0.045)),
        leg_width=float(rng.uniform(0.04, 0.07)),
        leg_inset=float(rng.uniform(0.03, 0.08)),
    )


def _box(extents, center) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


def table_mesh(spec: TableSpec) -> trimesh.Trimesh:
    """One watertight solid (top and legs unioned), feet at z = 0, centred at x = y = 0."""
    sx, sy = spec.top_size
    top = _box((sx, sy, spec.top_thickness), (0, 0, spec.height - spec.top_thickness / 2))
    leg_h = spec.height - spec.top_thickness
    ox = sx / 2 - spec.leg_inset - spec.leg_width / 2
    oy = sy / 2 - spec.leg_inset - spec.leg_width / 2
    legs = [_box((spec.leg_width, spec.leg_width, leg_h + 1e-3), (x, y, leg_h / 2)) for x in (-ox, ox) for y in (-oy, oy)]
    return trimesh.boolean.union([top, *legs], engine="manifold")


def _colored_asset(name: str, class_id: int, mesh: trimesh.Trimesh, rgb: np.ndarray, source: str) -> MeshAsset:
    colors = np.broadcast_to(np.asarray(rgb, np.uint8), (len(mesh.vertices), 3))
    return MeshAsset(name=name, class_id=class_id, vertices=mesh.vertices, faces=mesh.faces,
                     vertex_colors=colors, source=source)


def make_table(rng: np.random.Generator, spec: TableSpec) -> SceneElement:
    rgb = TABLE_COLORS[rng.integers(len(TABLE_COLORS))]
    asset = _colored_asset("procedural/table", TABLE_ID, table_mesh(spec), rgb, "procedural:table")
    return SceneElement(instance_id=0, asset=asset, T_world_from_object=np.eye(4))


def make_floor(rng: np.random.Generator, spec: TableSpec, margin: float, thickness: float = 0.02) -> SceneElement:
    """A floor slab whose top is the world plane z = 0, `margin` metres beyond the table on each side."""
    sx, sy = spec.top_size
    mesh = _box((sx + 2 * margin, sy + 2 * margin, thickness), (0, 0, thickness / 2))
    rgb = FLOOR_COLORS[rng.integers(len(FLOOR_COLORS))]
    asset = _colored_asset("procedural/floor", FLOOR_ID, mesh, rgb, "procedural:floor")
    pose = trimesh.transformations.translation_matrix((0, 0, -thickness))
    return SceneElement(instance_id=0, asset=asset, T_world_from_object=pose)
