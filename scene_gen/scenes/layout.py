"""Collision-free placement of objects on a table top (upright, random yaw, a gap between objects).

Objects rest in their canonical upright pose (lowest point at z = 0 in the object frame) on the
top surface. Candidate poses are drawn by rejection sampling with a bounded number of attempts;
a candidate is kept when its mesh stays at least `min_gap` metres from every object already placed
(exact FCL distance queries, after a bounding-box pre-check) and its footprint lies inside the top
minus `edge_margin`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scene_gen.assets.memo import ContentMemo, mesh_key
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


def stable_rest_poses(asset: MeshAsset) -> tuple[np.ndarray, np.ndarray]:
    """(poses (n, 4, 4), probabilities (n,)) of the asset's quasi-static resting poses on z = 0 (trimesh),
    each re-centred so its footprint's box is centred at x = y = 0."""
    import trimesh

    mesh = trimesh.Trimesh(asset.vertices, asset.faces, process=False)
    with np.errstate(invalid="ignore"):  # trimesh takes sqrt of tiny negative numbers for flat faces
        poses, probs = trimesh.poses.compute_stable_poses(mesh, n_samples=1)
    out = []
    for T in poses:
        v = asset.vertices @ T[:3, :3].T + T[:3, 3]
        lo, hi = v.min(axis=0), v.max(axis=0)
        T = T.copy()
        T[:3, 3] -= [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]]
        out.append(T)
    return np.asarray(out).reshape(-1, 4, 4), np.asarray(probs, np.float64)


_BVHS = ContentMemo(256)


def _bvh(asset: MeshAsset):
    """The asset's FCL BVH in its own frame, memoised by mesh content within the process (building one for
    a 30k-triangle scanned mesh takes tens of milliseconds, and the same pool meshes recur in every scene)."""
    return _BVHS.get(mesh_key(asset.vertices, asset.faces), lambda: _build_bvh(asset))


def _build_bvh(asset: MeshAsset):
    import fcl

    model = fcl.BVHModel()
    model.beginModel(len(asset.vertices), len(asset.faces))
    model.addSubModel(np.ascontiguousarray(asset.vertices, np.float64), np.ascontiguousarray(asset.faces, np.int32))
    model.endModel()
    return model


def _fcl_transform(T: np.ndarray):
    import fcl

    return fcl.Transform(T[:3, :3], T[:3, 3])


def place_objects(
    rng: np.random.Generator,
    assets: list[MeshAsset],
    top_size: tuple[float, float],
    top_height: float,
    settings: PlacementSettings = PlacementSettings(),
    shape: str = "rect",
    rest_poses: list[np.ndarray] | None = None,
    obstacles: tuple[SceneElement, ...] = (),
) -> tuple[list[SceneElement], list[str]]:
    """Place `assets` in order; returns (placed elements with instance ids 1.., names of skipped assets).

    `obstacles`: objects already standing on the top (put there by hand); new ones keep `min_gap` from them.

    `shape` is the top's outline: "rect" (top_size = (dx, dy)) or "round" (diameter top_size[0]);
    every footprint stays `edge_margin` inside it. `rest_poses` (one 4x4 per asset, default identity)
    is the resting pose on the plane z = 0 applied before the random yaw (see `stable_rest_poses`).

    A candidate whose xy bounding box, grown by `min_gap`, overlaps no placed object's box is
    accepted at once (its meshes are then at least `min_gap` apart). Otherwise an exact FCL
    distance query against the placed meshes decides. Each mesh's BVH is built once per process.
    """
    import fcl

    placed: list[SceneElement] = []
    boxes: list[np.ndarray] = []  # (4,) xmin, ymin, xmax, ymax of each placed object
    objects: list = []  # fcl.CollisionObject of each placed object
    skipped: list[str] = []
    for e in obstacles:
        xy = (e.asset.vertices @ e.T_world_from_object[:3, :3].T + e.T_world_from_object[:3, 3])[:, :2]
        boxes.append(np.concatenate([xy.min(axis=0), xy.max(axis=0)]))
        objects.append(fcl.CollisionObject(_bvh(e.asset), _fcl_transform(e.T_world_from_object)))
    half = np.asarray(top_size) / 2.0 - settings.edge_margin
    radius = top_size[0] / 2.0 - settings.edge_margin
    for k, asset in enumerate(assets):
        bvh = _bvh(asset)
        query = fcl.CollisionObject(bvh, fcl.Transform())
        rest = np.eye(4) if rest_poses is None else rest_poses[k]
        xy = (asset.vertices @ rest[:3, :3].T + rest[:3, 3])[:, :2]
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
            if shape == "round" and np.max(np.linalg.norm(rotated + (x, y), axis=1)) > radius:
                continue  # the footprint leaves the round top
            candidate = yaw_pose(x, y, top_height, yaw) @ rest
            box = np.array([x + lo_r[0], y + lo_r[1], x + hi_r[0], y + hi_r[1]])
            if boxes:
                grown = box + np.array([-1, -1, 1, 1]) * settings.min_gap
                others = np.asarray(boxes)
                near = np.nonzero((others[:, 0] < grown[2]) & (others[:, 2] > grown[0])
                                  & (others[:, 1] < grown[3]) & (others[:, 3] > grown[1]))[0]
                if len(near):
                    query.setTransform(_fcl_transform(candidate))
                    too_close = False
                    for j in near:
                        result = fcl.DistanceResult()
                        d = fcl.distance(query, objects[j], fcl.DistanceRequest(), result)
                        if d < settings.min_gap:
                            too_close = True
                            break
                    if too_close:
                        continue
            pose = candidate
            break
        if pose is None:
            skipped.append(asset.name)
            continue
        instance_id = len(placed) + 1
        objects.append(fcl.CollisionObject(bvh, _fcl_transform(pose)))
        boxes.append(box)
        placed.append(SceneElement(instance_id=instance_id, asset=asset, T_world_from_object=pose))
    return placed, skipped


