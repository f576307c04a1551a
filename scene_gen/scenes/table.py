"""Procedural tables and the floor under them (background elements, instance id 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from toolkit.contracts import MeshAsset, SceneElement
from toolkit.taxonomy import CHAIR_ID, FLOOR_ID, TABLE_ID, WALL_ID

# Surface colours (RGB 0-255): table tops from light to dark wood and painted white/grey, floors.
TABLE_COLORS = np.array([[196, 160, 118], [160, 112, 70], [112, 74, 46], [226, 222, 212], [128, 128, 132]])
CHAIR_COLORS = np.array([[60, 60, 64], [140, 96, 60], [30, 70, 130], [200, 200, 196]])
WALL_COLORS = np.array([[235, 232, 224], [210, 214, 220], [196, 180, 160], [170, 190, 176]])
FLOOR_COLORS = np.array([[150, 140, 128], [90, 92, 98], [176, 150, 110], [120, 100, 80]])


#: Table styles: a rectangular top on four legs, a round top on a pedestal, a desk with a drawer unit.
TABLE_STYLES = ("four_legs", "round", "desk")


@dataclass(frozen=True)
class TableSpec:
    """A procedural table. Metres.

    Attributes:
        style: one of TABLE_STYLES.  top_size: (dx, dy) of the top (a round top: (d, d)).
        height: floor to top surface.  top_thickness: slab thickness.  leg_width: square leg section
        (pedestal diameter for round tables).  leg_inset: legs' distance from the top's edges.
        drawer_share: share of the desk's length taken by its drawer unit.  drawer_side: -1 or +1 (x side).
    """

    top_size: tuple[float, float]
    height: float
    top_thickness: float
    leg_width: float
    leg_inset: float
    style: str = "four_legs"
    drawer_share: float = 0.35
    drawer_side: int = 1

    @property
    def shape(self) -> str:
        return "round" if self.style == "round" else "rect"


def sample_table_spec(rng: np.random.Generator, size_x: tuple[float, float], size_y: tuple[float, float],
                      height: tuple[float, float], styles: tuple[str, ...] = ("four_legs",)) -> TableSpec:
    style = styles[int(rng.integers(len(styles)))] if len(styles) > 1 else styles[0]
    sx, sy = rng.uniform(*size_x), rng.uniform(*size_y)
    h = float(rng.uniform(*height))
    thickness = float(rng.uniform(0.025, 0.045))
    if style == "round":
        d = float(np.clip(0.5 * (sx + sy) * rng.uniform(0.75, 0.95), 0.5, 2.0))
        return TableSpec((d, d), h, thickness, float(rng.uniform(0.06, 0.11)), 0.0, style="round")
    return TableSpec(
        top_size=(float(max(sx, sy)), float(min(sx, sy))),
        height=h,
        top_thickness=thickness,
        leg_width=float(rng.uniform(0.04, 0.07)),
        leg_inset=float(rng.uniform(0.03, 0.08)),
        style=style,
        drawer_share=float(rng.uniform(0.28, 0.4)),
        drawer_side=int(rng.choice([-1, 1])),
    )


def _box(extents, center) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(center))


def _cylinder(radius: float, height: float, z0: float, sections: int = 48) -> trimesh.Trimesh:
    c = trimesh.creation.cylinder(radius=radius, height=height, sections=sections)
    c.apply_translation((0, 0, z0 + height / 2))
    return c


def table_mesh(spec: TableSpec) -> trimesh.Trimesh:
    """The table as one watertight solid (its parts unioned), feet at z = 0, centred at x = y = 0."""
    return trimesh.boolean.union(table_parts(spec), engine="manifold")


def table_parts(spec: TableSpec) -> list[trimesh.Trimesh]:
    """The table's convex parts (top, legs or pedestal, drawer unit and fronts), feet at z = 0.

    Scenes keep the parts as separate background elements: each is convex, so its convex hull is
    its exact collision geometry for physics.
    """
    sx, sy = spec.top_size
    t = spec.top_thickness
    leg_h = spec.height - t
    if spec.style == "round":
        parts = [
            _cylinder(sx / 2, t, spec.height - t),
            _cylinder(spec.leg_width / 2, leg_h + 1e-3, 0.0, sections=24),
            _cylinder(min(0.3 * sx, 0.3), 0.03, 0.0),
        ]
        return parts
    top = _box((sx, sy, t), (0, 0, spec.height - t / 2))
    ox = sx / 2 - spec.leg_inset - spec.leg_width / 2
    oy = sy / 2 - spec.leg_inset - spec.leg_width / 2
    if spec.style == "desk":
        # a drawer unit under one end (three drawer fronts standing 5 mm proud on its -y face), legs at the other
        unit_w = spec.drawer_share * sx
        unit_d = sy - 2 * spec.leg_inset
        cx = spec.drawer_side * (sx / 2 - spec.leg_inset - unit_w / 2)
        unit = _box((unit_w, unit_d, leg_h + 1e-3), (cx, 0, leg_h / 2))
        fronts = []
        front_h = (leg_h - 0.06) / 3
        for k in range(3):
            zc = 0.04 + front_h * (k + 0.5)
            fronts.append(_box((unit_w - 0.03, 0.01, front_h - 0.015), (cx, -unit_d / 2, zc)))
        legs = [_box((spec.leg_width, spec.leg_width, leg_h + 1e-3), (-spec.drawer_side * ox, y, leg_h / 2)) for y in (-oy, oy)]
        return [top, unit, *fronts, *legs]
    legs = [_box((spec.leg_width, spec.leg_width, leg_h), (x, y, leg_h / 2)) for x in (-ox, ox) for y in (-oy, oy)]
    return [top, *legs]


def chair_parts(rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """A chair facing -y as convex parts: seat, four legs, a backrest on the +y side; feet at z = 0."""
    w = float(rng.uniform(0.40, 0.48))
    d = float(rng.uniform(0.40, 0.48))
    seat_h = float(rng.uniform(0.42, 0.47))
    seat_t = float(rng.uniform(0.03, 0.05))
    leg = float(rng.uniform(0.03, 0.045))
    back_h = float(rng.uniform(0.25, 0.38))
    parts = [_box((w, d, seat_t), (0, 0, seat_h - seat_t / 2))]
    for x in (-1, 1):
        for y in (-1, 1):
            parts.append(_box((leg, leg, seat_h - seat_t + 1e-3), (x * (w - leg) / 2, y * (d - leg) / 2, (seat_h - seat_t) / 2)))
    parts.append(_box((w, 0.025, back_h), (0, (d - 0.025) / 2, seat_h + back_h / 2)))
    return parts


def _colored_asset(name: str, class_id: int, mesh: trimesh.Trimesh, rgb: np.ndarray, source: str) -> MeshAsset:
    colors = np.broadcast_to(np.asarray(rgb, np.uint8), (len(mesh.vertices), 3))
    return MeshAsset(name=name, class_id=class_id, vertices=mesh.vertices, faces=mesh.faces,
                     vertex_colors=colors, source=source)


def _part_elements(name: str, class_id: int, parts: list[trimesh.Trimesh], rgb: np.ndarray, T: np.ndarray) -> list[SceneElement]:
    """One background element per convex part; each part's mesh is re-centred into its own canonical frame."""
    out = []
    for k, part in enumerate(parts):
        lo, hi = part.bounds
        shift = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
        local = part.copy()
        local.apply_translation(-shift)
        pose = T @ trimesh.transformations.translation_matrix(shift)
        asset = _colored_asset(f"{name}/part{k}", class_id, local, rgb, f"procedural:{name.split('/', 1)[1]}")
        out.append(SceneElement(instance_id=0, asset=asset, T_world_from_object=pose))
    return out


