"""Collision-free placement of objects on a table top (upright, random yaw, a gap between objects).

Objects rest in their canonical upright pose (lowest point at z = 0 in the object frame) on the
top surface. Candidate poses are drawn by rejection sampling with a bounded number of attempts;
a candidate is kept when its mesh stays at least `min_gap` metres from every object already placed
(FCL distance queries through trimesh's CollisionManager) and its footprint lies inside the top
minus `edge_margin`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from toolkit.contracts import MeshAsset, SceneElement


@dataclass(frozen=True)
class PlacementSettings:
    """Attributes: min_gap (m) between objects; edge_margin (m) from the top's edge; max_attempts per object."""

    min_gap: float = 0.01
    edge_margin: float = 0.03
    max_attempts: int = 200


def yaw_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def place_objects(
    rng: np.random.Generator,
    assets: list[MeshAsset],
    top_size: tuple[float, float],
    top_height: float,
    settings: PlacementSettings = PlacementSettings(),
) -> tuple[list[SceneElement], list[str]]:
    """Place `assets` in order; returns (placed elements with instance ids 1.., names of skipped assets)."""
    manager = trimesh.collision.CollisionManager()
    placed: list[SceneElement] = []
    skipped: list[str] = []
    half = np.asarray(top_size) / 2.0 - settings.edge_margin
    for asset in assets:
        mesh = trimesh.Trimesh(asset.vertices, asset.faces, process=False)
        xy = asset.vertices[:, :2]
        pose = None
        for _ in range(settings.max_attempts):
            yaw = rng.uniform(0.0, 2.0 * np.pi)
            c, s = np.cos(yaw), np.sin(yaw)
            rotated = xy @ np.array([[c, s], [-s, c]])
            lo_r, hi_r = rotated.min(axis=0), rotated.max(axis=0)
            room_lo, room_hi = -half - lo_r, half - hi_r
            if np.any(room_lo > room_hi):
                continue  # too big for the top at this yaw
            x, y = rng.uniform(room_lo, room_hi)
            candidate = yaw_pose(x, y, top_height, yaw)
            if placed and manager.min_distance_single(mesh, transform=candidate) < settings.min_gap:
                continue
            pose = candidate
            break
        if pose is None:
            skipped.append(asset.name)
            continue
        instance_id = len(placed) + 1
        manager.add_object(f"inst{instance_id}", mesh, transform=pose)
        placed.append(SceneElement(instance_id=instance_id, asset=asset, T_world_from_object=pose))
    return placed, skipped