_REST_POSES = ContentMemo(512)
REST_POSE_CACHE_FORMAT = 1


def rest_pose_cache_dir() -> Path:
    """Where resting poses are kept between runs: beside the CoACD cache (`TABLETOP_CACHE`)."""
    from scene_gen.assets.collision import default_cache_dir

    return default_cache_dir().parent / "rest_poses"


def cached_stable_rest_poses(asset: MeshAsset) -> tuple[np.ndarray, np.ndarray]:
    """`stable_rest_poses`, memoised by mesh content within the process and kept on disk between runs
    (`rest_pose_cache_dir()`, one small .npz per mesh digest; an unreadable entry is computed again).
    Finding a scanned mesh's resting poses takes a quarter of a second; a fresh machine pays it once."""
    return _REST_POSES.get(mesh_key(asset.vertices, asset.faces), lambda: _disk_rest_poses(asset))


def _disk_rest_poses(asset: MeshAsset) -> tuple[np.ndarray, np.ndarray]:
    """The shipped entry of the default pool, else the disk cache's, else computed (and stored)."""
    from scene_gen.assets.collision import mesh_digest
    from scene_gen.assets.pool_cache import shipped_rest_poses
    from toolkit.errors import ToolkitError
    from toolkit.io import write_npz_atomic

    digest = mesh_digest(asset.vertices, asset.faces)
    shipped = shipped_rest_poses(digest)
    if shipped is not None:
        return shipped
    path = rest_pose_cache_dir() / f"{digest}.v{REST_POSE_CACHE_FORMAT}.npz"
    try:
        with np.load(path) as z:
            poses, probs = np.array(z["poses"], np.float64), np.array(z["probs"], np.float64)
        if poses.ndim == 3 and poses.shape[1:] == (4, 4) and probs.shape == (len(poses),):
            return poses, probs
    except (OSError, KeyError, ValueError, EOFError):
        pass  # absent or damaged: compute it again
    poses, probs = stable_rest_poses(asset)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_npz_atomic(path, {"poses": poses, "probs": probs})
    except (OSError, ToolkitError):
        pass  # a read-only cache folder only costs the time
    return poses, probs


def place_on_hosts(
    rng: np.random.Generator,
    assets: list[MeshAsset],
    hosts: list[list[SceneElement]],
    placed: list[SceneElement],
    settings: PlacementSettings = PlacementSettings(),
    hover: float = 0.004,
) -> tuple[list[SceneElement], list[str]]:
    """Put each asset above one of its candidate hosts (stack a book on a book, drop fruit into a bowl).

    The asset is centred over the host (with a little random offset and yaw) `hover` metres above the
    host's highest point, so physics lets it come down onto or into the host. It is kept when it is
    at least `min_gap` from every other placed object and no host already carries something.
    Returns (new elements, with instance ids following `placed`; names of assets that found no host).
    """
    import fcl

    everything = list(placed)
    objects = [fcl.CollisionObject(_bvh(e.asset), _fcl_transform(e.T_world_from_object)) for e in everything]
    used: set[int] = set()
    added, skipped = [], []
    for asset, candidates in zip(assets, hosts, strict=True):
        free = [h for h in candidates if h.instance_id not in used]
        if not free:
            skipped.append(asset.name)
            continue
        host = free[int(rng.integers(len(free)))]
        hv = host.world_vertices()
        lo, hi = hv.min(axis=0), hv.max(axis=0)
        centre = (lo + hi) / 2 + np.r_[rng.uniform(-0.15, 0.15, 2) * (hi - lo)[:2], 0.0]
        pose = yaw_pose(centre[0], centre[1], hi[2] + hover, rng.uniform(0.0, 2.0 * np.pi))
        query = fcl.CollisionObject(_bvh(asset), _fcl_transform(pose))
        clear = True
        for other, element in zip(objects, everything, strict=True):
            if element.instance_id == host.instance_id:
                continue
            if fcl.distance(query, other, fcl.DistanceRequest(), fcl.DistanceResult()) < settings.min_gap:
                clear = False
                break
        if not clear:
            skipped.append(asset.name)
            continue
        element = SceneElement(instance_id=len(everything) + 1, asset=asset, T_world_from_object=pose)
        used.add(host.instance_id)
        everything.append(element)
        objects.append(query)
        added.append(element)
    return added, skipped
