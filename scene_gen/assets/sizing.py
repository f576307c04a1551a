"""How big an object looks in TO-Scene's terms.

TO-Scene's per-class mean sizes are means of *axis-aligned* boxes of objects lying at arbitrary yaw
in the scene. A knife 0.22 m long and 0.025 m wide therefore has mean (dx, dy) of about
(0.156, 0.156), not (0.22, 0.025). Generators are sized so that their yaw-randomised boxes match the
dataset, and tests compare like with like using `yaw_randomised_sorted_extents`.

Useful fact (Cauchy): averaged over a uniform yaw, the AABB width of a footprint along x (or y)
equals the perimeter of the footprint's convex hull divided by pi. For a w x l rectangle this is
2 (w + l) / pi, and for a disc it is the diameter.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import trimesh


def aabb_extents_at_yaw(vertices: np.ndarray, yaw: float) -> np.ndarray:
    """(3,) extents (dx, dy, dz) of the axis-aligned box of `vertices` (V, 3) rotated by `yaw` about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    xy = vertices[:, :2] @ np.array([[c, s], [-s, c]])
    return np.array([np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), np.ptp(vertices[:, 2])])


def yaw_randomised_sorted_extents(meshes: Iterable[trimesh.Trimesh], rng: np.random.Generator) -> np.ndarray:
    """Mean over `meshes` of (larger horizontal, smaller horizontal, height) of each mesh's AABB at a
    uniformly random yaw: the statistic comparable with TO-Scene's mean sizes sorted the same way."""
    rows = []
    for mesh in meshes:
        dx, dy, dz = aabb_extents_at_yaw(np.asarray(mesh.vertices), rng.uniform(0.0, 2.0 * np.pi))
        rows.append((max(dx, dy), min(dx, dy), dz))
    return np.mean(rows, axis=0)


def yaw_randomised_mean_extents(meshes: Iterable[trimesh.Trimesh], rng: np.random.Generator) -> np.ndarray:
    """Mean (dx, dy, dz) of each mesh's AABB at a uniformly random yaw, horizontal means then sorted.

    This is the dataset's own statistic: TO-Scene's class means are per-axis means of scene AABBs,
    sorted here as (larger, smaller, height) to compare with `sorted_prior`. Sorting each sample
    before averaging would instead give E[max(dx, dy)], which for a knife is about 35 % above its
    mean dx whatever its shape.
    """
    rows = np.array([aabb_extents_at_yaw(np.asarray(m.vertices), rng.uniform(0.0, 2.0 * np.pi)) for m in meshes])
    mean = rows.mean(axis=0)
    return np.array([max(mean[0], mean[1]), min(mean[0], mean[1]), mean[2]])


def sorted_prior(mean_size: tuple[float, float, float]) -> np.ndarray:
    """The dataset's mean size as (larger horizontal, smaller horizontal, height)."""
    dx, dy, dz = mean_size
    return np.array([max(dx, dy), min(dx, dy), dz])


def mean_yaw_width(mesh: trimesh.Trimesh) -> float:
    """Yaw-averaged AABB width of the footprint: convex-hull perimeter of the xy projection / pi."""
    from scipy.spatial import ConvexHull

    xy = np.asarray(mesh.vertices)[:, :2]
    hull = ConvexHull(xy)
    ring = xy[hull.vertices]
    return float(np.sum(np.linalg.norm(ring - np.roll(ring, 1, axis=0), axis=1)) / np.pi)


def rectangle_sides_for_mean_width(mean_width: float, aspect: float) -> tuple[float, float]:
    """(long, short) sides of a rectangle with long/short = `aspect` whose yaw-averaged width is `mean_width`."""
    total = mean_width * np.pi / 2.0  # long + short
    short = total / (1.0 + aspect)
    return float(total - short), float(short)
