"""Shared helpers of the containers, food, cookware, cutlery, appliances generators (split out of the former kitchen.py).

Procedural generators: kitchen classes.

bottle, jar, cake, candle, coffee_machine, cutting_board, dishes, fruit, saucepan, spoon, fork,
knife, tea_pot, toaster, vase, vegetables, microwave.

Every generator builds its object in roughly real proportions and then calls :func:`_fit`,
which scales x and y together so that the *yaw-averaged* AABB width of the footprint
(convex-hull perimeter / pi, see :mod:`scene_gen.assets.sizing`) equals
``mean(dx, dy) * factor(rng)`` and scales z so that the height equals ``dz * factor(rng)``
(some classes with sub-types multiply these targets by per-sub-type ratios whose
probability-weighted mean is 1).  Per-part colours are set as vertex colours on the final mesh.
"""

from __future__ import annotations

import numpy as np
import trimesh

from scene_gen.assets.shapes import bezier, clean, factor, revolve, ring_faces

# --------------------------------------------------------------------------
# local helpers
# --------------------------------------------------------------------------


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.union(parts, engine="manifold", check_volume=False)


def _diff(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.difference(parts, engine="manifold", check_volume=False)


def _targets(rng: np.random.Generator, mean_size, w_ratio: float = 1.0, h_ratio: float = 1.0):
    """(yaw-averaged width, height) targets of one sample."""
    w = 0.5 * (mean_size[0] + mean_size[1]) * w_ratio * factor(rng)
    h = mean_size[2] * h_ratio * factor(rng)
    return w, h


_YAW = (np.arange(128) + 0.5) * np.pi / 128
_YAW_DIRS = np.stack([np.cos(_YAW), np.sin(_YAW)])


def _yaw_width(xy: np.ndarray) -> float:
    """Yaw-averaged AABB width (= hull perimeter / pi, Cauchy), by 128-direction quadrature."""
    proj = xy @ _YAW_DIRS
    return float(np.mean(proj.max(axis=0) - proj.min(axis=0)))


def _fit(mesh: trimesh.Trimesh, width: float, height: float) -> trimesh.Trimesh:
    """Scale xy (together) to yaw-averaged width ``width`` and z to ``height``; finalize."""
    mesh = clean(mesh)
    v = np.array(mesh.vertices, dtype=np.float64)
    w0 = _yaw_width(v[:, :2])
    h0 = float(np.ptp(v[:, 2]))
    v[:, :2] *= width / w0
    v[:, 2] *= height / h0
    lo, hi = v.min(axis=0), v.max(axis=0)
    v[:, :2] -= 0.5 * (lo[:2] + hi[:2])
    v[:, 2] -= lo[2]  # exactly zero at the lowest vertex
    return trimesh.Trimesh(vertices=v, faces=mesh.faces, process=False)


def _paint(mesh: trimesh.Trimesh, colors: np.ndarray) -> trimesh.Trimesh:
    cols = np.asarray(colors, dtype=np.uint8)
    if cols.ndim == 1:
        cols = np.tile(cols, (len(mesh.vertices), 1))
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=cols)
    return mesh


def _rgba(*c) -> np.ndarray:
    return np.array(list(c) + [255] * (4 - len(c)), dtype=np.uint8)


def _jitter(rng: np.random.Generator, base, amount: int = 18) -> np.ndarray:
    c = np.asarray(base, dtype=np.int64)[:3] + rng.integers(-amount, amount + 1, 3)
    return _rgba(*np.clip(c, 0, 255).tolist())


