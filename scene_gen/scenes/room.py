"""A room around the table: floor out to four walls, a ceiling, and furniture along the walls.

Without it a camera that looks past the table sees nothing (depth 0), unlike any real scan. With
`scene.room` on, every view ray ends on a surface at a realistic depth: walls 1.4-2.6 m beyond the
table's edges (outside every scan path: cameras stay within 1 m of the table), a ceiling 2.5-3.0 m
high, and on the floor along the walls a few shelves (NYU40 15), boxes (29) and a desk (14: NYU40 id 7 stays the one table the objects stand on).
Background elements are instance 0 with NYU40 ids; fusion's `depth_max` (1.5 m) and the background
thinning keep the fused cloud's density as before (far walls fall outside the fused range).
Frame: world, z up, floor top at z = 0, table centred at x = y = 0. Metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from scene_gen.scenes.table import (
    FLOOR_COLORS,
    TABLE_COLORS,
    WALL_COLORS,
    TableSpec,
    _box,
    _colored_asset,
    _part_elements,
)
from toolkit.contracts import SceneElement
from toolkit.taxonomy import DESK_ID, FLOOR_ID, WALL_ID

CEILING_ID = 22
SHELVES_ID = 15
BOX_ID = 29
CEILING_COLORS = np.array([[240, 240, 236], [226, 226, 222], [214, 210, 200]])
BOX_COLORS = np.array([[176, 140, 96], [150, 118, 80], [200, 196, 186], [90, 90, 96]])
SHELF_COLORS = np.array([[200, 170, 130], [120, 84, 56], [230, 230, 226], [60, 60, 64]])
WALL_THICKNESS = 0.1
SLAB = 0.02


@dataclass(frozen=True)
class RoomSpec:
    """Room bounds: x in [x0, x1], y in [y0, y1] (inner wall faces), ceiling height. Metres, world frame."""

    x0: float
    x1: float
    y0: float
    y1: float
    height: float


def sample_room(rng: np.random.Generator, spec: TableSpec, gap: tuple[float, float] = (1.4, 2.6)) -> RoomSpec:
    """Walls `gap` metres beyond the table's edges on each side (independently), ceiling 2.5-3.0 m."""
    hx, hy = spec.top_size[0] / 2, spec.top_size[1] / 2
    g = rng.uniform(*gap, size=4)
    return RoomSpec(-hx - g[0], hx + g[1], -hy - g[2], hy + g[3], float(rng.uniform(2.5, 3.0)))


def _element(name: str, class_id: int, mesh: trimesh.Trimesh, rgb, T=None) -> SceneElement:
    asset = _colored_asset(name, class_id, mesh, rgb, f"procedural:{name.split('/', 1)[1]}")
    return SceneElement(instance_id=0, asset=asset, T_world_from_object=np.eye(4) if T is None else T)


