"""Gravity-aligned primitive fits to an object's points, for grasp planning (`planner`).

Input: one object's points (N, 3), world frame, metres, z up. Fits: an oriented box (minimum-area rectangle
of the footprint, z extent from the points), an upright cylinder (robust circle fit of the footprint), a
lying cylinder (about the first principal axis) and a sphere. Each `PrimitiveFit` records its residual
(mean distance of the points to its surface), so the planner can pick the best-fitting one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.errors import ContractError


@dataclass(frozen=True, eq=False)
class PrimitiveFit:
    """A shape fitted to an object's points.

    Attributes:
        kind: "box", "cylinder" (upright), "lying_cylinder" or "sphere".
        center: (3,) world metres (a box's: its centre; a cylinder's: on its axis at mid-height).
        axes: (3, 3) columns = the primitive's axes (box: long side, short side, up; cylinder: axis first).
        size: (3,) box extents along `axes`; cylinder (2 radius, 2 radius, length); sphere (2r, 2r, 2r).
        residual: mean distance (m) from the points to the fitted surface.
        hollow: an upright cylinder open at the top (its inside shows): a container; `inner_radius` is
            its inner wall's distance from the axis, `rim_radius` its rim's.
    """

    kind: str
    center: np.ndarray
    axes: np.ndarray
    size: np.ndarray
    residual: float
    hollow: bool = False
    inner_radius: float = 0.0
    rim_radius: float = 0.0

def _min_area_rect(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre (2,), unit long axis (2,), (long, short) extents) of the minimum-area bounding rectangle."""
    from scipy.spatial import ConvexHull

    try:
        hull = xy[ConvexHull(xy).vertices]
    except Exception:
        hull = xy
    best = None
    edges = np.roll(hull, -1, axis=0) - hull
    for e in edges:
        n = np.linalg.norm(e)
        if n < 1e-12:
            continue
        u = e / n
        v = np.array([-u[1], u[0]])
        pu, pv = hull @ u, hull @ v
        area = (pu.max() - pu.min()) * (pv.max() - pv.min())
        if best is None or area < best[0] - 1e-15:
            best = (area, u, v, pu, pv)
    if best is None:
        c = xy.mean(axis=0)
        return c, np.array([1.0, 0.0]), np.zeros(2)
    _, u, v, pu, pv = best
    du, dv = pu.max() - pu.min(), pv.max() - pv.min()
    centre = u * (pu.max() + pu.min()) / 2 + v * (pv.max() + pv.min()) / 2
    if dv > du:
        u, v, du, dv = v, -u, dv, du
    if u[0] < 0 or (u[0] == 0 and u[1] < 0):  # canonical sign
        u = -u
    return centre, u, np.array([du, dv])


def fit_box(points: np.ndarray) -> PrimitiveFit:
    """Gravity-aligned oriented box: minimum-area rectangle of the footprint, z range of the points."""
    c2, u2, (du, dv) = _min_area_rect(points[:, :2])
    zlo, zhi = float(points[:, 2].min()), float(points[:, 2].max())
    u = np.array([u2[0], u2[1], 0.0])
    v = np.array([-u2[1], u2[0], 0.0])
    axes = np.stack([u, v, np.array([0.0, 0.0, 1.0])], axis=1)
    center = np.array([c2[0], c2[1], (zlo + zhi) / 2])
    size = np.array([du, dv, zhi - zlo])
    local = (points - center) @ axes
    half = size / 2
    # distance to the surface of the box, for points inside or outside: |gap to the nearest face|
    d_out = np.linalg.norm(np.maximum(np.abs(local) - half, 0.0), axis=1)
    d_in = np.min(half - np.abs(local), axis=1)
    resid = np.where(d_out > 0, d_out, np.maximum(d_in, 0.0))
    return PrimitiveFit("box", center, axes, size, float(resid.mean()))


