"""Grasp planning from points: primitive fits, antipodal sampling, collision filtering, scoring.

Input: one object's points (N, 3) (the target), every other point of the scene (M, 3) (obstacles:
the table, other objects, anything unlabelled), optionally the height of the supporting surface, and the
gripper's measured geometry (`scene_gen.grasping.gripper.GripperGeometry`). All in the world frame (metres,
z up). Output: `GraspCandidate`s in the grasp frame convention of `scene_gen.grasping.frames`, best first.

Candidates come from two sources:
    primitives  the points are fitted with a gravity-aligned oriented box (minimum-area rectangle of
                their footprint), an upright cylinder, a lying cylinder (about the first principal axis)
                and a sphere; the best-fitting one (smallest mean distance of the points to its surface)
                gives top-down and side grasps (and rim grasps for an open, hollow upright cylinder:
                a bowl or a mug), the box always adds its own as a fallback.
    antipodal   surface points are sampled (seeded); a normal is estimated at each from its neighbours
                (PCA of a k-nearest neighbourhood); the ray into the surface finds the opposite surface;
                the pair is kept when both normals lie within `antipodal_angle` of the line; approach
                directions perpendicular to the line are tried from straight down to horizontal.
Each candidate is then checked against the points with a kd-tree: no point (of the target or of an
obstacle, `collision_points` or more) may lie in the gripper's boxes (inflated by `clearance`) at the
grasp pose or anywhere on the approach from the pre-grasp pose; no obstacle point may lie between the
pads; the target's width between the pads must fit the opening with `width_margin` to spare; at least
`min_pad_points` target points must lie between the pads, on surfaces facing the closing axis within
`max_contact_angle` on both sides, and the target may not widen just beyond the fingertips (a wedge that
the squeeze would push out of the pads); no finger may lie inside the target's volume (its best primitive:
surface points alone cannot show a finger buried in a solid); and every box must stay `clearance`
above the support. Survivors are scored in [0, 1] (weights in `PlannerSettings`) and ranked; near-duplicates
are suppressed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scene_gen.grasping.frames import grasp_pose, invert
from scene_gen.grasping.gripper import GripperGeometry
from scene_gen.grasping.primitives import (  # noqa: F401
    PrimitiveFit,
    fit_box,
    fit_lying_cylinder,
    fit_primitives,
    fit_sphere,
    fit_upright_cylinder,
    inside_primitive,
)
from toolkit.errors import ContractError
from toolkit.seeding import make_rng

#: Candidate sources, as written in `GraspCandidate.source`.
SOURCES = ("box_top", "box_side", "cylinder_top", "cylinder_side", "rim", "lying_cylinder_top",
           "sphere_top", "sphere_side", "antipodal")


@dataclass(frozen=True)
class PlannerSettings:
    """How grasps are planned. Lengths in metres, angles in radians.

    Attributes:
        primitives / antipodal: which candidate sources to use.
        target_voxel / obstacle_voxel: voxel sizes the points are thinned to first.
        antipodal_samples: surface points sampled as first contacts.  normal_neighbors: k of the normals' PCA.
        antipodal_angle: largest angle between a contact normal and the closing line.
        approach_angles: approach directions tried per antipodal pair (from straight down to horizontal).
        line_radius: how near the closing line a point must be to count as the opposite contact.
        pregrasp_distance: approach length checked for collisions (as the trial's).
        clearance: margin added around every gripper box for collision checks.
        collision_points: this many points inside a box make a collision (fusion noise tolerance).
        width_margin: the target's width between the pads must be at most opening - width_margin.
        min_width: and at least this.  min_pad_points: target points that must lie between the pads.
        max_candidates: at most this many ranked candidates are returned per object.
        support_band: obstacle points less than this above the support are taken as the support's own (its
            fusion noise): the support is checked as a plane instead.
        max_contact_angle: on each side, the surface normals at the contact must face the closing axis within
            this angle (80th percentile of their cosines; normals of fused clouds are noisy on thin parts).
        wedge_depth / wedge_growth: the target may not be wider (by more than wedge_growth, or 10 %) within
            wedge_depth beyond the pads' fingertip edge than between the pads: a squeeze above the equator
            of a round object pushes it out past the fingertips.
        inside_tolerance: a finger sample point deeper than this inside the target's volume primitive (the
            best fit; the upright cylinder for a container) rejects the candidate.
        dedup_distance / dedup_angle: two candidates closer than both are duplicates (the lower-scored one goes).
        weights: score weights of (centre, antipodal, contact, approach, width, clearance).
        seed: root seed of the antipodal sampling (an object's stream is derived from it and its key).
    """

    primitives: bool = True
    antipodal: bool = True
    target_voxel: float = 0.003
    obstacle_voxel: float = 0.004
    antipodal_samples: int = 200
    normal_neighbors: int = 16
    antipodal_angle: float = 0.3
    approach_angles: int = 3
    line_radius: float = 0.003
    pregrasp_distance: float = 0.06
    clearance: float = 0.003
    collision_points: int = 3
    width_margin: float = 0.006
    min_width: float = 0.002
    min_pad_points: int = 6
    max_candidates: int = 50
    support_band: float = 0.006
    max_contact_angle: float = 1.0
    wedge_depth: float = 0.01
    wedge_growth: float = 0.004
    inside_tolerance: float = 0.004
    dedup_distance: float = 0.008
    dedup_angle: float = 0.25
    weights: tuple[float, float, float, float, float, float] = (0.3, 0.2, 0.15, 0.15, 0.1, 0.1)
    seed: int = 0

    def __post_init__(self) -> None:
        for key in ("target_voxel", "obstacle_voxel", "antipodal_angle", "line_radius", "width_margin"):
            if not float(getattr(self, key)) > 0:
                raise ContractError(f"PlannerSettings.{key} must be > 0, got {getattr(self, key)!r}")
        if self.antipodal_samples < 0 or self.normal_neighbors < 3 or self.approach_angles < 1:
            raise ContractError("PlannerSettings: antipodal_samples >= 0, normal_neighbors >= 3, approach_angles >= 1")
        if self.collision_points < 1 or self.min_pad_points < 1 or self.max_candidates < 1:
            raise ContractError("PlannerSettings: collision_points, min_pad_points, max_candidates must be >= 1")
        if len(self.weights) != 6 or min(self.weights) < 0 or sum(self.weights) <= 0:
            raise ContractError("PlannerSettings.weights must be six non-negative numbers with a positive sum")
        if not (self.primitives or self.antipodal):
            raise ContractError("PlannerSettings: enable primitives, antipodal or both")


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """A ranked grasp. pose: (4, 4) T_world_from_grasp; width: the target's width between the pads (m);
    score in [0, 1]; source: one of SOURCES; features: the score's components."""

    pose: np.ndarray
    width: float
    score: float
    source: str
    features: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"pose": [[round(float(x), 9) for x in row] for row in self.pose], "width": round(self.width, 6),
                "score": round(self.score, 6), "source": self.source,
                "features": {k: round(float(v), 6) for k, v in self.features.items()}}