def make_table(rng: np.random.Generator, spec: TableSpec) -> list[SceneElement]:
    """The table as background elements, one per convex part (top first)."""
    rgb = TABLE_COLORS[rng.integers(len(TABLE_COLORS))]
    return _part_elements(f"procedural/table/{spec.style}", TABLE_ID, table_parts(spec), rgb, np.eye(4))


def make_chairs(rng: np.random.Generator, spec: TableSpec, count: int) -> list[SceneElement]:
    """Up to `count` chairs at the table's long sides (or round its edge), facing it, just clear of the top."""
    chairs = []
    sides = rng.permutation(4 if spec.shape == "round" else 2)
    for k in range(min(count, len(sides))):
        parts = chair_parts(rng)
        half_d = trimesh.util.concatenate(parts).extents[1] / 2
        gap = float(rng.uniform(0.03, 0.25))
        if spec.shape == "round":
            angle = sides[k] * np.pi / 2 + rng.uniform(-0.4, 0.4)
            dist = spec.top_size[0] / 2 + gap + half_d
            pos = np.array([np.cos(angle), np.sin(angle)]) * dist
            yaw = angle - np.pi / 2  # the chair's front (-y) towards the centre
        else:
            side = 1 if sides[k] == 0 else -1
            x = float(rng.uniform(-0.3, 0.3) * spec.top_size[0])
            pos = np.array([x, side * (spec.top_size[1] / 2 + gap + half_d)])
            yaw = 0.0 if side > 0 else np.pi
        yaw += float(rng.uniform(-0.25, 0.25))
        T = trimesh.transformations.rotation_matrix(yaw, [0, 0, 1])
        T[:2, 3] = pos
        rgb = CHAIR_COLORS[rng.integers(len(CHAIR_COLORS))]
        chairs += _part_elements(f"procedural/chair{k}", CHAIR_ID, parts, rgb, T)
    return chairs


def make_wall(rng: np.random.Generator, spec: TableSpec) -> SceneElement:
    """A wall (NYU40 1) behind one long side of the table, 0.15-0.6 m from its edge, 1.0-1.6 m high."""
    side = 1 if rng.uniform() < 0.5 else -1
    gap = float(rng.uniform(0.15, 0.6))
    height = float(rng.uniform(1.0, 1.6))
    width = spec.top_size[0] + float(rng.uniform(0.6, 1.6))
    thickness = 0.1
    mesh = _box((width, thickness, height), (0, 0, height / 2))
    y = side * (spec.top_size[1] / 2 + gap + thickness / 2)
    rgb = WALL_COLORS[rng.integers(len(WALL_COLORS))]
    asset = _colored_asset("procedural/wall", WALL_ID, mesh, rgb, "procedural:wall")
    return SceneElement(instance_id=0, asset=asset, T_world_from_object=trimesh.transformations.translation_matrix((0, y, 0)))


def make_floor(rng: np.random.Generator, spec: TableSpec, margin: float, thickness: float = 0.02) -> SceneElement:
    """A floor slab whose top is the world plane z = 0, `margin` metres beyond the table on each side."""
    sx, sy = spec.top_size
    mesh = _box((sx + 2 * margin, sy + 2 * margin, thickness), (0, 0, thickness / 2))
    rgb = FLOOR_COLORS[rng.integers(len(FLOOR_COLORS))]
    asset = _colored_asset("procedural/floor", FLOOR_ID, mesh, rgb, "procedural:floor")
    pose = trimesh.transformations.translation_matrix((0, 0, -thickness))
    return SceneElement(instance_id=0, asset=asset, T_world_from_object=pose)