def _pick(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(mask[:, None], a[None, :], b[None, :]).astype(np.uint8)


def _oriented(verts: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices=verts, faces=faces, process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _revolve(profile, sections: int, mod=None) -> trimesh.Trimesh:
    """:func:`revolve` with an optional radial modulation ``r *= mod(theta, z)``."""
    mesh = revolve(np.asarray(profile, dtype=np.float64), sections)
    if mod is not None:
        v = mesh.vertices.copy()
        f = mod(np.arctan2(v[:, 1], v[:, 0]), v[:, 2])
        v[:, :2] *= np.asarray(f)[:, None]
        mesh = trimesh.Trimesh(vertices=v, faces=mesh.faces, process=False)
    return mesh


def _rrect(lx: float, ly: float, r: float, k: int = 4) -> np.ndarray:
    """Counter-clockwise rounded rectangle (4k points) centred at the origin."""
    r = min(r, 0.49 * min(lx, ly))
    cx, cy = 0.5 * lx - r, 0.5 * ly - r
    pts = []
    for sx, sy, a0 in ((1, 1, 0.0), (-1, 1, 0.5 * np.pi), (-1, -1, np.pi), (1, -1, 1.5 * np.pi)):
        ang = a0 + np.linspace(0.0, 0.5 * np.pi, k)
        pts.append(np.column_stack([sx * cx + r * np.cos(ang), sy * cy + r * np.sin(ang)]))
    return np.vstack(pts)


def _loft(rings: list[np.ndarray], zs) -> trimesh.Trimesh:
    """Closed solid through convex CCW rings (same point count) at heights ``zs``."""
    n = len(rings[0])
    ring = np.empty((len(rings), n, 3))
    for i, (r, z) in enumerate(zip(rings, zs, strict=True)):
        ring[i, :, :2] = r
        ring[i, :, 2] = z
    c0 = np.append(rings[0].mean(axis=0), zs[0])
    c1 = np.append(rings[-1].mean(axis=0), zs[-1])
    verts = np.vstack([c0, ring.reshape(-1, 3), c1])
    return _oriented(verts, ring_faces(len(rings), n))


def _rbox(lo, hi, r_plan: float, r_edge: float = 0.0, k: int = 4, q: int = 3) -> trimesh.Trimesh:
    """Box ``lo..hi`` with rounded vertical edges (``r_plan``) and bevelled top/bottom (``r_edge``)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    lx, ly, lz = hi - lo
    r_edge = min(r_edge, 0.45 * lz, 0.3 * min(lx, ly))
    r_plan = max(r_plan, 1.1 * r_edge, 1e-4)
    if r_edge <= 1e-5:
        levels = [(0.0, 0.0), (lz, 0.0)]
    else:
        ang = np.linspace(0.0, 0.5 * np.pi, q + 1)
        bot = [(r_edge * (1 - np.cos(a)), r_edge * (1 - np.sin(a))) for a in ang]
        top = [(lz - z, d) for z, d in bot[::-1]]
        levels = bot + top
    rings = [_rrect(lx - 2 * d, ly - 2 * d, r_plan - d, k) for _, d in levels]
    mesh = _loft(rings, [z for z, _ in levels])
    mesh.apply_translation([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]])
    return mesh


def _cyl(
    r: float, z0: float, z1: float, sections: int = 16, center=(0.0, 0.0), axis: str = "z"
) -> trimesh.Trimesh:
    """Closed cylinder of radius ``r`` from ``z0`` to ``z1`` along ``axis`` through ``center``."""
    m = revolve(np.array([(0.0, z0), (r, z0), (r, z1), (0.0, z1)]), sections)
    if axis == "x":
        m.apply_transform(trimesh.transformations.rotation_matrix(0.5 * np.pi, (0, 1, 0)))
        m.apply_translation((0.0, center[0], center[1]))
    elif axis == "y":
        m.apply_transform(trimesh.transformations.rotation_matrix(-0.5 * np.pi, (1, 0, 0)))
        m.apply_translation((center[0], 0.0, center[1]))
    else:
        m.apply_translation((center[0], center[1], 0.0))
    return m


def _sweep(
    path, a, b, n: int = 12, side=(0.0, 1.0, 0.0), tangent=None, p=2.0, ext=(0.0, 0.0)
) -> trimesh.Trimesh:
    """Closed tube along ``path`` (N, 3) of superelliptic section (exponent ``p``).

    Semi-axis ``a`` lies along ``side`` projected normal to the path tangent, ``b`` along
    tangent x side.  ``tangent`` fixes the section planes' normal (e.g. (1, 0, 0) for an
    object swept along x); the end caps are cones whose apexes lie ``ext`` beyond the ends.
    """
    P = np.asarray(path, dtype=np.float64)
    N = len(P)
    a = np.broadcast_to(np.asarray(a, dtype=np.float64), (N,))
    b = np.broadcast_to(np.asarray(b, dtype=np.float64), (N,))
    pe = np.broadcast_to(np.asarray(p, dtype=np.float64), (N,))
    if tangent is None:
        T = np.gradient(P, axis=0)
    else:
        T = np.tile(np.asarray(tangent, dtype=np.float64), (N, 1))
    T /= np.linalg.norm(T, axis=1)[:, None]
    S = np.asarray(side, dtype=np.float64)
    B = S[None, :] - (T @ S)[:, None] * T
    B /= np.linalg.norm(B, axis=1)[:, None]
    Nn = np.cross(T, B)
    phi = 2.0 * np.pi * (np.arange(n) + 0.5) / n
    c, s = np.cos(phi), np.sin(phi)
    ex = 2.0 / pe[:, None]
    ce = np.sign(c)[None, :] * np.abs(c)[None, :] ** ex
    se = np.sign(s)[None, :] * np.abs(s)[None, :] ** ex
    ring = (
        P[:, None, :]
        + (a[:, None] * ce)[:, :, None] * B[:, None, :]
        + (b[:, None] * se)[:, :, None] * Nn[:, None, :]
    )
    verts = np.vstack([P[0] - ext[0] * T[0], ring.reshape(-1, 3), P[-1] + ext[1] * T[-1]])
    return _oriented(verts, ring_faces(N, n))


def _bez_chain(start, segs, count: int = 8) -> np.ndarray:
    """Chain of cubic Beziers: ``segs`` is a list of (c1, c2, end) control triples."""
    pts = [np.asarray(start, dtype=np.float64)[None, :]]
    cur = np.asarray(start, dtype=np.float64)
    for c1, c2, end in segs:
        ctrl = np.array([cur, c1, c2, end], dtype=np.float64)
        pts.append(bezier(ctrl, count))
        cur = np.asarray(end, dtype=np.float64)
    return np.vstack(pts)


STEEL = _rgba(190, 192, 198)