@dataclass(frozen=True, eq=False)
class ObjectPlan:
    """Planning outcome for one object: its primitive fits, ranked candidates and rejection counts."""

    fits: tuple[PrimitiveFit, ...]
    best_fit: str
    candidates: tuple[GraspCandidate, ...]
    generated: int
    rejected: dict = field(default_factory=dict)
    support_height: float = float("nan")

    @property
    def best(self) -> GraspCandidate | None:
        return self.candidates[0] if self.candidates else None


# ---------------------------------------------------------------------------------------- points


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """(K, 3) one point per occupied voxel (the first in input order; deterministic)."""
    pts = np.asarray(points, np.float64)
    if len(pts) == 0:
        return pts.reshape(0, 3)
    keys = np.floor(pts / voxel).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]  # one int per voxel (injective)
    _, first = np.unique(flat, return_index=True)
    return pts[np.sort(first)]


def estimate_normals(points: np.ndarray, k: int = 16, tree=None) -> np.ndarray:
    """(N, 3) unit normals by PCA of each point's k nearest neighbours, pointing away from the centroid."""
    from scipy.spatial import cKDTree

    pts = np.asarray(points, np.float64)
    n = len(pts)
    if n < 3:
        return np.tile([0.0, 0.0, 1.0], (n, 1))
    tree = tree or cKDTree(pts)
    k = min(k, n)
    _, idx = tree.query(pts, k=k)
    nb = pts[idx]  # (N, k, 3)
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    out = pts - pts.mean(axis=0)
    flip = np.einsum("ni,ni->n", normals, out) < 0
    normals[flip] *= -1
    return normals