def _circle_fit(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic (Kasa) least-squares circle: (centre (2,), radius)."""
    A = np.column_stack([2 * xy, np.ones(len(xy))])
    b = (xy ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2]
    r = float(np.sqrt(max(sol[2] + c @ c, 0.0)))
    return c, r


def _robust_circle(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circle fit that drops outliers (a mug's handle, stray points) in three refits;
    (centre, the inliers' distances from it)."""
    c, r = _circle_fit(xy)
    for _ in range(3):
        res = np.abs(np.linalg.norm(xy - c, axis=1) - r)
        keep = res <= max(2.5 * np.median(res), 1e-4)
        if keep.sum() < 10 or keep.all():
            break
        xy = xy[keep]
        c, r = _circle_fit(xy)
    return c, np.linalg.norm(xy - c, axis=1)


def fit_upright_cylinder(points: np.ndarray) -> PrimitiveFit:
    """Cylinder with a vertical axis: a robust circle fit of the side points; hollow when its inside shows.

    The radius is the 90th percentile of the inlying side points' distances from the axis (the outer
    surface even when the inner wall of a container is seen too)."""
    zlo, zhi = float(points[:, 2].min()), float(points[:, 2].max())
    h = zhi - zlo
    side = points[points[:, 2] < zhi - 0.1 * h] if h > 0 else points
    if len(side) < 10:
        side = points
    c, inlier_rad = _robust_circle(side[:, :2])
    rad = np.linalg.norm(points[:, :2] - c, axis=1)
    r = float(np.percentile(inlier_rad, 90))
    r_med = float(np.median(inlier_rad))
    # points near the top cap (flat lids) are not on the side: distance to the nearer of side and cap
    d_side = np.abs(rad - r)
    d_cap = np.where(rad <= r, np.abs(points[:, 2] - zhi), np.inf)
    resid = float(np.minimum(d_side, d_cap).mean())
    hollow, inner, rim = False, 0.0, 0.0
    if r > 0 and h > 0:
        # an open container: its top is a rim, empty around the axis (a can's lid, a bottle's cap, a fruit's
        # crown, a lying mug's side all put points there), and its inside shows below the rim
        ring = points[:, 2] > zhi - min(0.01, 0.2 * h)
        open_top = ring.sum() >= 10 and (ring & (rad < 0.5 * r_med)).sum() <= 0.02 * ring.sum()
        xy = points[:, :2] - points[:, :2].mean(axis=0)
        ev = np.linalg.eigvalsh(xy.T @ xy)
        round_footprint = ev[0] > 0 and np.sqrt(ev[1] / ev[0]) < 1.35  # containers are round; a flat remote is not
        if round_footprint and h >= 0.025 and open_top:
            hollow = True
            wall = (points[:, 2] > zlo + 0.3 * h) & (points[:, 2] < zhi - 0.1 * h) & (rad > 0.5 * r) & (rad < r - 0.0015)
            inner = float(np.median(rad[wall])) if wall.sum() >= 10 else r - 0.006
            inner = min(max(inner, 0.5 * r), r - 0.002)
            resid = float(np.minimum(np.minimum(d_side, np.abs(rad - inner)), d_cap).mean())
            rim = float(np.median(rad[ring]))  # the rim: the container's top edge
    axes = np.stack([np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])], axis=1)
    return PrimitiveFit("cylinder", np.array([c[0], c[1], (zlo + zhi) / 2]), axes, np.array([2 * r, 2 * r, h]), resid,
                        hollow=hollow, inner_radius=inner, rim_radius=rim)


def fit_lying_cylinder(points: np.ndarray) -> PrimitiveFit:
    """Cylinder whose axis is the points' first principal axis, made horizontal."""
    centre = points.mean(axis=0)
    X = points - centre
    _, vecs = np.linalg.eigh(X.T @ X)
    w = vecs[:, 2].copy()
    w[2] = 0.0
    if np.linalg.norm(w) < 1e-9:
        w = np.array([1.0, 0.0, 0.0])
    w /= np.linalg.norm(w)
    if w[0] < 0:
        w = -w
    e1 = np.cross([0.0, 0.0, 1.0], w)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(w, e1)
    c2, r = _circle_fit(np.column_stack([X @ e1, X @ e2]))
    t = X @ w
    center = centre + c2[0] * e1 + c2[1] * e2 + w * (t.max() + t.min()) / 2
    Y = points - center
    rad = np.linalg.norm(np.column_stack([Y @ e1, Y @ e2]), axis=1)
    resid = float(np.abs(rad - r).mean())
    axes = np.stack([w, e1, e2], axis=1)
    return PrimitiveFit("lying_cylinder", center, axes, np.array([2 * r, 2 * r, t.max() - t.min()]), resid)


def fit_sphere(points: np.ndarray) -> PrimitiveFit:
    """Algebraic least-squares sphere."""
    A = np.column_stack([2 * points, np.ones(len(points))])
    b = (points ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:3]
    r = float(np.sqrt(max(sol[3] + c @ c, 0.0)))
    resid = float(np.abs(np.linalg.norm(points - c, axis=1) - r).mean())
    return PrimitiveFit("sphere", c, np.eye(3), np.full(3, 2 * r), resid)


def fit_primitives(points: np.ndarray) -> tuple[PrimitiveFit, ...]:
    """Box, upright cylinder, lying cylinder and sphere fits of (N >= 10, 3) points."""
    if len(points) < 10:
        raise ContractError(f"fit_primitives needs at least 10 points, got {len(points)}")
    return (fit_box(points), fit_upright_cylinder(points), fit_lying_cylinder(points), fit_sphere(points))


# ---------------------------------------------------------------------------------------- candidates

def inside_primitive(points: np.ndarray, fit: PrimitiveFit, tolerance: float) -> np.ndarray:
    """(N,) whether world points lie inside the primitive's solid by more than `tolerance` (m); a hollow
    upright cylinder's cavity (inside its inner wall, above its lowest fifth) counts as outside."""
    local = (points - fit.center) @ fit.axes
    half = fit.size / 2
    if fit.kind == "box":
        return np.all(np.abs(local) < half - tolerance, axis=1)
    if fit.kind == "sphere":
        return np.linalg.norm(points - fit.center, axis=1) < half[0] - tolerance
    if fit.kind == "lying_cylinder":
        rad = np.linalg.norm(local[:, 1:], axis=1)
        return (rad < half[0] - tolerance) & (np.abs(local[:, 0]) < half[2] - tolerance)
    # upright cylinder: axes are (z, x, y), so local[:, 0] is the height above the centre
    rad = np.linalg.norm(local[:, 1:], axis=1)
    inside = (rad < half[0] - tolerance) & (np.abs(local[:, 0]) < half[2] - tolerance)
    if fit.hollow:
        cavity = (rad < fit.inner_radius - tolerance) & (local[:, 0] > -half[2] + 0.2 * fit.size[2])
        inside &= ~cavity
    return inside
