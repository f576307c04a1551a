"""Levelling a fused cloud: find the support plane by RANSAC and move the cloud into TO-Scene's frame.

TO-Scene's frame (and this project's, `toolkit.conventions`): metres, z up, the floor at z = 0. A real
trajectory has its own frame (a Redwood / Open3D one often has the floor along -y at y = 0.13).
`find_level(xyz, cameras)` returns `T_world_from_trajectory` (4x4 float64, p_world = T @ p_trajectory)
that takes the support plane to z = `plane_height` with its normal to +z.

Rule (what "support plane" means here):
1. Gravity cues (`up_cues`), from the poses alone: the normal of the cameras' x axes (cameras are held
   without roll, so their x axes are horizontal; exact for a scan around a table, whatever its pitch);
   for a scan from one heading, the sum of the cameras' up (-y) and minus-viewing axes (at most 45
   degrees off for any downward pitch); the summed up axes alone; the summed minus-viewing axes alone.
   Steps 2-3 run with the first cue and, only when it finds no plane at all near it, the next. Limits: a scan that sees only a wall, straight on with level cameras, looks like a top-down scan
   of a floor and is levelled onto that wall; a top-down scan that also sees a large wall facing the
   cameras' up axes takes that wall. Pass `--no-level` for such scans.
2. Horizontal planes: RANSAC (seeded, `toolkit.seeding.make_rng`) on a 2 cm voxel sample of the cloud.
   The first, largest plane within `max_tilt_deg` (45) of the cue sets the horizontal (floor, table top
   or ceiling); later planes must be within `parallel_deg` (10) of it, so a slice through a wall corner
   is never taken. Each best plane is refitted by least squares on its inliers, removed, and the search
   repeated (up to `max_planes`, each holding >= `min_fraction` of the sample and >= `min_points`).
   An inlier is within `distance` of the plane and its normal (the fused cloud's, or estimated on the
   sample) within `normal_deg` (30) of the plane's: a slice through walls holds no inliers.
3. Each plane's normal points towards the cameras (their mean signed distance is positive); a plane whose
   cameras-side normal points down (a ceiling, the underside of a shelf) is no support plane.
4. Planes within `merge_distance` (5 cm) in height of each other are one surface (RANSAC cuts a noisy
   far floor into parallel layers a centimetre apart). The support surface is the LOWEST one (heights
   along the largest plane's normal): the floor when any floor is visible, whatever else is larger (a big
   table top, a bed); its largest plane seeds the refit.
5. Refit on the full-resolution cloud (points within `distance`), twice; the rotation is the smallest
   one that takes the normal to +z (so the trajectory's heading is kept), the translation only along z.

Only a table top visible (no floor in the cloud): that table top is the lowest horizontal plane, so it
goes to z = `plane_height` (default 0) and `Level.planes` is 1; the fuse summary then says the floor is
not at z = 0 and to pass `--plane-height` (the table's height) to put the unseen floor there.
No horizontal plane at all is a `LevelError` (the caller names the folder; `--no-level` keeps the frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from toolkit.errors import FormatError
from toolkit.extras import require
from toolkit.seeding import make_rng


class LevelError(FormatError):
    """No support plane found."""


@dataclass(frozen=True)
class LevelSettings:
    """Attributes:
    distance: RANSAC inlier distance to a plane, metres.
    iterations: RANSAC hypotheses per plane.
    max_planes: most horizontal planes extracted.
    min_fraction: a plane holds at least this share of the voxel sample.
    min_points: and at least this many sample points.
    max_tilt_deg: hypotheses farther than this from the cameras' up cue are not tried (first plane).
    parallel_deg: later planes are within this of the first plane's normal (parallel surfaces).
    normal_deg: an inlier's own normal is within this of the plane's (either sign).
    sample_voxel: voxel of the RANSAC sample, metres (one point per cell).
    max_samples: most points in the RANSAC sample (a seeded subset beyond).
    merge_distance: parallel planes closer than this (m) are one surface (layers of a noisy floor).
    plane_height: the z the support plane is moved to, metres (0: the floor is z = 0).
    seed: RANSAC seed.
    """

    distance: float = 0.01
    iterations: int = 600
    max_planes: int = 6
    min_fraction: float = 0.005
    min_points: int = 200
    max_tilt_deg: float = 45.0
    parallel_deg: float = 10.0
    normal_deg: float = 30.0
    sample_voxel: float = 0.02
    max_samples: int = 60_000
    merge_distance: float = 0.05
    plane_height: float = 0.0
    seed: int = 0


@dataclass(frozen=True, eq=False)
class Plane:
    """n . p + d = 0 in the trajectory frame, n a unit normal towards the cameras; `points` sample inliers;
    `height`: median height of its inliers along the up cue (m)."""

    normal: np.ndarray
    d: float
    points: int
    height: float


@dataclass(frozen=True, eq=False)
class Level:
    """The levelling of a cloud.

    T_world_from_trajectory: (4, 4) float64, p_world = T @ p (rotation + translation along z only).
    plane: the support plane (trajectory frame), refitted on the full cloud.
    inliers: full-cloud points within `distance` of it; rms: their RMS distance to it (m).
    planes: one plane per horizontal support surface found, lowest first (the support plane is the
        first's refit); len 1 = ambiguous (the floor, or a table top alone).
    up_cue: the unit gravity cue (trajectory frame) from the cameras; cue: its name ("camera up", "view").
    """

    T_world_from_trajectory: np.ndarray
    plane: Plane
    inliers: int
    rms: float
    planes: tuple[Plane, ...] = field(default=())
    up_cue: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    cue: str = "camera up"

    @property
    def tilt_deg(self) -> float:
        """Angle (degrees) between the trajectory frame's support-plane normal and its +z."""
        return float(np.degrees(np.arccos(np.clip(self.plane.normal[2], -1.0, 1.0))))

    def gap_above(self) -> float | None:
        """Height (m) from the support plane to the next horizontal plane above it, None when it is alone."""
        higher = [p.height - self.plane.height for p in self.planes if p.height > self.plane.height + 1e-9]
        return min(higher) if higher else None


def up_cues(cameras_T: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """The gravity cues (name, (3,) unit vector) of (M, 4, 4) T_world_from_camera poses, in the order tried:

    "camera x axes": cameras are held without roll, so every camera's x axis is horizontal; when the x
        axes span a plane (the cameras face different headings, as around a table), up is its normal (the
        least eigenvector of sum x x^T), whatever the cameras' pitch; its sign from the cameras' -y axes
        (from their viewing axes for a top-down scan).
    "pitch 45": when they all face one way, up lies between each camera's -y axis (pitch 0) and minus its
        viewing axis (looking straight down); the sum of both is at most 45 degrees off for any downward
        pitch (15 at 30 or 60 degrees).
    "camera up": the sum of the cameras' -y axes (off by the cameras' pitch when they all face one way).
    "view": minus the sum of their viewing axes (cameras looking down at the support, e.g. top-down).
    A cue is used only when at least 0.3 of the cameras agree on it (0.05 spread for the x axes).
    """
    T = np.asarray(cameras_T, np.float64).reshape(-1, 4, 4)
    m = len(T)
    x, up_axes, view = T[:, :3, 0], -T[:, :3, 1], -T[:, :3, 2]
    cues = []
    w, vecs = np.linalg.eigh(x.T @ x)
    if w[1] >= 0.05 * m:
        e = vecs[:, 0]
        sy, sz = float(up_axes.sum(axis=0) @ e), float(view.sum(axis=0) @ e)
        sign = sy if abs(sy) >= 0.1 * m else sz
        if abs(sign) >= 0.1 * m:
            cues.append(("camera x axes", e * np.sign(sign)))
    for name, axes in (("pitch 45", up_axes + view), ("camera up", up_axes), ("view", view)):
        total = axes.sum(axis=0)
        if np.linalg.norm(total) >= 0.3 * m:
            cues.append((name, total / np.linalg.norm(total)))
    if not cues:
        raise LevelError("the cameras give no up direction (their up and viewing axes cancel out)")
    return cues


def _voxel_sample(xyz: np.ndarray, normals: np.ndarray | None, voxel: float, limit: int,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(points, unit normals) of one point (the first in array order) per `voxel` cell, a seeded subset
    of `limit` beyond. Without `normals`, they are estimated on the sample (Open3D, 30 neighbours within
    3 voxels; the sign does not matter here)."""
    keys = np.floor(xyz / voxel).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    packed = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, first = np.unique(packed, return_index=True)
    pick = np.sort(first)
    if len(pick) > limit:
        pick = pick[np.sort(rng.choice(len(pick), limit, replace=False))]
    sample = xyz[pick]
    if normals is not None:
        return sample, np.asarray(normals, np.float64)[pick]
    o3d = require("open3d", "levelling (normal estimation)")
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sample))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3.0 * voxel, max_nn=30))
    return sample, np.asarray(pcd.normals, np.float64)


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane (unit normal, d) with n . p + d = 0 through (K, 3) points (K >= 3)."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[2]
    return n, float(-n @ c)


def _ransac_plane(pts: np.ndarray, nrm: np.ndarray, up: np.ndarray, tilt_deg: float, s: LevelSettings,
                  rng: np.random.Generator) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Best plane of `pts` within `tilt_deg` of `up`: (normal along +up, d, inlier mask), None without a
    hypothesis. Inliers lie within `distance` of the plane AND have a normal within `normal_deg` of its
    normal (so a horizontal slice through walls, whose points face sideways, holds no inliers)."""
    n_pts = len(pts)
    cos_n = np.cos(np.radians(s.normal_deg))
    pick = slice(None) if n_pts <= 6000 else rng.choice(n_pts, 6000, replace=False)
    score, score_n = pts[pick], nrm[pick]
    idx = rng.integers(0, n_pts, (s.iterations, 3))
    a, b, c = pts[idx[:, 0]], pts[idx[:, 1]], pts[idx[:, 2]]
    normals = np.cross(b - a, c - a)
    length = np.linalg.norm(normals, axis=1)
    ok = length > 1e-9
    normals[ok] /= length[ok, None]
    cos = normals @ up
    normals[cos < 0] *= -1
    ok &= np.abs(cos) >= np.cos(np.radians(tilt_deg))
    if not ok.any():
        return None
    normals, a = normals[ok], a[ok]
    d = -np.einsum("ij,ij->i", normals, a)
    counts = ((np.abs(score @ normals.T + d) < s.distance) & (np.abs(score_n @ normals.T) > cos_n)).sum(axis=0)
    best = int(np.argmax(counts))  # first of the ties: deterministic
    n, dd = normals[best], float(d[best])

    def inliers(n, dd):
        return (np.abs(pts @ n + dd) < s.distance) & (np.abs(nrm @ n) > cos_n)

    mask = inliers(n, dd)
    for _ in range(2):  # least-squares refits on the inliers
        if mask.sum() < 3:
            break
        n, dd = fit_plane(pts[mask])
        if n @ up < 0:
            n, dd = -n, -dd
        mask = inliers(n, dd)
    return n, dd, mask


def _planes_for_cue(pts: np.ndarray, nrm: np.ndarray, up: np.ndarray, centres: np.ndarray, s: LevelSettings,
                    rng: np.random.Generator) -> tuple[list[Plane], bool]:
    """(support planes of the sample under one cue, whether any plane at all was found near the cue): the
    largest plane within max_tilt_deg of the cue sets the horizontal (floor, table top or ceiling alike);
    then only planes within parallel_deg of it."""
    need = max(s.min_points, int(np.ceil(s.min_fraction * len(pts))))
    found_planes: list[tuple[np.ndarray, float, np.ndarray]] = []
    remaining, rem_n = pts, nrm
    ref, tilt = up, s.max_tilt_deg
    for _ in range(s.max_planes):
        if len(remaining) < max(need, 3):
            break
        found = _ransac_plane(remaining, rem_n, ref, tilt, s, rng)
        if found is None:
            break
        n, d, mask = found
        if mask.sum() < need:
            break
        if tilt == s.max_tilt_deg:  # the first, largest plane: the others must be parallel to it
            ref, tilt = n, s.parallel_deg
        if float(np.mean(centres @ n + d)) < 0:  # normal towards the cameras
            n, d = -n, -d
        if n @ up > 0:  # cameras above it: a support plane (a ceiling's cameras-side normal points down)
            found_planes.append((n, d, remaining[mask]))
        remaining, rem_n = remaining[~mask], rem_n[~mask]
    any_plane = tilt != s.max_tilt_deg
    # heights along the first plane's normal, turned towards the cue
    return [Plane(n, d, len(inl), float(np.median(inl @ ref))) for n, d, inl in found_planes], any_plane


def surfaces(planes: list[Plane], merge: float) -> list[list[Plane]]:
    """Planes grouped into surfaces, lowest first: planes whose heights lie within `merge` of the next
    are one surface (a noisy far floor comes out of RANSAC as several parallel layers a centimetre apart)."""
    ordered = sorted(planes, key=lambda p: p.height)
    groups: list[list[Plane]] = []
    for p in ordered:
        if groups and p.height - groups[-1][-1].height <= merge:
            groups[-1].append(p)
        else:
            groups.append([p])
    return groups


def horizontal_planes(xyz: np.ndarray, cameras_T: np.ndarray, settings: LevelSettings = LevelSettings(),
                      normals: np.ndarray | None = None) -> tuple[list[Plane], tuple[str, np.ndarray], int]:
    """(support planes with the cameras above them, the cue (name, unit vector) they were found with, the
    sample size) of a cloud; steps 1-3 of the module docstring. The first cue of `up_cues` under which any
    plane is found is used (a ceiling alone, with the cameras below it, confirms the camera-up cue and
    gives no support plane)."""
    s = settings
    rng = make_rng(s.seed, "level-ransac")
    centres = np.asarray(cameras_T, np.float64).reshape(-1, 4, 4)[:, :3, 3]
    pts, nrm = _voxel_sample(np.asarray(xyz, np.float64), normals, s.sample_voxel, s.max_samples, rng)
    cues = up_cues(cameras_T)
    for cue in cues:
        planes, any_plane = _planes_for_cue(pts, nrm, cue[1], centres, s, rng)
        if planes or any_plane:  # a horizontal found under this cue (if only a ceiling): the cue holds
            return planes, cue, len(pts)
    return [], cues[0], len(pts)


def smallest_rotation(n: np.ndarray, to: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """(3, 3) rotation of least angle taking vector n to vector `to` (Rodrigues; both normalised first)."""
    n = np.asarray(n, np.float64) / np.linalg.norm(n)
    to = np.asarray(to, np.float64) / np.linalg.norm(to)
    v = np.cross(n, to)
    c = float(n @ to)
    if c < -1.0 + 1e-12:  # opposite: half a turn about any axis normal to n
        axis = np.cross(n, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(n, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def find_level(xyz: np.ndarray, cameras_T: np.ndarray, settings: LevelSettings = LevelSettings(),
               normals: np.ndarray | None = None) -> Level:
    """The levelling of an (N, 3) cloud (trajectory frame, metres) seen by cameras with (M, 4, 4)
    T_world_from_camera poses; `normals` (N, 3) the cloud's unit normals (the fused ones; estimated on
    the RANSAC sample when None). See the module docstring. LevelError when no support plane is found."""
    s = settings
    xyz = np.asarray(xyz, np.float64)
    planes, cue, n_sample = horizontal_planes(xyz, cameras_T, s, normals)
    cos_n = np.cos(np.radians(s.normal_deg))
    facing = np.ones(len(xyz), bool)
    if not planes:
        need = max(s.min_points, int(np.ceil(s.min_fraction * n_sample)))
        raise LevelError(
            f"found no support plane (no plane within {s.max_tilt_deg:g} degrees of the cameras' up or view cue with the cameras "
            f"above it and at least {need} of {n_sample} sampled points within {s.distance * 1e3:g} mm)"
        )
    groups = surfaces(planes, s.merge_distance)
    support = max(groups[0], key=lambda p: p.points)  # the lowest surface's largest plane seeds the refit
    centres = np.asarray(cameras_T, np.float64).reshape(-1, 4, 4)[:, :3, 3]
    n, d = support.normal, support.d
    for _ in range(2):  # refit on the full-resolution cloud
        if normals is not None:
            facing = np.abs(np.asarray(normals, np.float64) @ n) > cos_n
        mask = (np.abs(xyz @ n + d) < s.distance) & facing
        if mask.sum() < 3:
            break
        n, d = fit_plane(xyz[mask])
        if float(np.mean(centres @ n + d)) < 0:
            n, d = -n, -d
    dist = xyz @ n + d
    mask = (np.abs(dist) < s.distance) & facing
    rms = float(np.sqrt(np.mean(dist[mask] ** 2))) if mask.any() else 0.0
    T = np.eye(4)
    T[:3, :3] = smallest_rotation(n)
    T[2, 3] = d + s.plane_height
    plane = Plane(n, float(d), int(mask.sum()), support.height)
    tops = tuple(max(g, key=lambda p: p.points) for g in groups)  # one plane per surface, lowest first
    return Level(T, plane, int(mask.sum()), rms, tops, cue[1], cue[0])


def apply_level(T: np.ndarray, xyz: np.ndarray, normal: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """(xyz', normal') = (R xyz + t, R normal) as float32, for (N, 3) arrays and a rigid 4x4 T."""
    T = np.asarray(T, np.float64)
    out = (np.asarray(xyz, np.float64) @ T[:3, :3].T + T[:3, 3]).astype(np.float32)
    if normal is None:
        return out, None
    return out, (np.asarray(normal, np.float64) @ T[:3, :3].T).astype(np.float32)