def estimate_support_height(target: np.ndarray, obstacles: np.ndarray, margin: float = 0.05) -> float:
    """z of the surface an object stands on: the median height of obstacle points around its footprint
    and near its lowest point; the object's lowest point when none are there."""
    zmin = float(target[:, 2].min())
    if len(obstacles) == 0:
        return zmin
    lo, hi = target[:, :2].min(axis=0) - margin, target[:, :2].max(axis=0) + margin
    near = obstacles[np.all((obstacles[:, :2] >= lo) & (obstacles[:, :2] <= hi), axis=1)]
    near = near[(near[:, 2] > zmin - 0.03) & (near[:, 2] < zmin + 0.01)]
    return float(np.median(near[:, 2])) if len(near) >= 10 else zmin


# ---------------------------------------------------------------------------------------- fits


@dataclass(frozen=True)
class _Reach:
    """Where the TCP may go relative to the gripper's geometry (grasp frame)."""

    pad_half: float  # half the pads' length along z
    palm_depth: float  # distance from the TCP back to the palm's front (along -z)
    tip_depth: float  # how far the fingers reach beyond the TCP (along +z)
    finger_half_width: float  # half the gripper's extent along y (palm included)


def _reach(geo: GripperGeometry) -> _Reach:
    palm = geo.boxes[np.array([k == "palm" for k in geo.kinds])]
    fingers = geo.boxes[np.array([k != "palm" for k in geo.kinds])]
    palm_depth = float(-palm[:, 1, 2].max()) if len(palm) else 0.05
    tip = float(fingers[:, 1, 2].max())
    fy = float(np.abs(geo.boxes[:, :, 1]).max())
    return _Reach(pad_half=(geo.pad_z[1] - geo.pad_z[0]) / 2, palm_depth=max(palm_depth, 0.0), tip_depth=tip,
                  finger_half_width=fy)


#: Least overlap (m) of the pads with an object's side for a top-down primitive grasp.
_MIN_OVERLAP = 0.005


def _top_z(fit_top: float, height: float, support: float, reach: _Reach, clearance: float) -> list[float]:
    """TCP heights for a top-down grasp of an object whose top is at `fit_top`: mid-height (limited by the
    palm) and shallow, both kept above the support by the fingertips plus clearance."""
    z_low = support + reach.tip_depth + clearance
    deep = fit_top - min(height / 2, reach.palm_depth - clearance)
    shallow = fit_top - reach.pad_half - 0.002
    out = []
    for z in (deep, shallow):
        z = max(z, z_low)
        # the pads must overlap the object's side by at least `_MIN_OVERLAP` (a low object: the TCP may sit
        # above its top, the fingertips just above the support)
        if z - reach.pad_half <= fit_top - _MIN_OVERLAP and all(abs(z - o) > 0.004 for o in out):
            out.append(z)
    return out


def _side_z(center_z: float, support: float, reach: _Reach, clearance: float, top: float) -> float | None:
    z = max(center_z, support + reach.finger_half_width + clearance)
    return z if z < top - 0.003 else None