def _at(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    T = trimesh.transformations.rotation_matrix(yaw, [0, 0, 1])
    T[:3, 3] = (x, y, z)
    return T


def room_shell(rng: np.random.Generator, room: RoomSpec) -> list[SceneElement]:
    """Floor (top at z = 0) reaching under the walls, four walls, a ceiling; each a box in its own frame."""
    cx, cy = (room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2
    sx, sy = room.x1 - room.x0, room.y1 - room.y0
    t, h = WALL_THICKNESS, room.height
    floor = _box((sx + 2 * t, sy + 2 * t, SLAB), (0, 0, SLAB / 2))
    out = [_element("procedural/floor", FLOOR_ID, floor, FLOOR_COLORS[rng.integers(len(FLOOR_COLORS))], _at(cx, cy, -SLAB))]
    wall_rgb = WALL_COLORS[rng.integers(len(WALL_COLORS))]
    walls = [((sx + 2 * t, t, h), (cx, room.y0 - t / 2)), ((sx + 2 * t, t, h), (cx, room.y1 + t / 2)),
             ((t, sy, h), (room.x0 - t / 2, cy)), ((t, sy, h), (room.x1 + t / 2, cy))]
    for k, (size, (x, y)) in enumerate(walls):
        out.append(_element(f"procedural/room_wall{k}", WALL_ID, _box(size, (0, 0, h / 2)), wall_rgb, _at(x, y)))
    ceiling = _box((sx + 2 * t, sy + 2 * t, SLAB), (0, 0, SLAB / 2))
    out.append(_element("procedural/ceiling", CEILING_ID, ceiling, CEILING_COLORS[rng.integers(len(CEILING_COLORS))],
                        _at(cx, cy, h)))
    return out


def _shelf_parts(rng: np.random.Generator) -> tuple[list[trimesh.Trimesh], float]:
    """A bookshelf facing -y (back at +y): sides, back, 3-5 boards; returns (parts, depth)."""
    w, d, h = float(rng.uniform(0.6, 1.2)), float(rng.uniform(0.28, 0.4)), float(rng.uniform(0.9, 2.0))
    t = 0.02
    parts = [_box((t, d, h), (-(w - t) / 2, 0, h / 2)), _box((t, d, h), ((w - t) / 2, 0, h / 2)),
             _box((w - 2 * t, t, h), (0, (d - t) / 2, h / 2))]
    boards = int(rng.integers(3, 6))
    for k in range(boards):
        z = k * (h - t) / (boards - 1)
        parts.append(_box((w - 2 * t, d - t, t), (0, -t / 2, z + t / 2)))
    return parts, d


def furniture(rng: np.random.Generator, room: RoomSpec, count: int) -> list[SceneElement]:
    """`count` pieces along the walls (shelves, stacks of boxes, a second table), backs to the wall."""
    out: list[SceneElement] = []
    for k in range(count):
        wall = int(rng.integers(4))
        kind = ("shelves", "boxes", "table")[int(rng.integers(3))]
        along = float(rng.uniform(0.15, 0.85))
        if wall < 2:  # walls y0 / y1: along x
            x = room.x0 + along * (room.x1 - room.x0)
            yaw = np.pi if wall == 0 else 0.0
            at_wall = lambda depth, x=x, wall=wall: (x, room.y0 + depth / 2 if wall == 0 else room.y1 - depth / 2)  # noqa: E731
        else:
            y = room.y0 + along * (room.y1 - room.y0)
            yaw = np.pi / 2 if wall == 2 else -np.pi / 2
            at_wall = lambda depth, y=y, wall=wall: (room.x0 + depth / 2 if wall == 2 else room.x1 - depth / 2, y)  # noqa: E731
        if kind == "shelves":
            parts, depth = _shelf_parts(rng)
            rgb = SHELF_COLORS[rng.integers(len(SHELF_COLORS))]
            out += _part_elements(f"procedural/shelves{k}", SHELVES_ID, parts, rgb, _at(*at_wall(depth + 0.01), yaw=yaw))
        elif kind == "boxes":
            z = 0.0
            size = rng.uniform(0.25, 0.55, size=3)
            x, y = at_wall(float(size[1]) + 0.02)
            for j in range(int(rng.integers(1, 4))):
                s = size * rng.uniform(0.7, 1.0, size=3) if j else size
                out.append(_element(f"procedural/box{k}_{j}", BOX_ID, _box(tuple(s), (0, 0, s[2] / 2)),
                                    BOX_COLORS[rng.integers(len(BOX_COLORS))], _at(x, y, z, yaw + rng.uniform(-0.2, 0.2))))
                z += float(s[2])
        else:
            w, d, h = float(rng.uniform(0.8, 1.4)), float(rng.uniform(0.5, 0.7)), float(rng.uniform(0.7, 0.78))
            parts = [_box((w, d, 0.03), (0, 0, h - 0.015))]
            parts += [_box((0.05, 0.05, h - 0.03), (sx * (w / 2 - 0.05), sy * (d / 2 - 0.05), (h - 0.03) / 2))
                      for sx in (-1, 1) for sy in (-1, 1)]
            rgb = TABLE_COLORS[rng.integers(len(TABLE_COLORS))]
            out += _part_elements(f"procedural/desk{k}", DESK_ID, parts, rgb, _at(*at_wall(d + 0.05), yaw=yaw))
    return out


def make_room(rng: np.random.Generator, spec: TableSpec, furniture_count: tuple[int, int]) -> list[SceneElement]:
    """Shell and furniture of a room around the table (see the module docstring)."""
    room = sample_room(rng, spec)
    return room_shell(rng, room) + furniture(rng, room, int(rng.integers(furniture_count[0], furniture_count[1] + 1)))
