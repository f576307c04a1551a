"""Shared helpers of the apparel, stationery, toys, decor, personal generators (split out of the former misc.py).

Generators of miscellaneous tabletop classes.

bag, cap, chessboard, comb, doll, eraser, eye_glasses, globe, hat, mirror,
notebook, pencil, plant, ruler.

Sizing: TO-Scene's mean (dx, dy) are means of axis-aligned boxes at random yaw,
so each generator sizes the footprint so that its *yaw-averaged* AABB width
(convex-hull perimeter / pi, see :mod:`scene_gen.assets.sizing`) equals the
dataset's mean horizontal size times a clipped size factor; heights are
matched directly.  Most generators build the object at realistic proportions
and then scale x and y together (:func:`_fit_xy`) to hit the target width
exactly.  Colours (``mesh.visual.vertex_colors``) are assigned after all
booleans by geometric rules.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from scene_gen.assets.shapes import clean
from scene_gen.assets.sizing import mean_yaw_width

# --------------------------------------------------------------------------
# helpers (general; kept here so shapes.py stays untouched)
# --------------------------------------------------------------------------

_ICO1 = trimesh.creation.icosphere(subdivisions=1)
_ICO2 = trimesh.creation.icosphere(subdivisions=2)
_SPH1 = np.asarray(_ICO1.vertices, dtype=np.float64)  # 42 unit points
_SPH2 = np.asarray(_ICO2.vertices, dtype=np.float64)  # 162 unit points


_BOX = trimesh.creation.box(bounds=[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
_BOX_V = np.asarray(_BOX.vertices, dtype=np.float64)  # corners in {0, 1}^3
_BOX_F = np.asarray(_BOX.faces, dtype=np.int64)


def _hexas(corners: np.ndarray) -> trimesh.Trimesh:
    """One mesh of several disjoint hexahedra; ``corners`` (n, 2, 2, 2, 3) is indexed [i, ix, iy, iz].

    Each hexahedron is the unit box mapped trilinearly onto its corners (they
    must form a convex, non-inverted cell), so the faces keep the box winding.
    """
    c = np.asarray(corners, dtype=np.float64)
    n = len(c)
    idx = _BOX_V.astype(np.int64)
    verts = c[:, idx[:, 0], idx[:, 1], idx[:, 2]]  # (n, 8, 3)
    faces = _BOX_F[None, :, :] + 8 * np.arange(n)[:, None, None]
    return trimesh.Trimesh(vertices=verts.reshape(-1, 3), faces=faces.reshape(-1, 3), process=False)


def _mean_h(mean_size) -> float:
    return 0.5 * (mean_size[0] + mean_size[1])


def _hull(points) -> trimesh.Trimesh:
    """Convex hull (watertight, outward-wound) of a point set.

    Uses qhull directly and orients each triangle away from the hull's
    centroid (much faster than ``trimesh.convex.convex_hull``); falls back to
    trimesh if qhull's triangulation leaves a degenerate triangle.
    """
    p = np.asarray(points, dtype=np.float64)
    h = ConvexHull(p)
    f = h.simplices.copy()
    tri = p[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    if area2.min() <= 1e-12 * max(float(np.ptp(p, axis=0).max()) ** 2, 1e-30):
        return trimesh.convex.convex_hull(p)
    c = p[h.vertices].mean(axis=0)
    flip = np.einsum("ij,ij->i", n, tri.mean(axis=1) - c) < 0
    f[flip] = f[flip][:, ::-1]
    used, inv = np.unique(f, return_inverse=True)
    return trimesh.Trimesh(vertices=p[used], faces=inv.reshape(-1, 3), process=False)


def _sphere_pts(center, radii, fine: bool = False) -> np.ndarray:
    base = _SPH2 if fine else _SPH1
    return base * np.asarray(radii, dtype=np.float64) + np.asarray(center, dtype=np.float64)


def _capsule(p0, p1, r0, r1=None) -> trimesh.Trimesh:
    """Convex hull of two spheres (a capsule or a tapered capsule)."""
    r1 = r0 if r1 is None else r1
    return _hull(np.vstack([_sphere_pts(p0, (r0, r0, r0)), _sphere_pts(p1, (r1, r1, r1))]))


def _ellipsoid(center, radii, rot: np.ndarray | None = None, fine: bool = False) -> trimesh.Trimesh:
    """Ellipsoid (icosphere scaled by ``radii``, then rotated by the 3x3 ``rot``, then moved)."""
    src = _ICO2 if fine else _ICO1
    v = np.asarray(src.vertices) * np.asarray(radii, dtype=np.float64)
    if rot is not None:
        v = v @ np.asarray(rot).T
    v = v + np.asarray(center, dtype=np.float64)
    return trimesh.Trimesh(vertices=v, faces=np.asarray(src.faces).copy(), process=False)


def _cyl(p0, p1, r: float, sections: int = 12) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=r, segment=np.array([p0, p1], dtype=np.float64), sections=sections)


def _rounded_box(lo, hi, r: float) -> trimesh.Trimesh:
    """Axis-aligned box with all edges rounded by ``r`` (hull of eight corner spheres)."""
    lo = np.asarray(lo, dtype=np.float64) + r
    hi = np.asarray(hi, dtype=np.float64) - r
    pts = [
        _sphere_pts((x, y, z), (r, r, r))
        for x in (lo[0], hi[0])
        for y in (lo[1], hi[1])
        for z in (lo[2], hi[2])
    ]
    return _hull(np.vstack(pts))


def _rounded_rect_prism(wx: float, wy: float, rc: float, z0: float, z1: float, n: int = 6) -> trimesh.Trimesh:
    """Centred rectangle (wx x wy) with corner radius rc, extruded from z0 to z1."""
    rc = max(min(rc, 0.49 * wx, 0.49 * wy), 1e-4)
    ang = np.linspace(0.0, 0.5 * np.pi, n)
    pts = []
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        cx, cy = sx * (0.5 * wx - rc), sy * (0.5 * wy - rc)
        for a in ang:
            for z in (z0, z1):
                pts.append((cx + sx * rc * math.cos(a), cy + sy * rc * math.sin(a), z))
    return _hull(pts)


def _tube(path, radius, nv: int = 8, closed: bool = False) -> trimesh.Trimesh:
    """Tube of circular section (radius scalar or per point) swept along a 3D polyline.

    Open tubes get flat end caps (fans).  Frames are parallel-transported, so
    closed tubes should be planar loops.  The path must not bend more sharply
    than the radius allows.
    """
    p = np.asarray(path, dtype=np.float64)
    n = len(p)
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,))
    if closed:
        t = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
    else:
        t = np.empty_like(p)
        t[1:-1] = p[2:] - p[:-2]
        t[0] = p[1] - p[0]
        t[-1] = p[-1] - p[-2]
    t /= np.linalg.norm(t, axis=1)[:, None]
    a = np.array([0.0, 0.0, 1.0]) if abs(t[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    nrm = np.empty_like(p)
    v = a - (a @ t[0]) * t[0]
    nrm[0] = v / np.linalg.norm(v)
    for i in range(1, n):
        v = nrm[i - 1] - (nrm[i - 1] @ t[i]) * t[i]
        nrm[i] = v / np.linalg.norm(v)
    bin_ = np.cross(t, nrm)
    ang = 2.0 * np.pi * np.arange(nv) / nv
    ring = p[:, None, :] + r[:, None, None] * (
        np.cos(ang)[None, :, None] * nrm[:, None, :] + np.sin(ang)[None, :, None] * bin_[:, None, :]
    )
    verts = ring.reshape(-1, 3)
    k = np.arange(nv)
    k1 = (k + 1) % nv
    faces = []
    segs = n if closed else n - 1
    for i in range(segs):
        i1 = (i + 1) % n
        a0, b0, c0, d0 = i * nv + k, i * nv + k1, i1 * nv + k, i1 * nv + k1
        faces.append(np.column_stack([a0, b0, c0]))
        faces.append(np.column_stack([b0, d0, c0]))
    if not closed:
        s = len(verts)
        e = s + 1
        verts = np.vstack([verts, p[0], p[-1]])
        faces.append(np.column_stack([np.full(nv, s), k1, k]))
        last = (n - 1) * nv
        faces.append(np.column_stack([np.full(nv, e), last + k, last + k1]))
    mesh = trimesh.Trimesh(vertices=verts, faces=np.vstack(faces), process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _superellipse(a: float, b: float, p: float, n: int, cx: float = 0.0, cz: float = 0.0) -> np.ndarray:
    """(n, 2) counter-clockwise superellipse |x/a|^p + |z/b|^p = 1 (p = 2: ellipse)."""
    t = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    c, s = np.cos(t), np.sin(t)
    x = a * np.sign(c) * np.abs(c) ** (2.0 / p)
    z = b * np.sign(s) * np.abs(s) ** (2.0 / p)
    return np.column_stack([cx + x, cz + z])


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    if len(parts) == 1:
        return parts[0]
    return _drop_slivers(_flip_degenerate(clean(trimesh.boolean.union(parts, engine="manifold", check_volume=False))))


def _flip_degenerate(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Remove zero-area triangles whose third vertex lies on their longest edge.

    Such a triangle (vi, vj, vk) is deleted and the neighbour across (vi, vj)
    is split at vk, which keeps the surface closed and consistently wound.
    Returns the input when it has nothing to fix or the repair fails.
    """
    if mesh.area_faces.min() > 1e-14:
        return mesh
    v = np.asarray(mesh.vertices)
    faces = [tuple(f) for f in np.asarray(mesh.faces)]
    for _ in range(64):
        tri = v[np.array(faces)]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        bad = np.flatnonzero(area <= 1e-14)
        if len(bad) == 0:
            break
        fi = int(bad[0])
        f = faces[fi]
        lens = [np.linalg.norm(v[f[(e + 1) % 3]] - v[f[e]]) for e in range(3)]
        e = int(np.argmax(lens))
        vi, vj, vk = f[e], f[(e + 1) % 3], f[(e + 2) % 3]
        gi = next((i for i, g in enumerate(faces) if i != fi and any(g[m] == vj and g[(m + 1) % 3] == vi for m in range(3))), None)
        if gi is None:
            return mesh
        g = faces[gi]
        m = next(m for m in range(3) if g[m] == vj)
        w = g[(m + 2) % 3]
        faces[gi] = (vj, vk, w)
        faces[fi] = (vk, vi, w)
    out = trimesh.Trimesh(vertices=v, faces=np.array(faces), process=False)
    out.remove_unreferenced_vertices()
    if out.is_watertight and out.is_winding_consistent and out.area_faces.min() > 1e-14:
        return out
    return mesh