def primitive_candidates(fit: PrimitiveFit, geo: GripperGeometry, support: float, clearance: float,
                         reach: _Reach | None = None) -> list[tuple[np.ndarray, str]]:
    """(pose, source) grasps suggested by one primitive (unchecked)."""
    reach = reach or _reach(geo)
    down = np.array([0.0, 0.0, -1.0])
    top = float(fit.center[2] + fit.size[2] / 2) if fit.kind != "lying_cylinder" and fit.kind != "sphere" else None
    out: list[tuple[np.ndarray, str]] = []
    c = fit.center
    if fit.kind == "box":
        u, v = fit.axes[:, 0], fit.axes[:, 1]
        a, b, h = fit.size
        for zc in _top_z(top, h, support, reach, clearance):
            for close, along, length in ((v, u, a), (u, v, b)):
                offsets = (0.0,) if length < 0.08 else (0.0, -length / 4, length / 4)
                for off in offsets:
                    p = np.array([c[0], c[1], zc]) + along * off
                    out.append((grasp_pose(p, down, close), "box_top"))
        zs = _side_z(c[2], support, reach, clearance, top)
        if zs is not None:
            for app, close, depth in ((u, v, a), (-u, v, a), (v, u, b), (-v, u, b)):
                s = min(0.0, reach.palm_depth - depth / 2 - clearance)
                if s < -(depth / 2) + reach.pad_half:
                    continue
                p = np.array([c[0], c[1], zs]) + app * s
                out.append((grasp_pose(p, app, close), "box_side"))
    elif fit.kind == "cylinder":
        r, h = fit.size[0] / 2, fit.size[2]
        yaws = np.arange(4) * np.pi / 4
        for zc in _top_z(top, h, support, reach, clearance):
            for yaw in yaws:
                close = np.array([np.cos(yaw), np.sin(yaw), 0.0])
                out.append((grasp_pose([c[0], c[1], zc], down, close), "cylinder_top"))
        zs = _side_z(c[2], support, reach, clearance, top)
        if zs is not None:
            for yaw in np.arange(8) * np.pi / 4:
                app = np.array([np.cos(yaw), np.sin(yaw), 0.0])
                close = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
                s = min(0.0, reach.palm_depth - r - clearance)
                if s < -r + reach.pad_half:
                    continue
                out.append((grasp_pose(np.array([c[0], c[1], zs]) + app * s, app, close), "cylinder_side"))
        if fit.hollow:
            mid = fit.rim_radius
            depth = min(h * 0.5, reach.palm_depth - clearance, 2 * reach.pad_half)
            zc = max(top - depth / 2 - 0.002, support + reach.tip_depth + clearance)
            for yaw in np.arange(8) * np.pi / 4:
                radial = np.array([np.cos(yaw), np.sin(yaw), 0.0])
                out.append((grasp_pose(np.array([c[0], c[1], zc]) + radial * mid, down, radial), "rim"))
    elif fit.kind == "lying_cylinder":
        w, r, length = fit.axes[:, 0], fit.size[0] / 2, fit.size[2]
        close = np.cross([0.0, 0.0, 1.0], w)
        top = c[2] + r
        offsets = (0.0,) if length < 0.08 else (0.0, -length / 4, length / 4)
        for zc in _top_z(top, 2 * r, support, reach, clearance):
            for off in offsets:
                out.append((grasp_pose(np.array([c[0], c[1], zc]) + w * off, down, close), "lying_cylinder_top"))
    elif fit.kind == "sphere":
        r = fit.size[0] / 2
        top = c[2] + r
        for zc in _top_z(top, 2 * r, support, reach, clearance):
            for yaw in np.arange(4) * np.pi / 4:
                out.append((grasp_pose([c[0], c[1], zc], down, [np.cos(yaw), np.sin(yaw), 0.0]), "sphere_top"))
        zs = _side_z(c[2], support, reach, clearance, top)
        if zs is not None:
            for yaw in np.arange(8) * np.pi / 4:
                app = np.array([np.cos(yaw), np.sin(yaw), 0.0])
                s = min(0.0, reach.palm_depth - r - clearance)
                if s >= -r + reach.pad_half:
                    out.append((grasp_pose(np.array([c[0], c[1], zs]) + app * s, app, [-np.sin(yaw), np.cos(yaw), 0.0]),
                                "sphere_side"))
    return out


