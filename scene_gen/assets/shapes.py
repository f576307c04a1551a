"""Shape-building helpers shared by the procedural generators (metres, z up).

All helpers are deterministic: randomness enters only through the `rng` arguments.
"""

from __future__ import annotations

import numpy as np
import trimesh

#: Standard deviation of the multiplicative size factor of each dimension.
SIZE_SD = 0.11
#: Clip range of the multiplicative size factor.
SIZE_CLIP_LO = 0.7
SIZE_CLIP_HI = 1.3

def factor(rng: np.random.Generator, sd: float = SIZE_SD) -> float:
    """Multiplicative size factor ~ N(1, sd) clipped to the size clip range."""
    return float(np.clip(1.0 + sd * rng.standard_normal(), SIZE_CLIP_LO, SIZE_CLIP_HI))


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def finalize(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Translate so that min z == 0 exactly and the bbox is centred at x = y = 0."""
    lo, hi = mesh.bounds
    mesh.apply_translation([-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), -lo[2]])
    return mesh


def revolve(profile: np.ndarray, sections: int) -> trimesh.Trimesh:
    """Revolve an ``(r, z)`` profile about the z axis into a closed solid.

    ``profile`` is an open polyline whose first and last points lie on the axis
    (``r == 0``) and whose other points have ``r > 0``; closing it along the
    axis must give a simple, counter-clockwise polygon in the (r, z) half-plane
    (outward along the bottom, up the outside, back inward along the top), so
    the result is outward-wound.  Axis points become single vertices (fans),
    so there are no degenerate faces.
    """
    prof = np.asarray(profile, dtype=np.float64)
    if prof[0, 0] != 0.0 or prof[-1, 0] != 0.0 or np.any(prof[1:-1, 0] <= 0.0):
        raise ValueError("profile must start and end on the axis with r > 0 in between")
    if np.any(np.linalg.norm(np.diff(prof, axis=0), axis=1) <= 0.0):
        raise ValueError("profile has repeated points")
    ring = prof[1:-1]
    m = len(ring)
    n = int(sections)
    theta = 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(theta), np.sin(theta)
    ring_verts = np.empty((m, n, 3))
    ring_verts[:, :, 0] = ring[:, :1] * c[None, :]
    ring_verts[:, :, 1] = ring[:, :1] * s[None, :]
    ring_verts[:, :, 2] = ring[:, 1:2]
    verts = np.vstack([[0.0, 0.0, prof[0, 1]], ring_verts.reshape(-1, 3), [0.0, 0.0, prof[-1, 1]]])

    return trimesh.Trimesh(vertices=verts, faces=ring_faces(m, n), process=False)


def ring_faces(m: int, n: int) -> np.ndarray:
    """Faces of the closed tube apex / `m` rings of `n` vertices / apex (vertex 0 and the last are the apexes),
    wound outward for rings that go counter-clockwise about +z from the first apex to the last."""
    k = np.arange(n)
    k1 = (k + 1) % n
    end = 1 + m * n
    faces = [np.column_stack([np.zeros(n, dtype=np.int64), 1 + k1, 1 + k])]  # fan from the first apex
    i = np.arange(m - 1)[:, None]
    a = 1 + i * n + k[None, :]
    b = 1 + i * n + k1[None, :]
    d = 1 + (i + 1) * n + k[None, :]
    e = 1 + (i + 1) * n + k1[None, :]
    faces.append(np.stack([a, b, d], axis=-1).reshape(-1, 3))  # two triangles per quad between rings
    faces.append(np.stack([b, e, d], axis=-1).reshape(-1, 3))
    faces.append(np.column_stack([1 + (m - 1) * n + k, 1 + (m - 1) * n + k1, np.full(n, end)]))  # fan to the last apex
    return np.vstack(faces)


def bezier(p: np.ndarray, count: int, include_start: bool = False) -> np.ndarray:
    """``count`` points of the cubic Bezier with control points ``p`` (4, 2)."""
    t = np.linspace(0.0, 1.0, count + 1)
    if not include_start:
        t = t[1:]
    t = t[:, None]
    return (
        (1 - t) ** 3 * p[0]
        + 3 * (1 - t) ** 2 * t * p[1]
        + 3 * (1 - t) * t**2 * p[2]
        + t**3 * p[3]
    )


def shell_profile(mid: np.ndarray, thickness: float, cap_points: int = 6) -> np.ndarray:
    """Thick-walled revolve profile from a mid-surface curve.

    ``mid`` is an ``(r, z)`` polyline starting on the axis with a horizontal
    first segment and running outward/upward to the rim.  The returned profile
    runs from the axis along the outer (lower) offset surface, around a
    semicircular rounded rim, and back to the axis along the inner (upper)
    offset surface: outer wall, rim, inner wall and base of one closed solid.
    """
    mid = np.asarray(mid, dtype=np.float64)
    seg = np.diff(mid, axis=0)
    seg /= np.linalg.norm(seg, axis=1)[:, None]
    # vertex tangents: average of adjacent segment directions
    tan = np.empty_like(mid)
    tan[0] = seg[0]
    tan[-1] = seg[-1]
    avg = seg[:-1] + seg[1:]
    tan[1:-1] = avg / np.linalg.norm(avg, axis=1)[:, None]
    # left normal (points into the cavity / upward)
    nrm = np.column_stack([-tan[:, 1], tan[:, 0]])
    # keep offset thickness constant across corners (miter correction, bounded)
    cos_half = np.ones(len(mid))
    cos_half[1:-1] = np.clip(np.einsum("ij,ij->i", seg[:-1], tan[1:-1]), 0.5, 1.0)
    h = 0.5 * thickness / cos_half
    outer = mid - nrm * h[:, None]
    inner = mid + nrm * h[:, None]
    outer[0, 0] = 0.0
    inner[0, 0] = 0.0
    ang = np.linspace(-0.5 * np.pi, 0.5 * np.pi, cap_points + 2)[1:-1]
    cap = mid[-1] + 0.5 * thickness * (np.cos(ang)[:, None] * tan[-1] + np.sin(ang)[:, None] * nrm[-1])
    return np.vstack([outer, cap, inner[::-1]])


def stadium_tube(
    center: tuple[float, float, float],
    radius: float,
    half_straight: float,
    tube: float,
    n_arc: int,
    nv: int,
) -> trimesh.Trimesh:
    """Closed tube of circular section swept along a stadium in the xz plane.

    The path is two vertical straights at ``x = cx +- radius`` of length
    ``2 * half_straight`` joined by semicircles of ``radius`` (a rounded
    "D"-loop like a mug handle).  ``tube`` must be below ``radius`` so the
    tube cannot self-intersect.
    """
    cx, cy, cz = center
    straight = half_straight > 1e-4
    # upper arc from the right straight to the left one; with straights both
    # arc end points are kept (the straights are the segments between arcs)
    phi = np.linspace(0.0, np.pi, n_arc + 1)
    if not straight:
        phi = phi[:-1]
    hs = half_straight if straight else 0.0
    # path samples (x, z) and outward in-plane unit normals, counter-clockwise
    up = np.column_stack([cx + radius * np.cos(phi), cz + hs + radius * np.sin(phi)])
    lo = np.column_stack([cx - radius * np.cos(phi), cz - hs - radius * np.sin(phi)])
    n_up = np.column_stack([np.cos(phi), np.sin(phi)])
    pts = np.vstack([up, lo])
    nrm = np.vstack([n_up, -n_up])
    nu = len(pts)
    v = 2.0 * np.pi * np.arange(nv) / nv
    cv, sv = np.cos(v), np.sin(v)
    verts = np.empty((nu, nv, 3))
    verts[:, :, 0] = pts[:, :1] + tube * cv[None, :] * nrm[:, :1]
    verts[:, :, 1] = cy + tube * sv[None, :] * np.ones((nu, 1))
    verts[:, :, 2] = pts[:, 1:2] + tube * cv[None, :] * nrm[:, 1:2]
    i = np.arange(nu)[:, None]
    j = np.arange(nv)[None, :]
    i1 = (i + 1) % nu
    j1 = (j + 1) % nv
    p00 = i * nv + j
    p10 = i1 * nv + j
    p01 = i * nv + j1
    p11 = i1 * nv + j1
    faces = np.vstack(
        [
            np.stack(np.broadcast_arrays(p00, p01, p10), axis=-1).reshape(-1, 3),
            np.stack(np.broadcast_arrays(p01, p11, p10), axis=-1).reshape(-1, 3),
        ]
    )
    mesh = trimesh.Trimesh(vertices=verts.reshape(-1, 3), faces=faces, process=False)
    if mesh.volume < 0:  # orientation is fixed by construction; keep it explicit
        mesh.invert()
    return mesh


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    """Axis-aligned box spanning ``lo`` .. ``hi``."""
    lo_a = np.asarray(lo, dtype=np.float64)
    hi_a = np.asarray(hi, dtype=np.float64)
    box = trimesh.creation.box(extents=hi_a - lo_a)
    box.apply_translation(0.5 * (lo_a + hi_a))
    return box


def clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Drop zero-area faces a boolean may leave, if that keeps it watertight.

    A collapsed (zero-area) triangle can be removed after merging its
    coincident vertices without opening the surface; the repaired mesh is only
    used when it is still watertight and consistently wound.
    """
    areas = mesh.area_faces
    if not np.any(areas <= 1e-14):
        return mesh
    fixed = mesh.copy()
    fixed.merge_vertices()
    fixed.update_faces(fixed.area_faces > 1e-14)
    fixed.remove_unreferenced_vertices()
    if fixed.is_watertight and fixed.is_winding_consistent:
        return fixed
    return mesh