def _drop_slivers(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Keep only the largest body when a boolean leaves tiny separate slivers (float32 round-off)."""
    if mesh.body_count <= 1:
        return mesh
    bodies = mesh.split(only_watertight=False)
    vols = np.array([abs(b.volume) for b in bodies])
    best = bodies[int(np.argmax(vols))]
    if vols.max() < 0.999 * vols.sum():  # a real part is detached: leave it to the tests to flag
        return mesh
    return best


def _difference(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return _flip_degenerate(clean(trimesh.boolean.difference(parts, engine="manifold", check_volume=False)))


def _fit_xy(mesh: trimesh.Trimesh, target: float) -> float:
    """Scale x and y together so the yaw-averaged AABB width equals ``target``; returns the scale."""
    s = target / mean_yaw_width(mesh)
    mesh.apply_transform(np.diag([s, s, 1.0, 1.0]))
    return s


def _rot(axis, angle: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(angle, axis)[:3, :3]


def _pick(rng: np.random.Generator, palette) -> np.ndarray:
    return np.asarray(palette[int(rng.integers(len(palette)))], dtype=np.uint8)


def _paint(mesh: trimesh.Trimesh, colors: np.ndarray) -> trimesh.Trimesh:
    c = np.asarray(colors, dtype=np.uint8)
    if c.shape[1] == 3:
        c = np.column_stack([c, np.full(len(c), 255, dtype=np.uint8)])
    mesh.visual.vertex_colors = c
    return mesh


def _fill(mesh: trimesh.Trimesh, rgb) -> np.ndarray:
    return np.tile(np.asarray(rgb, dtype=np.uint8)[:3], (len(mesh.vertices), 1))


FABRIC = [(150, 40, 40), (40, 60, 120), (30, 30, 30), (120, 90, 60), (200, 180, 150), (70, 110, 70), (160, 120, 160)]


def _dedupe(prof: np.ndarray) -> np.ndarray:
    keep = np.ones(len(prof), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(prof, axis=0), axis=1) > 1e-9
    return prof[keep]