def antipodal_candidates(points: np.ndarray, normals: np.ndarray, geo: GripperGeometry, settings: PlannerSettings,
                         rng: np.random.Generator) -> list[tuple[np.ndarray, str]]:
    """(pose, "antipodal") grasps from sampled antipodal point pairs (unchecked)."""
    n = len(points)
    if n < 10 or settings.antipodal_samples == 0:
        return []
    max_w = geo.opening - settings.width_margin
    picks = rng.choice(n, size=min(settings.antipodal_samples, n), replace=False)
    cos_lim = np.cos(settings.antipodal_angle)
    out = []
    up = np.array([0.0, 0.0, 1.0])
    for i in picks:
        p1, d = points[i], -normals[i]
        rel = points - p1
        t = rel @ d
        perp = np.linalg.norm(rel - np.outer(t, d), axis=1)
        hit = (t > settings.min_width) & (t < max_w) & (perp < settings.line_radius)
        if not np.any(hit):
            continue
        j = np.flatnonzero(hit)[np.argmin(t[hit])]
        if abs(float(normals[j] @ d)) < cos_lim:
            continue
        width = float(t[j])
        x = (points[j] - p1) / max(np.linalg.norm(points[j] - p1), 1e-12)
        if abs(float(normals[i] @ x)) < cos_lim:
            continue
        centre = p1 + x * width / 2
        # approach directions perpendicular to x, from the most downward one to horizontal
        down = -up - (-up @ x) * x
        if np.linalg.norm(down) < 1e-6:  # closing axis vertical: approach horizontally
            down = np.cross(x, [1.0, 0.0, 0.0])
            if np.linalg.norm(down) < 1e-6:
                down = np.cross(x, [0.0, 1.0, 0.0])
        down /= np.linalg.norm(down)
        side = np.cross(x, down)
        k = settings.approach_angles
        angles = np.linspace(0.0, np.pi / 2, k) if k > 1 else np.zeros(1)
        for a in angles:
            for sgn in ((1.0,) if a == 0 else (1.0, -1.0)):
                z = np.cos(a) * down + sgn * np.sin(a) * side
                if z[2] > 0.05:  # never from below
                    continue
                out.append((grasp_pose(centre, z, x), "antipodal"))
    return out


# ---------------------------------------------------------------------------------------- checks


@dataclass(frozen=True, eq=False)
class _Check:
    ok: bool
    reason: str
    width: float = 0.0
    features: dict | None = None


def _finger_samples(geo: GripperGeometry) -> np.ndarray:
    """(S, 3) sample points of the finger and pad boxes (centres and shrunk corners), grasp frame."""
    out = []
    for (lo, hi), kind in zip(geo.boxes, geo.kinds, strict=True):
        if kind == "palm":
            continue
        c, h = (lo + hi) / 2, (hi - lo) / 2 * 0.6
        out.append(c)
        out.extend(c + h * np.array([sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1))
    return np.asarray(out).reshape(-1, 3)


def _fingers_inside(T: np.ndarray, geo: GripperGeometry, volume: PrimitiveFit, tolerance: float) -> bool:
    pts = _finger_samples(geo) @ T[:3, :3].T + T[:3, 3]
    return bool(inside_primitive(pts, volume, tolerance).any())


def _corners(geo: GripperGeometry) -> np.ndarray:
    """(8K, 3) corners of the gripper's boxes in the grasp frame."""
    b = geo.boxes
    idx = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    return np.stack([b[:, idx[:, 0], 0], b[:, idx[:, 1], 1], b[:, idx[:, 2], 2]], axis=-1).reshape(-1, 3)


def _inside(local: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N,) bool: which of the (N, 3) points lie in the closed box [lo, hi]."""
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    return (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]) & (z >= lo[2]) & (z <= hi[2])


def check_candidate(T: np.ndarray, target: np.ndarray, target_normals: np.ndarray, obstacles: np.ndarray,
                    target_tree, obstacle_tree, geo: GripperGeometry, settings: PlannerSettings,
                    support: float | None, centroid: np.ndarray, size: float,
                    volume: PrimitiveFit | None = None) -> _Check:
    """Collision, width, contact-angle and containment checks of one candidate; its score features when it passes.

    `volume`: a primitive standing for the target's solid (points lie on surfaces only, so a finger
    wholly inside the object touches none): no finger may be inside it.
    """
    clr = settings.clearance
    d = settings.pregrasp_distance
    radius = geo.radius + d + clr
    centre = T[:3, 3]
    Tinv = invert(T)
    it = target_tree.query_ball_point(centre, radius)
    tl = target[it] @ Tinv[:3, :3].T + Tinv[:3, 3] if it else np.zeros((0, 3))
    io = obstacle_tree.query_ball_point(centre, radius) if obstacle_tree is not None else []
    ol = obstacles[io] @ Tinv[:3, :3].T + Tinv[:3, 3] if io else np.zeros((0, 3))
    boxes = geo.boxes
    if len(ol):
        # every obstacle test below looks inside the gripper's boxes (swept back by d, grown by clr + 2 cm):
        # the points outside their common bounding box cannot count, so they are dropped once here
        reach_lo = boxes[:, 0].min(axis=0) - clr - 0.02 - np.array([0.0, 0.0, d])
        reach_hi = boxes[:, 1].max(axis=0) + clr + 0.02
        ol = ol[_inside(ol, reach_lo, reach_hi)]
    # support: every box corner above the support plane, at the grasp pose
    if support is not None:
        zw = _corners(geo) @ T[2, :3] + T[2, 3]
        if zw.min() < support + clr * 0.5:
            return _Check(False, "support")
    # the pads' closing region (between the inner faces, over the pads' area)
    x0, x1 = geo.pad_x
    ylo, yhi = geo.pad_y
    zlo, zhi = geo.pad_z
    between_lo = np.array([x0, ylo, zlo])
    between_hi = np.array([x1, yhi, zhi])
    inside_t = _inside(tl, between_lo, between_hi) if len(tl) else np.zeros(0, bool)
    if inside_t.sum() < settings.min_pad_points:
        return _Check(False, "no_contact")
    xs = tl[inside_t, 0]
    width = float(xs.max() - xs.min())
    if width > geo.opening - settings.width_margin or width < settings.min_width:
        return _Check(False, "width", width)
    pad_side = np.array([clr, clr, 0.0])  # not deeper or shallower: the support's noise lies below the pads
    if len(ol) and _inside(ol, between_lo - pad_side, between_hi + pad_side).sum() >= settings.collision_points:
        return _Check(False, "obstacle_between", width)
    # contacts: on each side the surface must face the closing axis within max_contact_angle (else the
    # squeeze wedges the object out of the pads)
    contact_pts = np.asarray(it)[np.flatnonzero(inside_t)]
    nl = target_normals[contact_pts]
    x_axis = T[:3, 0]
    cosines = []
    for side in (np.abs(xs - xs.min()) < 0.003, np.abs(xs - xs.max()) < 0.003):
        # the 80th percentile: points on the edge of a neighbouring face (a thin object's top) do not count
        cosines.append(float(np.percentile(np.abs(nl[side] @ x_axis), 80)) if side.any() else 0.0)
    if min(cosines) < np.cos(settings.max_contact_angle):
        return _Check(False, "contact_angle", width)
    # wedge: the object widening just beyond the fingertips' edge of the pads squeezes out past them
    beyond = _inside(tl, np.array([x0 - 0.02, ylo, zhi]), np.array([x1 + 0.02, yhi, zhi + settings.wedge_depth]))
    if beyond.sum() >= settings.min_pad_points:
        xb = tl[beyond, 0]
        if (xb.max() - xb.min()) > width + max(settings.wedge_growth, 0.1 * width):
            return _Check(False, "wedge", width)
    if volume is not None and _fingers_inside(T, geo, volume, settings.inside_tolerance):
        return _Check(False, "inside_object", width)
    # gripper boxes at the grasp pose and swept back along the approach to the pre-grasp pose
    min_clear = np.inf
    for lo, hi in boxes:
        lo_s = lo - clr
        lo_s = np.array([lo_s[0], lo_s[1], lo_s[2] - d])
        hi_s = hi + clr
        for pts, name in ((tl, "collision_target"), (ol, "collision")):
            if len(pts) and _inside(pts, lo_s, hi_s).sum() >= settings.collision_points:
                return _Check(False, name, width)
        if len(ol):
            lo_w, hi_w = lo_s - 0.02, hi_s + 0.02
            near = ol[_inside(ol, lo_w, hi_w)]
            if len(near):
                gap = np.max(np.maximum(lo_s - near, near - hi_s), axis=1)
                min_clear = min(min_clear, float(gap.min()))
    # features
    w = settings.weights
    z_axis = T[:3, 2]
    rel = centroid - centre
    off = float(np.linalg.norm(rel - (rel @ x_axis) * x_axis))
    f_centre = max(0.0, 1.0 - off / max(0.5 * size, 1e-6))
    f_anti = float(np.mean(cosines))
    area = (yhi - ylo) * (zhi - zlo)
    expected = 2 * area / settings.target_voxel ** 2
    f_contact = min(1.0, inside_t.sum() / max(expected, 1.0))
    f_approach = 0.5 + 0.5 * max(0.0, -float(z_axis[2]))
    f_width = min(1.0, (geo.opening - width) / (0.25 * geo.opening))
    f_clear = 1.0 if not np.isfinite(min_clear) else min(1.0, max(min_clear, 0.0) / 0.02)
    feats = {"centre": f_centre, "antipodal": f_anti, "contact": f_contact, "approach": f_approach, "width": f_width,
             "clearance": f_clear}
    score = sum(wi * f for wi, f in zip(w, feats.values(), strict=True)) / sum(w)
    feats["score"] = score
    return _Check(True, "", width, feats)


# ---------------------------------------------------------------------------------------- planning


def plan_object(target_points: np.ndarray, obstacle_points: np.ndarray, geometry: GripperGeometry,
                settings: PlannerSettings = PlannerSettings(), support_height: float | None = None,
                key: str | int = 0) -> ObjectPlan:
    """Ranked grasps of one object (see the module docstring).

    Args:
        target_points: (N, 3) the object's points, world metres.
        obstacle_points: (M, 3) every other point of the scene (may be empty).
        geometry: the gripper's measured geometry.
        support_height: z of the supporting surface; estimated from the points when None.
        key: names this object's random stream under `settings.seed` (an instance id).
    """
    from scipy.spatial import cKDTree

    tp = np.asarray(target_points, np.float64).reshape(-1, 3)
    op = np.asarray(obstacle_points, np.float64).reshape(-1, 3)
    if not (np.all(np.isfinite(tp)) and np.all(np.isfinite(op))):
        raise ContractError("plan_object: points must be finite")
    target = voxel_downsample(tp, settings.target_voxel)
    obstacles = voxel_downsample(op, settings.obstacle_voxel)
    if len(target) < 10:
        return ObjectPlan(fits=(), best_fit="", candidates=(), generated=0, rejected={"too_few_points": 1})
    support = estimate_support_height(target, obstacles) if support_height is None else float(support_height)
    # points at the support's height belong to it: fused target points below it are table, obstacle points
    # within `support_band` above it are the table's own noise (the support plane check covers the table)
    target = target[target[:, 2] > support + 0.001]
    obstacles = obstacles[obstacles[:, 2] > support + settings.support_band]
    if len(target) < 10:
        return ObjectPlan(fits=(), best_fit="", candidates=(), generated=0, rejected={"too_few_points": 1},
                          support_height=support)
    ttree = cKDTree(target)
    otree = cKDTree(obstacles) if len(obstacles) else None
    normals = estimate_normals(target, settings.normal_neighbors, ttree)
    fits = fit_primitives(target)
    best_fit = min(fits, key=lambda f: f.residual)
    box = fits[0]
    raw: list[tuple[np.ndarray, str]] = []
    reach = _reach(geometry)
    if settings.primitives:
        raw += primitive_candidates(best_fit, geometry, support, settings.clearance, reach)
        if best_fit.kind != "box":
            raw += primitive_candidates(box, geometry, support, settings.clearance, reach)
        if fits[1].hollow and best_fit is not fits[1]:  # an open container: its rim grasps too
            raw += primitive_candidates(fits[1], geometry, support, settings.clearance, reach)
    if settings.antipodal:
        rng = make_rng(settings.seed, "antipodal", key)
        raw += antipodal_candidates(target, normals, geometry, settings, rng)
    centroid = target.mean(axis=0)
    size = float(np.max(target.max(axis=0) - target.min(axis=0)))
    volume = fits[1] if fits[1].hollow else best_fit
    kept: list[GraspCandidate] = []
    rejected: dict[str, int] = {}
    for T, source in raw:
        chk = check_candidate(T, target, normals, obstacles, ttree, otree, geometry, settings, support, centroid, size,
                              volume)
        if not chk.ok:
            rejected[chk.reason] = rejected.get(chk.reason, 0) + 1
            continue
        feats = dict(chk.features or {})
        score = feats.pop("score")
        kept.append(GraspCandidate(pose=T, width=chk.width, score=float(score), source=source, features=feats))
    ranked = _dedup(sorted(kept, key=lambda c: -c.score), settings)
    return ObjectPlan(fits=fits, best_fit=best_fit.kind, candidates=tuple(ranked), generated=len(raw),
                      rejected=dict(sorted(rejected.items())), support_height=support)


def _dedup(ranked: list[GraspCandidate], settings: PlannerSettings) -> list[GraspCandidate]:
    """Best-first suppression of near-duplicates (the finger-swapped twin counts as the same grasp),
    up to `max_candidates` survivors."""
    out: list[GraspCandidate] = []
    pos = np.zeros((0, 3))
    rot = np.zeros((0, 3, 3))
    cos_lim = np.cos(settings.dedup_angle)
    for c in ranked:
        if len(out) >= settings.max_candidates:
            break
        if len(out):
            near = np.linalg.norm(pos - c.pose[:3, 3], axis=1) < settings.dedup_distance
            if near.any():
                R = np.einsum("kji,jl->kil", rot[near], c.pose[:3, :3])  # R_kept^T R_c
                tr = np.trace(R, axis1=1, axis2=2)
                tr_flip = tr - 2 * (R[:, 0, 0] + R[:, 1, 1])  # trace of R @ diag(-1, -1, 1)
                # angle < limit  <=>  (trace - 1) / 2 > cos(limit)
                if np.any(np.maximum(tr, tr_flip) > 1 + 2 * cos_lim):
                    continue
        out.append(c)
        pos = np.vstack([pos, c.pose[:3, 3]])
        rot = np.concatenate([rot, c.pose[None, :3, :3]])
    return out


def plan_scene(xyz: np.ndarray, instance: np.ndarray, geometry: GripperGeometry,
               settings: PlannerSettings = PlannerSettings(), support_height: float | None = None,
               instances: tuple[int, ...] | None = None, min_points: int = 30) -> dict[int, ObjectPlan]:
    """Plans for every object instance (id >= 1) of a labelled cloud, in ascending instance order.

    Args:
        xyz: (N, 3) world points.  instance: (N,) ints, objects >= 1 (0 and -1: not an object).
        instances: only these ids (default: every id >= 1 with at least `min_points` points).
    """
    xyz = np.asarray(xyz, np.float64)
    inst = np.asarray(instance).astype(np.int64)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or inst.shape != (len(xyz),):
        raise ContractError(f"plan_scene: xyz must be (N, 3) and instance (N,), got {xyz.shape} and {inst.shape}")
    ids = [int(i) for i in np.unique(inst) if i >= 1 and (inst == i).sum() >= min_points]
    if instances is not None:
        ids = [i for i in sorted(set(int(i) for i in instances)) if (inst == i).any()]
    out = {}
    for i in ids:
        mask = inst == i
        out[i] = plan_object(xyz[mask], xyz[~mask], geometry, settings, support_height, key=i)
    return out
