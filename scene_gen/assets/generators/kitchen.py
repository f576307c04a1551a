"""Procedural generators: kitchen classes.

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

import math

import numpy as np
import trimesh

from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, box, clean, factor, revolve, ring_faces, shell_profile, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width

# --------------------------------------------------------------------------
# local helpers
# --------------------------------------------------------------------------


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.union(parts, engine="manifold", check_volume=False)


def _diff(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.difference(parts, engine="manifold", check_volume=False)


def _drop_voids(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Fill enclosed voids (inward-facing shells) that a union of many blobs may leave."""
    if mesh.body_count == 1:
        return mesh
    shells = mesh.split(only_watertight=False)
    keep = [m for m in shells if m.volume > 0]
    return trimesh.util.concatenate(keep) if len(keep) > 1 else keep[0]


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


# --------------------------------------------------------------------------
# containers and revolved objects
# --------------------------------------------------------------------------


@register_generator("bottle")
def generate_bottle(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed bottle with a cap (one revolved profile).

    Parts: bottom punt, cylindrical or slightly tapered body with a rounded bottom edge, a
    Bezier shoulder, a neck with a lip bead and a screw cap (or cork).  Varies: diameter and
    height, punt depth, shoulder height (wine: long shoulder and neck; water: short neck),
    neck radius and length, cap size, body taper; coloured glass/plastic with a darker cap.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    kind = rng.choice(3, p=[0.4, 0.35, 0.25])  # wine/beer, water/soda, squat sauce bottle
    if kind == 0:
        rn = R * uniform(rng, 0.28, 0.38)
        zs = H * uniform(rng, 0.5, 0.65)
        zn = zs + H * uniform(rng, 0.12, 0.2)
    elif kind == 1:
        rn = R * uniform(rng, 0.33, 0.45)
        zs = H * uniform(rng, 0.62, 0.75)
        zn = zs + H * uniform(rng, 0.08, 0.13)
    else:
        rn = R * uniform(rng, 0.4, 0.55)
        zs = H * uniform(rng, 0.55, 0.7)
        zn = zs + H * uniform(rng, 0.1, 0.16)
    hc = H * uniform(rng, 0.04, 0.08)
    rc = rn * uniform(rng, 1.05, 1.2)
    zn = min(zn, H - hc - 0.06 * H)
    r_bot = R * uniform(rng, 0.95, 1.0)
    f = R * uniform(rng, 0.08, 0.18)
    punt = H * uniform(rng, 0.0, 0.05) if kind == 0 else H * uniform(rng, 0.0, 0.015)
    lip_z = H - hc - H * 0.012
    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    prof = [(0.0, punt), (r_bot - f, 0.0)]
    prof += [(r_bot - f + f * math.sin(t), f - f * math.cos(t)) for t in arc]
    prof += [(r_bot, f)]
    shoulder = bezier(
        np.array([(R, zs), (R, zs + 0.45 * (zn - zs)), (rn, zn - 0.5 * (zn - zs)), (rn, zn)]), 8
    )
    prof += [(R, zs)] + [tuple(p) for p in shoulder]
    prof += [
        (rn, lip_z - 0.01 * H),
        (rn * 1.12, lip_z - 0.006 * H),
        (rn * 1.12, lip_z),
        (rc, lip_z + 0.004 * H),
    ]
    cf = 0.15 * (rc if rc < hc else hc)
    prof += [(rc, H - cf), (rc - cf, H), (0.0, H)]
    mesh = _revolve(prof, 40)
    glass = [(40, 110, 50), (120, 70, 30), (200, 215, 225), (60, 120, 180)][int(rng.integers(4))]
    body = _jitter(rng, glass)
    cap = _jitter(rng, [(200, 180, 60), (30, 30, 30), (210, 40, 40), (240, 240, 240)][int(rng.integers(4))])
    z = mesh.vertices[:, 2]
    cols = _pick(z > lip_z + 1e-9, cap, body)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("jar")
def generate_jar(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open jar (no lid): revolved outer solid minus a revolved cavity.

    Parts: rounded base edge, straight or slightly bulging body, a shoulder narrowing to a
    wide mouth, screw-thread beads on the neck, wall 2.5-5 mm, base 4-9 mm.  Varies: diameter,
    height, body bulge, shoulder height and mouth radius (0.7-0.95 of the body), neck height,
    number of thread beads (0-2); glass / ceramic colour.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    wall = uniform(rng, 0.0025, 0.005)
    base = uniform(rng, 0.004, 0.009)
    rn = R * uniform(rng, 0.7, 0.95)
    zs = H * uniform(rng, 0.65, 0.82)
    zn = zs + (H - zs) * uniform(rng, 0.3, 0.55)
    bulge = R * uniform(rng, 0.0, 0.06)
    f = R * uniform(rng, 0.08, 0.16)
    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    rb = R - bulge
    outer = [(0.0, 0.0), (rb - f, 0.0)]
    outer += [(rb - f + f * math.sin(t), f - f * math.cos(t)) for t in arc]
    body = bezier(np.array([(rb, f), (R, f + 0.3 * (zs - f)), (R, zs - 0.3 * (zs - f)), (R, zs)]), 6)
    outer += [(rb, f)] + [tuple(p) for p in body]
    sh = bezier(np.array([(R, zs), (R, zs + 0.6 * (zn - zs)), (rn, zn - 0.4 * (zn - zs)), (rn, zn)]), 6)
    outer += [tuple(p) for p in sh]
    n_thr = int(rng.integers(0, 3))
    top = H
    th = min(0.0025, 0.3 * (H - zn) / max(n_thr, 1))
    z = zn + 0.25 * (H - zn)
    for _ in range(n_thr):
        outer += [(rn, z), (rn + 0.6 * th + 0.0008, z + 0.5 * th), (rn, z + th)]
        z += 1.8 * th
    outer += [(rn, top), (0.0, top)]
    ri = rn - wall
    fi = max(f - wall, 0.002)
    cav = [(0.0, base), (R - bulge - wall - fi, base)]
    cav += [(rb - wall - fi + fi * math.sin(t), base + fi - fi * math.cos(t)) for t in arc]
    cb = bezier(
        np.array(
            [
                (rb - wall, base + fi),
                (R - wall, base + fi + 0.3 * (zs - base - fi)),
                (R - wall, zs - 0.3 * (zs - base)),
                (R - wall, zs),
            ]
        ),
        6,
    )
    cav += [(rb - wall, base + fi)] + [tuple(p) for p in cb]
    cs = bezier(
        np.array([(R - wall, zs), (R - wall, zs + 0.6 * (zn - zs)), (ri, zn - 0.4 * (zn - zs)), (ri, zn)]), 6
    )
    cav += [tuple(p) for p in cs] + [(ri, H + 0.01), (0.0, H + 0.01)]
    mesh = _diff([_revolve(outer, 36), _revolve(cav, 36)])
    mesh = _fit(mesh, W, H)
    return _paint(mesh, _jitter(rng, [(170, 200, 190), (230, 225, 210), (120, 90, 60)][int(rng.integers(3))]))


@register_generator("vase")
def generate_vase(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open vase: a thick-walled revolved shell (offset mid-surface, rounded rim).

    The mid-surface is a flat base followed by a chain of Beziers through a belly, a waist /
    neck and a (possibly flared) mouth.  Varies: diameter, height, belly height and radius,
    neck radius (0.35-0.8 of the belly), mouth flare, wall thickness (3-6 mm), optional
    vertical fluting (radial modulation, 6-12 flutes); ceramic colour.
    """
    W, H = _targets(rng, mean_size)
    t = uniform(rng, 0.003, 0.006)
    R = 0.5 * W - 0.5 * t
    rb = R * uniform(rng, 0.45, 0.75)
    zb = H * uniform(rng, 0.25, 0.5)  # belly height
    rn = R * uniform(rng, 0.35, 0.8)
    zn = H * uniform(rng, 0.7, 0.85)
    rm = min(R * uniform(rng, 0.45, 1.0), R)  # mouth radius
    z0 = 0.5 * t
    mid = _bez_chain(
        (0.0, z0),
        [
            ((0.6 * rb, z0), (rb, z0), (rb, z0 + 1e-3)),
            ((R, z0 + 0.3 * zb), (R, zb - 0.2 * zb), (R, zb)),
            ((R, zb + 0.4 * (zn - zb)), (rn, zn - 0.4 * (zn - zb)), (rn, zn)),
            ((rn, zn + 0.4 * (H - zn)), (rm, H - 0.4 * (H - zn)), (rm, H - 0.5 * t)),
        ],
        count=5,
    )
    mid = mid[np.r_[True, np.linalg.norm(np.diff(mid, axis=0), axis=1) > 1e-6]]
    prof = shell_profile(mid, t)
    mod = None
    if rng.random() < 0.35:
        k = int(rng.integers(6, 13))
        amp = uniform(rng, 0.02, 0.05)
        mod = lambda th, z: 1.0 + amp * np.cos(k * th) * np.clip(z / H, 0.0, 1.0)  # noqa: E731
    mesh = _fit(_revolve(prof, 40, mod), W, H)
    return _paint(
        mesh,
        _jitter(
            rng, [(200, 60, 50), (40, 80, 160), (230, 230, 220), (90, 140, 100)][int(rng.integers(4))], 25
        ),
    )


@register_generator("candle")
def generate_candle(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A candle (one revolved profile): a pillar candle, or a taper candle in a candlestick.

    Pillar (p = 0.6): chamfered cylinder with a melted, dished top and a wick.  Candlestick
    (p = 0.4): a wide base disc, a Bezier stem, a drip cup and a thin taper candle with a
    pointed tip and a wick.  Varies: sub-type, overall width and height, dish depth, stem
    shape, cup size, candle radius; wax colour, black wick, metal holder.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    rw = max(0.0012, 0.012 * R)
    wick = H * uniform(rng, 0.03, 0.06)
    if rng.random() < 0.6:
        kind = "pillar"
        c = R * uniform(rng, 0.03, 0.08)
        hc = H - wick
        dip = min(uniform(rng, 0.005, 0.02), 0.2 * hc)
        prof = [
            (0.0, 0.0),
            (R - c, 0.0),
            (R, c),
            (R, hc - 0.6 * dip),
            (R * 0.96, hc),
            (R * 0.85, hc - 0.5 * dip),
            (R * 0.4, hc - dip),
            (rw, hc - dip),
            (rw, H),
            (0.0, H),
        ]
        wax_z = hc - dip + 1e-9
    else:
        kind = "taper"
        tb = H * uniform(rng, 0.02, 0.04)
        rs = R * uniform(rng, 0.12, 0.22)
        zc = H * uniform(rng, 0.2, 0.45)
        rc = R * uniform(rng, 0.35, 0.6)
        rcand = min(R * uniform(rng, 0.2, 0.3), 0.8 * rc)
        tip = H * uniform(rng, 0.03, 0.06)
        top = H - wick
        stem = bezier(np.array([(R, tb), (rs, tb + 0.1 * zc), (rs * 1.2, zc * 0.5), (rs, zc - 0.15 * zc)]), 6)
        cup = bezier(
            np.array([(rs, zc - 0.15 * zc), (rs * 1.5, zc - 0.03 * zc), (rc, zc - 0.05 * zc), (rc, zc)]), 4
        )
        prof = [(0.0, 0.0), (R, 0.0)] + [tuple(p) for p in stem] + [tuple(p) for p in cup]
        prof += [
            (rc, zc + 0.02 * H),
            (rcand, zc + 0.02 * H),
            (rcand, top - tip),
            (rcand * 0.5, top),
            (rw, top),
            (rw, H),
            (0.0, H),
        ]
        wax_z = zc + 0.02 * H + 1e-9
    mesh = _revolve(prof, 32)
    v = mesh.vertices
    r = np.linalg.norm(v[:, :2], axis=1)
    wax = _jitter(
        rng, [(245, 240, 225), (200, 30, 40), (240, 220, 150), (150, 190, 220)][int(rng.integers(4))], 10
    )
    cols = np.tile(wax, (len(v), 1))
    cols[(r <= rw * 1.0001) & (v[:, 2] > wax_z)] = _rgba(20, 20, 20)
    if kind == "taper":
        cols[v[:, 2] < wax_z] = _jitter(rng, (200, 170, 90))
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("cake")
def generate_cake(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A round cake: 1-3 stacked tiers, optionally on a cake board, with optional decorations.

    Parts: cake board (p = 0.5), tiers (rounded top edge; each upper tier 0.55-0.75 of the
    radius below), a ring of cream dollops on the top edge (p = 0.5), a cut-out slice wedge
    (p = 0.3).  Varies: radius, height, tier count and heights, board overhang, number of
    dollops, slice angle; sponge/frosting colours.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    n_tiers = int(rng.choice([1, 2, 3], p=[0.55, 0.33, 0.12]))
    board = rng.random() < 0.5
    tb = uniform(rng, 0.008, 0.016) if board else 0.0
    r0 = R * uniform(rng, 0.8, 0.92) if board else R
    shares = rng.uniform(0.8, 1.2, n_tiers) * (0.8 ** np.arange(n_tiers))
    heights = (H - tb) * shares / shares.sum()
    prof = [(0.0, 0.0)]
    if board:
        prof += [(R, 0.0), (R, tb)]
    z = tb
    r = r0
    tops = []
    for i, h in enumerate(heights):
        fil = min(0.15 * h, 0.1 * r)
        prof += [(r, z + (0.0 if not (board or i > 0) else 0.0))] if (board or i > 0) else [(r, 0.0)]
        prof += [(r, z + h - fil), (r - 0.3 * fil, z + h - 0.3 * fil), (r - fil, z + h)]
        tops.append((r, z + h))
        z += h
        if i + 1 < n_tiers:
            r *= uniform(rng, 0.55, 0.75)
            prof += [(r, z)]
    prof += [(0.0, z)]
    # drop consecutive duplicates
    pr = [prof[0]]
    for p in prof[1:]:
        if abs(p[0] - pr[-1][0]) > 1e-9 or abs(p[1] - pr[-1][1]) > 1e-9:
            pr.append(p)
    parts = [_revolve(pr, 48)]
    rt, zt = tops[-1]
    wedge = rng.random() < 0.3
    a0 = uniform(rng, 0.0, 2 * np.pi)
    span = uniform(rng, 0.5, 1.0)
    if rng.random() < 0.5:
        nd = int(rng.integers(8, 16))
        rd = min(uniform(rng, 0.05, 0.09) * rt, 0.5 * heights[-1])
        for j in range(nd):
            ang = (
                a0 + span + 0.2 + (2 * np.pi - span - 0.4) * j / max(nd - 1, 1)
                if wedge
                else a0 + 2 * np.pi * j / nd
            )
            s = trimesh.creation.icosphere(subdivisions=1, radius=rd)
            s.apply_translation((0.8 * rt * math.cos(ang), 0.8 * rt * math.sin(ang), zt + 0.2 * rd))
            parts.append(s)
    mesh = _drop_voids(_union(parts)) if len(parts) > 1 else parts[0]
    if wedge:
        L = 2 * R
        pts = np.array(
            [
                (0.0, 0.0),
                (L * math.cos(a0), L * math.sin(a0)),
                (L * math.cos(a0 + span), L * math.sin(a0 + span)),
            ]
        )
        cut = trimesh.Trimesh(
            vertices=np.vstack(
                [
                    np.column_stack([pts, np.full(3, tb + 0.002 if board else -0.01)]),
                    np.column_stack([pts, np.full(3, H + 0.05)]),
                ]
            ),
            faces=[[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]],
            process=False,
        )
        if cut.volume < 0:
            cut.invert()
        cut.apply_translation(
            (-0.02 * R * math.cos(a0 + 0.5 * span), -0.02 * R * math.sin(a0 + 0.5 * span), 0.0)
        )
        mesh = _diff([mesh, cut])
    v = mesh.vertices
    sponge = _jitter(rng, [(225, 190, 140), (110, 60, 40), (240, 220, 190)][int(rng.integers(3))])
    frost = _jitter(
        rng, [(250, 245, 240), (245, 180, 200), (90, 50, 30), (250, 230, 160)][int(rng.integers(4))]
    )
    cols = np.tile(frost, (len(v), 1))
    if board:
        cols[v[:, 2] < tb + 1e-6] = _rgba(225, 225, 230)
    if wedge:
        cols[
            (v[:, 2] > tb + 1e-6) & (np.linalg.norm(v[:, :2], axis=1) < 0.97 * rt) & (v[:, 2] < zt - 0.02 * H)
        ] = sponge
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


# --------------------------------------------------------------------------
# tableware
# --------------------------------------------------------------------------


def _plate_profile(R, h, t, fh, Rf, fw, Rw):
    """Solid plate profile: flat foot disc (z = 0) of radius Rf, well top at fh + t.

    (A recessed foot ring would seal a void when a plate stands on another.)"""
    del fw
    return [
        (0.0, 0.0),
        (Rf, 0.0),
        (Rf + 0.5 * fh, fh),
        (Rw + 0.6 * t, fh),
        (R, h - t),
        (R, h - 0.3 * t),
        (R - 0.5 * t, h),
        (Rw, fh + t),
        (0.0, fh + t),
    ]


@register_generator("dishes")
def generate_dishes(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Dishes as one solid: a stack of 2-5 plates (p = 0.6) or a plate with a bowl on it.

    Plates are revolved solids with a raised foot, a flat well and a sloped rim; each plate's
    foot sinks 0.8 mm into the well of the plate below (so the union is connected, with a
    visible gap between the rims).  The bowl is a revolved thick shell standing in the well.
    Varies: diameter, total height (stack count and spacing, or bowl size and depth), well
    and foot radii, thickness, rim height; one glaze colour per dish.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    t = uniform(rng, 0.003, 0.005)
    Rw = R * uniform(rng, 0.5, 0.7)
    Rf = Rw * uniform(rng, 0.65, 0.85)
    fw = uniform(rng, 0.003, 0.006)
    eps = 0.0008
    parts = []
    if rng.random() < 0.6:
        n = int(rng.integers(2, 6))
        hp = min(uniform(rng, 0.018, 0.03), 0.7 * H)
        s = (H - hp) / (n - 1)
        s = float(np.clip(s, t + 0.002, 0.03))
        fh = s - t + eps
        hp = max(hp, fh + 2.5 * t + 0.002)
        prof = _plate_profile(R, hp, t, fh, Rf, fw, Rw)
        for i in range(n):
            p = _revolve(prof, 36)
            p.apply_translation((0, 0, i * s))
            parts.append(p)
    else:
        hp = min(uniform(rng, 0.018, 0.028), 0.4 * H)
        fh = uniform(rng, 0.002, 0.005)
        parts.append(_revolve(_plate_profile(R, hp, t, fh, Rf, fw, Rw), 48))
        Rb = R * uniform(rng, 0.45, 0.62)
        tb = uniform(rng, 0.003, 0.005)
        hb = H - (fh + t - eps)
        rbb = min(Rb * uniform(rng, 0.3, 0.45), Rw * 0.9)
        Rm = Rb - 0.5 * tb
        z0 = 0.5 * tb
        ctrl = np.array(
            [
                (rbb, z0),
                (rbb + uniform(rng, 0.3, 0.7) * (Rm - rbb), z0),
                (Rm - uniform(rng, 0.0, 0.15) * (Rm - rbb), z0 + uniform(rng, 0.35, 0.7) * (hb - z0)),
                (Rm, hb - 0.5 * tb),
            ]
        )
        mid = np.vstack([[(0.0, z0)], bezier(ctrl, 12, include_start=True)])
        bowl = _revolve(shell_profile(mid, tb), 48)
        bowl.apply_translation((0, 0, fh + t - eps))
        parts.append(bowl)
    mesh = _union(parts)
    mesh = _fit(mesh, W, H)
    return _paint(
        mesh,
        _jitter(
            rng, [(245, 245, 240), (230, 225, 200), (70, 110, 160), (180, 80, 60)][int(rng.integers(4))], 12
        ),
    )


@register_generator("saucepan")
def generate_saucepan(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open saucepan with one long handle (outer revolve + handle, minus the cavity).

    Parts: pot body with a rounded bottom edge and slightly flared rim, wall 2-4 mm, base
    4-7 mm; a long handle (tapered, flattened superelliptic tube) rising at 8-22 degrees along
    +x, with an optional hanging hole; an optional small helper grip opposite (p = 0.25).
    Varies: diameter, height (height / diameter 0.45-0.8), flare, handle length (0.55-0.85 of
    the diameter), width, thickness and angle; steel body, dark or steel handle.
    """
    W, H = _targets(rng, mean_size)
    D = W / uniform(rng, 1.25, 1.4)  # nominal, fixed by _fit
    R = 0.5 * D
    Hn = H
    wall = uniform(rng, 0.002, 0.004)
    base = uniform(rng, 0.004, 0.007)
    fl = uniform(rng, 0.0, 0.006)
    lip = Hn * 0.08
    f = R * uniform(rng, 0.06, 0.15)
    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    outer = [(0.0, 0.0), (R - f, 0.0)] + [(R - f + f * math.sin(a), f - f * math.cos(a)) for a in arc]
    outer += [(R, f), (R, Hn - lip), (R + fl, Hn), (0.0, Hn)]
    fi = max(f - wall, 0.002)
    ri = R - wall
    cav = [(0.0, base), (ri - fi, base)] + [
        (ri - fi + fi * math.sin(a), base + fi - fi * math.cos(a)) for a in arc
    ]
    cav += [(ri, base + fi), (ri, Hn - lip), (ri + fl * (1 + 0.01 / lip), Hn + 0.01), (0.0, Hn + 0.01)]
    Lh = D * uniform(rng, 0.55, 0.85)
    ang = math.radians(uniform(rng, 8.0, 22.0))
    hw = uniform(rng, 0.009, 0.014)
    ht = uniform(rng, 0.005, 0.009)
    zh = Hn - lip - 1.2 * ht
    s = np.linspace(0.0, 1.0, 14)
    x = R * 0.6 + (Lh + 0.4 * R) * s
    dz = np.maximum(x - R, 0.0) * math.tan(ang)
    path = np.column_stack([x, np.zeros_like(x), zh + dz])
    a = hw * (0.7 + 0.45 * s)
    b = ht * (0.9 + 0.2 * s)
    handle = _sweep(path, a, b, n=12, side=(0, 1, 0), p=3.0, ext=(0.0, 0.6 * hw))
    parts = [_revolve(outer, 40), handle]
    if rng.random() < 0.25:
        grip = _sweep(
            np.array([(-R * 0.9, 0, zh), (-R - 0.02, 0, zh + 0.002), (-R - 0.035, 0, zh + 0.004)]),
            hw * 1.5,
            ht * 0.8,
            n=10,
            p=3.0,
            ext=(0, 0.01),
        )
        parts.append(grip)
    cutters = [_revolve(cav, 40)]
    if rng.random() < 0.6:
        xh = x[-1] - 0.8 * hw
        cutters.append(_cyl(0.45 * hw, zh - 0.05, zh + Lh + 0.05, 12, center=(xh, 0.0)))
    mesh = _diff([_union(parts)] + cutters)
    v = mesh.vertices
    cols = np.tile(_jitter(rng, STEEL, 8), (len(v), 1))
    if rng.random() < 0.6:
        cols[np.abs(v[:, 0]) > R + fl + 0.01] = _jitter(rng, (35, 35, 35), 10)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("tea_pot")
def generate_tea_pot(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A teapot: revolved body with foot, lid and knob, plus a spout and a handle.

    Parts: body (foot ring, Bezier belly, shoulder), lid dome with a rounded knob (all one
    revolved profile), a tapered spout tube curving up from the +x side, and a C-shaped
    handle tube on the -x side.  Varies: width, height, belly height and squatness, lid
    radius, knob size, spout length / angle / radius, handle span and thickness; glaze colour.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W / uniform(rng, 1.5, 1.75)  # body radius, nominal (fixed by _fit)
    Hb = H * uniform(rng, 0.62, 0.75)  # top of body (lid seat)
    Rf = R * uniform(rng, 0.5, 0.7)
    fh = Hb * uniform(rng, 0.02, 0.05)
    zm = Hb * uniform(rng, 0.35, 0.5)
    Rl = R * uniform(rng, 0.45, 0.65)
    Hl = Hb + (H - Hb) * uniform(rng, 0.45, 0.65)
    rk = Rl * uniform(rng, 0.12, 0.2)
    Hk = H - Hl
    body = _bez_chain(
        (Rf, fh),
        [
            ((R * 0.95, fh), (R, zm - 0.4 * zm), (R, zm)),
            ((R, zm + 0.5 * (Hb - zm)), (Rl * 1.2, Hb), (Rl, Hb)),
        ],
        count=6,
    )
    lid = bezier(np.array([(Rl * 0.97, Hb + 0.01 * H), (Rl * 0.9, Hl), (rk * 2, Hl), (rk, Hl)]), 5)
    knob = bezier(np.array([(rk, Hl + 0.3 * Hk), (rk * 2.3, Hl + 0.5 * Hk), (rk * 2.0, H), (0.001, H)]), 5)
    prof = [(0.0, 0.0), (Rf * 0.97, 0.0)] + [tuple(p) for p in body] + [(Rl * 0.97, Hb)]
    prof += [tuple(p) for p in lid] + [tuple(p) for p in knob[:-1]] + [(0.0, H)]
    main = _revolve(prof, 36)
    # radius of the body at height z (for attaching spout / handle inside the body)
    bz = body[:, 1]
    br = body[:, 0]

    def rad(z):
        return float(np.interp(z, bz, br))

    # spout
    zs0 = Hb * uniform(rng, 0.25, 0.4)
    Ls = R * uniform(rng, 0.4, 0.6)
    zs1 = Hb * uniform(rng, 0.9, 1.05)
    c = np.array(
        [(rad(zs0) * 0.5, zs0), (R + 0.3 * Ls, zs0), (R + 0.6 * Ls, zs1 - 0.4 * (zs1 - zs0)), (R + Ls, zs1)]
    )
    sp = bezier(c, 10, include_start=True)
    r0 = R * uniform(rng, 0.22, 0.3)
    r1 = R * uniform(rng, 0.07, 0.11)
    rs = r0 + (r1 - r0) * np.linspace(0, 1, len(sp)) ** 0.7
    spout = _sweep(np.column_stack([sp[:, 0], np.zeros(len(sp)), sp[:, 1]]), rs, rs, n=12, side=(0, 1, 0))
    # handle
    za = Hb * uniform(rng, 0.75, 0.9)
    zb = Hb * uniform(rng, 0.2, 0.35)
    Lh = R * uniform(rng, 0.22, 0.32)
    ht = R * uniform(rng, 0.07, 0.1)
    hc = np.array(
        [(-rad(za) * 0.8, za), (-R - 1.3 * Lh, za + 0.15 * Hb), (-R - 1.2 * Lh, zb), (-rad(zb) * 0.8, zb)]
    )
    hp = bezier(hc, 14, include_start=True)
    handle = _sweep(
        np.column_stack([hp[:, 0], np.zeros(len(hp)), hp[:, 1]]), ht * 1.2, ht, n=10, side=(0, 1, 0), p=2.5
    )
    mesh = _union([main, spout, handle])
    mesh = _fit(mesh, W, H)
    return _paint(
        mesh,
        _jitter(
            rng,
            [(240, 240, 235), (60, 90, 140), (150, 60, 40), (40, 40, 40), (120, 160, 120)][
                int(rng.integers(5))
            ],
            15,
        ),
    )


# --------------------------------------------------------------------------
# cutlery
# --------------------------------------------------------------------------


@register_generator("knife")
def generate_knife(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A knife lying flat (long axis x, blade towards +x, flat bottom on the table).

    One swept solid of superelliptic sections along x: a rounded handle (bulged,
    2.5-4 x thicker than the blade), a short bolster transition and a thin blade whose
    spine and edge curves meet at the tip (table knife: rounded tip; kitchen knife: pointed,
    straight spine).  Varies: length (via the yaw-averaged width), blade share, widths,
    thicknesses, tip style; dark / wooden / steel handle, steel blade.
    """
    W, H = _targets(rng, mean_size)
    kitchen = rng.random() < 0.45
    L = W * math.pi / 2.0 / 1.12  # real length (refined by _fit)
    Lb = L * uniform(rng, 0.55, 0.62)
    Lh = L - Lb - 0.03
    wb = L * (uniform(rng, 0.13, 0.2) if kitchen else uniform(rng, 0.08, 0.11))
    hw = L * uniform(rng, 0.04, 0.055)  # handle half width
    bt = H * uniform(rng, 0.1, 0.18)  # blade thickness (real units, fixed by _fit)
    ht = H  # handle thickness = height
    xh = np.linspace(0.0, Lh, 8)
    u = xh / Lh
    ah = hw * (0.85 + 0.25 * np.sin(np.pi * u) ** 0.8)
    # blade
    sb = np.linspace(0.0, 1.0, 16)
    s1 = uniform(rng, 0.6, 0.8) if not kitchen else 0.95
    s2 = uniform(rng, 0.55, 0.8) if not kitchen else uniform(rng, 0.35, 0.6)
    y_tip = 0.5 * wb * (uniform(rng, 0.2, 0.6) if not kitchen else uniform(rng, 0.75, 0.9))
    hs = np.clip((sb - s1) / (1 - s1), 0, 1) ** 2
    gs = np.clip((sb - s2) / (1 - s2), 0, 1) ** (1.6 if kitchen else 2.0)
    ys = 0.5 * wb - (0.5 * wb - y_tip) * hs
    ye = -0.5 * wb + (0.5 * wb + y_tip) * gs
    ab = np.maximum(0.5 * (ys - ye), 0.004 * wb)
    cyb = 0.5 * (ys + ye)
    tb = 0.5 * bt * (1.0 - 0.6 * sb)
    xb = L - Lb + Lb * sb
    # bolster: handle end -> blade start
    xt = np.array([Lh + 0.012, Lh + 0.022])
    x = np.concatenate([xh, xt, xb])
    a = np.concatenate([ah, [0.85 * hw, 0.7 * hw], ab])
    cy = np.concatenate([np.full(8, cyb[0] * 0.3), [0.3 * cyb[0], 0.6 * cyb[0]], cyb])
    bz = np.concatenate([np.full(8, 0.5 * ht), [0.42 * ht, 0.3 * ht], tb])
    pe = np.concatenate([np.full(8, 3.0), [3.0, 3.0], np.full(16, 2.2)])
    path = np.column_stack([x, cy, bz])  # flat bottom: centre height = half thickness
    mesh = _sweep(path, a, bz, n=16, tangent=(1, 0, 0), side=(0, 1, 0), p=pe, ext=(0.6 * hw, 0.0))
    handle_col = [(30, 30, 30), (120, 75, 40), (190, 192, 198), (20, 40, 90)][int(rng.integers(4))]
    cols = _pick(mesh.vertices[:, 0] < Lh + 0.005, _jitter(rng, handle_col, 10), _jitter(rng, STEEL, 6))
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("fork")
def generate_fork(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A fork lying face up (long axis x, tines towards +x).

    A swept flat band of rounded sections along x with a bent profile (resting on the
    handle end and tine tips, raised at the neck), widening into a head in which 2-3 tine
    slots are cut (3 or 4 tines).  Varies: length, head length, tine count and length, slot
    width, handle / head widths, thickness, neck lift; steel, sometimes a coloured handle.
    """
    W, H = _targets(rng, mean_size)
    L = W * math.pi / 2.0 / 1.13
    Lhd = L * uniform(rng, 0.24, 0.3)
    Lt = Lhd * uniform(rng, 0.5, 0.65)
    xn = L - Lhd
    hwh = L * uniform(rng, 0.055, 0.07)  # head half width
    hwe = L * uniform(rng, 0.035, 0.05)  # handle end half width
    hwn = L * uniform(rng, 0.018, 0.025)  # neck half width
    t = H * uniform(rng, 0.16, 0.25)
    lift = H - t
    x = np.concatenate([np.linspace(0.0, xn, 14), np.linspace(xn, L, 12)[1:]])
    a = np.where(
        x <= xn,
        hwe + (hwn - hwe) * (x / xn) ** 2.2,
        hwn + (hwh - hwn) * np.clip((x - xn) / (0.45 * Lhd), 0, 1) ** 0.6,
    )
    gamma = math.log(0.5) / math.log(xn / L)
    bump = np.sin(np.pi * (x / L) ** gamma) ** 1.3
    z = 0.5 * t + lift * bump
    tz = 0.5 * t * np.where(x <= xn, 1.2, 1.0)
    mesh = _sweep(
        np.column_stack([x, np.zeros_like(x), z]),
        a,
        tz,
        n=14,
        tangent=(1, 0, 0),
        side=(0, 1, 0),
        p=3.0,
        ext=(0.5 * hwe, 0.0),
    )
    n_t = 4 if rng.random() < 0.7 else 3
    ws = hwh * uniform(rng, 0.12, 0.2)
    tw = (2 * hwh - (n_t - 1) * ws) / n_t
    cut = []
    for j in range(n_t - 1):
        yc = -hwh + (j + 1) * tw + (j + 0.5) * ws
        cut.append(box((L - Lt, yc - 0.5 * ws, -1.0), (L + 0.05, yc + 0.5 * ws, 1.0)))
        cut.append(_cyl(0.5 * ws, -1.0, 1.0, 8, center=(L - Lt, yc)))
    mesh = _diff([mesh] + cut)
    cols = np.tile(_jitter(rng, STEEL, 6), (len(mesh.vertices), 1))
    if rng.random() < 0.3:
        cols[mesh.vertices[:, 0] < 0.6 * xn] = _jitter(
            rng, [(30, 30, 30), (120, 75, 40)][int(rng.integers(2))]
        )
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("spoon")
def generate_spoon(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A spoon lying on its back: an elliptic dished bowl plus a swept handle (union).

    The bowl is a revolved thick shell scaled to an ellipse; the handle starts flush with the
    bowl rim, narrows at the neck and widens to a rounded end that rests on the table.
    Varies: length, bowl length share (0.3-0.38), bowl width / length, depth, thickness,
    handle widths; steel or (p = 0.2) wooden.
    """
    W, H = _targets(rng, mean_size)
    L = W * math.pi / 2.0 / 1.22
    Lb = L * uniform(rng, 0.3, 0.38)
    wb = L * uniform(rng, 0.2, 0.25)
    d = H  # bowl height incl. thickness (real units, z fixed by _fit)
    t = min(uniform(rng, 0.0015, 0.0025), 0.25 * d)
    Rr = 0.5 * wb
    z0 = 0.5 * t
    rb = 0.15 * Rr
    ctrl = np.array([(rb, z0), (rb + 0.5 * (Rr - rb), z0), (Rr, z0 + 0.3 * (d - t - z0)), (Rr, d - 0.5 * t)])
    mid = np.vstack([[(0.0, z0)], bezier(ctrl, 10, include_start=True)])
    bowl = _revolve(shell_profile(mid, t, cap_points=4), 32)
    bowl.apply_transform(np.diag([0.5 * Lb / Rr, 1.0, 1.0, 1.0]))
    x0 = 0.5 * Lb - 0.01
    s = np.linspace(0.0, 1.0, 14)
    x = x0 + (L - x0) * s
    hwn = L * uniform(rng, 0.015, 0.022)
    hwe = L * uniform(rng, 0.035, 0.05)
    a = hwn + (hwe - hwn) * np.clip((s - 0.1) / 0.9, 0, 1) ** 1.5
    a[0] = hwn * 1.6
    tz = np.full_like(s, 0.5 * t * 1.3)
    zc = (d - 0.65 * t) * (1 - s) ** 1.6 + tz * (1 - (1 - s) ** 1.6)
    handle = _sweep(
        np.column_stack([x, np.zeros_like(x), zc]),
        a,
        tz,
        n=12,
        tangent=(1, 0, 0),
        side=(0, 1, 0),
        p=3.0,
        ext=(0.0, 0.7 * hwe),
    )
    mesh = _union([bowl, handle])
    col = _jitter(rng, (170, 120, 70), 15) if rng.random() < 0.2 else _jitter(rng, STEEL, 6)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, col)


# --------------------------------------------------------------------------
# boards and appliances
# --------------------------------------------------------------------------


@register_generator("cutting_board")
def generate_cutting_board(
    rng: np.random.Generator, mean_size: tuple[float, float, float]
) -> trimesh.Trimesh:
    """A cutting board: rounded-rectangle slab with bevelled edges (long axis x).

    Options: a handle (none / through hole near one end / paddle tab with a hole), a juice
    groove on top (p = 0.35), four feet (p = 0.25; thinner slab).  Varies: aspect ratio
    (1.2-1.5), corner radius, edge bevel, thickness (butcher blocks are thick), handle
    type and size; wood or plastic colour.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 1.2, 1.5)
    lx, ly = rectangle_sides_for_mean_width(W, aspect)
    feet = rng.random() < 0.25
    zf = H * uniform(rng, 0.15, 0.3) if feet else 0.0
    th = H - zf
    parts = [
        _rbox(
            (-0.5 * lx, -0.5 * ly, zf),
            (0.5 * lx, 0.5 * ly, zf + th),
            ly * uniform(rng, 0.03, 0.15),
            th * uniform(rng, 0.1, 0.3),
            k=5,
            q=2,
        )
    ]
    cutters = []
    handle = int(rng.choice(3, p=[0.4, 0.3, 0.3]))
    if handle == 2:
        tl, tw = ly * uniform(rng, 0.12, 0.2), ly * uniform(rng, 0.25, 0.4)
        parts.append(
            _rbox(
                (0.5 * lx - 0.05, -0.5 * tw, zf),
                (0.5 * lx + tl, 0.5 * tw, zf + th),
                0.45 * tw,
                th * 0.2,
                k=5,
                q=2,
            )
        )
        cutters.append(_cyl(0.22 * tw, -1.0, 2.0, 16, center=(0.5 * lx + 0.55 * tl, 0.0)))
    elif handle == 1:
        hl, hr = ly * uniform(rng, 0.15, 0.3), ly * uniform(rng, 0.03, 0.05)
        xc = 0.5 * lx - ly * uniform(rng, 0.08, 0.12)
        cutters.append(
            _rbox((xc - hr, -0.5 * hl - hr, -1.0), (xc + hr, 0.5 * hl + hr, 2.0), 0.99 * hr, 0.0, k=5)
        )
    if rng.random() < 0.35:
        m = ly * uniform(rng, 0.05, 0.08)
        gw = ly * 0.025
        gd = 0.25 * th
        out = _rbox(
            (-0.5 * lx + m, -0.5 * ly + m, zf + th - gd),
            (0.5 * lx - m, 0.5 * ly - m, zf + th + 1.0),
            0.1 * ly,
            0.0,
        )
        inn = _rbox(
            (-0.5 * lx + m + gw, -0.5 * ly + m + gw, zf + th - gd - 0.1),
            (0.5 * lx - m - gw, 0.5 * ly - m - gw, zf + th + 1.1),
            0.1 * ly - gw,
            0.0,
        )
        cutters.append(_diff([out, inn]))
    if feet:
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_cyl(0.05 * ly, 0.0, zf + 0.1 * th, 12, center=(sx * 0.38 * lx, sy * 0.35 * ly)))
    mesh = _union(parts) if len(parts) > 1 else parts[0]
    if cutters:
        mesh = _diff([mesh] + cutters)
    v = mesh.vertices
    wood = _jitter(
        rng, [(190, 140, 90), (150, 100, 60), (230, 230, 225), (90, 160, 90)][int(rng.integers(4))], 15
    )
    cols = np.tile(wood, (len(v), 1))
    if feet:
        cols[v[:, 2] < zf - 1e-9] = _rgba(40, 40, 40)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("toaster")
def generate_toaster(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A pop-up toaster: rounded box body with bread slots on top, a lever and a knob.

    Parts: body (long axis x, rounded vertical edges and top bevel), 1, 2 or 2x2 slots cut
    55-80 % of the height deep, a vertical lever track with a protruding lever on the +x end,
    a browning knob (and sometimes a button) below it, optional feet.  Varies: footprint
    aspect (1.3-1.6), height, corner radii, slot layout / width / length / depth, lever
    height, knob size; chrome / colour body, black lever and knob.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 1.3, 1.6)
    lx, ly = rectangle_sides_for_mean_width(W, aspect)
    hz = H
    feet = rng.random() < 0.3
    zf = 0.03 * hz if feet else 0.0
    body = _rbox(
        (-0.5 * lx, -0.5 * ly, zf),
        (0.5 * lx, 0.5 * ly, zf + hz - zf),
        ly * uniform(rng, 0.1, 0.3),
        ly * uniform(rng, 0.03, 0.08),
        k=5,
        q=3,
    )
    top = hz
    layout = int(rng.choice(3, p=[0.15, 0.65, 0.2]))
    sw = ly * uniform(rng, 0.11, 0.15)
    depth = hz * uniform(rng, 0.55, 0.8)
    cutters = []
    if layout == 0:
        slots = [(0.0, 0.0, lx * uniform(rng, 0.65, 0.8))]
    elif layout == 1:
        g = ly * uniform(rng, 0.12, 0.2)
        sl = lx * uniform(rng, 0.6, 0.78)
        slots = [(0.0, -0.5 * (g + sw), sl), (0.0, 0.5 * (g + sw), sl)]
    else:
        g = ly * uniform(rng, 0.1, 0.16)
        sl = lx * uniform(rng, 0.33, 0.4)
        gx = 0.5 * sl + lx * 0.04
        slots = [(sx * gx, sy * 0.5 * (g + sw), sl) for sx in (-1, 1) for sy in (-1, 1)]
    for xc, yc, sl in slots:
        cutters.append(
            _rbox(
                (xc - 0.5 * sl, yc - 0.5 * sw, top - depth),
                (xc + 0.5 * sl, yc + 0.5 * sw, top + 0.1),
                0.3 * sw,
            )
        )
    # lever track on the +x end face
    zl = hz * uniform(rng, 0.55, 0.75)
    tw = ly * 0.05
    cutters.append(box((0.5 * lx - 0.02, -0.5 * tw, hz * 0.2), (0.5 * lx + 0.1, 0.5 * tw, hz * 0.85)))
    mesh = _diff([body] + cutters)
    lw = ly * uniform(rng, 0.15, 0.25)
    lt = hz * uniform(rng, 0.05, 0.08)
    lp = lx * uniform(rng, 0.05, 0.09)
    parts = [
        mesh,
        _rbox(
            (0.5 * lx - 0.04, -0.5 * lw, zl - 0.5 * lt),
            (0.5 * lx + lp, 0.5 * lw, zl + 0.5 * lt),
            0.3 * lt,
            0.0,
        ),
    ]
    kr = ly * uniform(rng, 0.06, 0.1)
    kz = hz * 0.2 + kr + 0.01 if rng.random() < 0.5 else None
    if kz is not None:
        knob = _cyl(kr, 0.0, lx * uniform(rng, 0.03, 0.05), 16, center=(0.0, kz), axis="x")
        knob.apply_translation((0.5 * lx - 0.005, 0.3 * ly, 0.0))
        parts.append(knob)
    if feet:
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_cyl(0.05 * ly, 0.0, zf + 0.02, 10, center=(sx * 0.4 * lx, sy * 0.35 * ly)))
    mesh = _union(parts)
    v = mesh.vertices
    body_c = _jitter(
        rng,
        [(200, 200, 205), (180, 30, 30), (240, 240, 235), (40, 40, 45), (150, 200, 210)][
            int(rng.integers(5))
        ],
        10,
    )
    cols = np.tile(body_c, (len(v), 1))
    cols[v[:, 0] > 0.5 * lx + 1e-6] = _rgba(25, 25, 25)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("microwave")
def generate_microwave(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A microwave oven: box body, door panel with a recessed window, handle, control panel.

    Front faces -y.  Parts: body (rounded vertical edges), a door panel proud of the front
    over the left 68-78 % with a recessed window, a vertical bar handle (p = 0.6, else a pull
    recess), a recessed control panel with 1-2 knobs or a button grid, feet.  Varies:
    width / depth aspect (1.15-1.45), height, corner radius, door share, window margins,
    handle size, control type; white / black / steel colours.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 1.15, 1.45)
    lx, ly = rectangle_sides_for_mean_width(W, aspect)
    hz = H
    zf = 0.02 * hz
    body = _rbox(
        (-0.5 * lx, -0.5 * ly, zf),
        (0.5 * lx, 0.5 * ly, hz),
        ly * uniform(rng, 0.01, 0.05),
        ly * 0.01,
        k=4,
        q=2,
    )
    share = uniform(rng, 0.68, 0.78)
    m = 0.03 * lx
    xd = -0.5 * lx + share * lx  # door's right edge
    zd0, zd1 = zf + 0.05 * hz, hz - 0.05 * hz
    dp = uniform(rng, 0.008, 0.015)
    y0 = -0.5 * ly
    door = _rbox((-0.5 * lx + m, y0 - dp, zd0), (xd, y0 + 0.01, zd1), 0.01, 0.0)
    parts = [body, door]
    cutters = []
    wm = uniform(rng, 0.08, 0.15) * (xd + 0.5 * lx)
    hb = 0.012
    cutters.append(
        box((-0.5 * lx + m + wm, y0 - dp - 0.1, zd0 + wm), (xd - wm - 2 * hb - 0.01, y0 - 0.5 * dp, zd1 - wm))
    )
    if rng.random() < 0.6:
        hdp = uniform(rng, 0.02, 0.035)
        parts.append(
            _rbox(
                (xd - 0.006 - 2 * hb, y0 - dp - hdp, zd0 + 0.15 * hz),
                (xd - 0.006, y0 - dp + 0.003, zd1 - 0.15 * hz),
                0.8 * hb,
            )
        )
    else:
        cutters.append(box((xd - 0.06, y0 - dp - 0.1, 0.4 * hz), (xd - 0.02, y0 - 0.3 * dp, 0.6 * hz)))
    # control panel
    px0, px1 = xd + 0.02, 0.5 * lx - m
    cutters.append(box((px0, y0 - 0.1, zd0), (px1, y0 + 0.005, zd1)))
    mesh = _diff([_union(parts)] + cutters)
    parts = [mesh]
    pw = px1 - px0
    if rng.random() < 0.5:
        nk = int(rng.integers(1, 3))
        for i in range(nk):
            zk = zd1 - (i + 1) * (zd1 - zd0) / (nk + 1)
            k = _cyl(0.3 * pw, 0.0, 0.03, 16, center=(0.5 * (px0 + px1), zk), axis="y")
            k.apply_translation((0.0, y0 - 0.018, 0.0))
            parts.append(k)
    else:
        bw = 0.25 * pw
        for i in range(3):
            for j in range(int(rng.integers(2, 5))):
                cx = px0 + (i + 0.5) * pw / 3
                cz = zd1 - 0.12 * hz - j * 1.6 * bw
                if cz - 0.5 * bw < zd0 + 0.05:
                    continue
                parts.append(
                    box((cx - 0.5 * bw, y0 - 0.008, cz - 0.5 * bw), (cx + 0.5 * bw, y0 + 0.01, cz + 0.5 * bw))
                )
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(_cyl(0.03 * ly, 0.0, zf + 0.01, 10, center=(sx * 0.42 * lx, sy * 0.4 * ly)))
    mesh = _union(parts)
    v = mesh.vertices
    body_c = _jitter(rng, [(235, 235, 235), (30, 30, 32), (190, 192, 198)][int(rng.integers(3))], 8)
    cols = np.tile(body_c, (len(v), 1))
    cols[(v[:, 1] < y0 + 1e-6) & (v[:, 0] < xd + 1e-6)] = _rgba(35, 35, 38)
    cols[v[:, 2] < zf - 1e-9] = _rgba(20, 20, 20)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("coffee_machine")
def generate_coffee_machine(
    rng: np.random.Generator, mean_size: tuple[float, float, float]
) -> trimesh.Trimesh:
    """A drip / espresso coffee machine (front faces -y).

    Parts: a base with a drip tray (optional grate slots), a back column, a head over the cup
    bay with a spout (or portafilter), a water tank on the back (p = 0.5), buttons on the
    head; a cup stands under the spout with p = 0.3.  Varies: footprint aspect, height,
    column depth share, head depth / height, tray height, spout, buttons; colours.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 0.8, 1.25)  # depth / width
    lx, ly = (
        rectangle_sides_for_mean_width(W, aspect)[::-1]
        if aspect >= 1
        else rectangle_sides_for_mean_width(W, 1 / aspect)
    )
    hz = H
    r = uniform(rng, 0.02, 0.08)
    y0, y1 = -0.5 * ly, 0.5 * ly
    dcol = ly * uniform(rng, 0.4, 0.6)
    hb = hz * uniform(rng, 0.06, 0.12)
    hh = hz * uniform(rng, 0.18, 0.3)
    xw = lx * uniform(rng, 0.8, 1.0)
    parts = [
        _rbox((-0.5 * lx, y0, 0.0), (0.5 * lx, y1, hb), r, 0.01, k=4, q=2),
        _rbox((-0.5 * xw, y1 - dcol, 0.0), (0.5 * xw, y1, hz - 0.5 * hh), r, 0.0, k=4),
        _rbox((-0.5 * xw, y0 + ly * uniform(rng, 0.0, 0.1), hz - hh), (0.5 * xw, y1, hz), r, 0.02, k=4, q=2),
    ]
    zt = hb + 0.015
    parts.append(
        _rbox((-0.3 * lx, y0 + 0.04, hb - 0.01), (0.3 * lx, y1 - dcol + 0.01, zt), 0.03)
    )  # drip tray
    sp = _cyl(
        uniform(rng, 0.012, 0.025),
        hz - hh - uniform(rng, 0.04, 0.12),
        hz - hh + 0.01,
        16,
        center=(0.0, 0.5 * (y0 + y1 - dcol)),
    )
    parts.append(sp)
    if rng.random() < 0.5:
        tx = xw * uniform(rng, 0.5, 0.8)
        parts.append(
            _rbox((-0.5 * tx, y1 - 0.02, hb), (0.5 * tx, y1 + ly * uniform(rng, 0.1, 0.2), hz * 0.92), 0.03)
        )
    for i in range(int(rng.integers(0, 4))):
        parts.append(
            _cyl(0.008, hz - 0.01, hz + 0.006, 12, center=(-0.3 * xw + 0.2 * xw * i, y0 + 0.12 * ly + 0.05))
        )
    cup = rng.random() < 0.3
    if cup:
        cr = min(uniform(rng, 0.032, 0.045), 0.3 * (ly - dcol))
        ch = min(cr * 2.0, 0.6 * (hz - hh - zt - 0.05))
        parts.append(_cyl(cr, zt - 0.005, zt + ch, 20, center=(0.0, 0.5 * (y0 + y1 - dcol))))
    mesh = _union(parts)
    if rng.random() < 0.5:  # grate slots in the tray
        cut = [
            box((-0.25 * lx, y0 + 0.07 + 0.05 * i, zt - 0.006), (0.25 * lx, y0 + 0.09 + 0.05 * i, zt + 0.01))
            for i in range(int((y1 - dcol - y0 - 0.1) / 0.05))
        ]
        if cut and not cup:
            mesh = _diff([mesh] + cut)
    v = mesh.vertices
    body_c = _jitter(
        rng, [(30, 30, 32), (200, 200, 205), (150, 30, 30), (240, 240, 235)][int(rng.integers(4))], 8
    )
    cols = np.tile(body_c, (len(v), 1))
    cols[(v[:, 2] > hb - 0.011) & (v[:, 2] < zt + 0.011) & (v[:, 1] < y1 - dcol + 0.011)] = _rgba(60, 60, 62)
    if cup:
        rr = np.linalg.norm(v[:, :2] - [0.0, 0.5 * (y0 + y1 - dcol)], axis=1)
        cols[(rr < cr + 1e-3) & (v[:, 2] > zt) & (v[:, 2] < hz - hh - 0.05)] = _rgba(245, 245, 240)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


# --------------------------------------------------------------------------
# produce
# --------------------------------------------------------------------------


def _round_fruit_profile(R, Hh, d_bot, d_top, widen, n=22):
    """(r, z) profile of an apple/orange-like body: axis dimples at bottom and top."""
    phi = np.linspace(0.0, np.pi, n + 1)
    r = R * np.sin(phi) * (1.0 - widen * np.cos(phi))
    z = -Hh * np.cos(phi)
    w = 0.35
    z = z + d_bot * np.exp(-((phi / w) ** 2)) - d_top * np.exp(-(((np.pi - phi) / w) ** 2))
    r[0] = r[-1] = 0.0
    return np.column_stack([r, z])


def _stem_top(prof: np.ndarray, rs: float, sl: float, lean: float = 0.0) -> np.ndarray:
    """Replace a profile's top axis point by a short stem of radius ``rs`` and length ``sl``."""
    z_top = prof[-1, 1]
    body = prof[:-1]
    keep = body[:, 0] > 1.6 * rs
    keep[0] = True
    body = body[keep]
    return np.vstack(
        [body, [(rs * 1.3, z_top), (rs, z_top + 0.6 * sl), (rs * 0.8, z_top + sl), (0.0, z_top + sl)]]
    )


# natural (yaw-averaged width, height) of the fruit kinds, m, and their probabilities
_FRUIT = {
    "apple": (0.085, 0.08, 0.32),
    "orange": (0.085, 0.08, 0.28),
    "pear": (0.075, 0.11, 0.25),
    "banana": (0.14, 0.04, 0.15),
}


@register_generator("fruit")
def generate_fruit(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """One piece of fruit: apple, orange, pear or banana.

    Apple: revolved profile with top/bottom dimples, wider shoulders, 5 soft lobes and a
    stem.  Orange: oblate sphere with a navel and tiny calyx, slight irregularity.  Pear:
    Bezier bulb-neck profile with a stem, slight lean-free asymmetry by modulation.  Banana:
    tapered, rounded-pentagonal tube swept along a curved arc lying on its side, with a
    stalk.  Sizes of each kind keep their natural ratios; the class mean matches the prior.
    Varies: kind, size, squatness, lobes, dimple depths, stem, banana curvature; colours.
    """
    kinds = list(_FRUIT)
    probs = np.array([_FRUIT[k][2] for k in kinds])
    wm = float(np.dot(probs, [_FRUIT[k][0] for k in kinds]))
    hm = float(np.dot(probs, [_FRUIT[k][1] for k in kinds]))
    kind = kinds[int(rng.choice(len(kinds), p=probs))]
    nw, nh, _ = _FRUIT[kind]
    W, H = _targets(rng, mean_size, nw / wm, nh / hm)
    R = 0.5 * W
    if kind in ("apple", "orange"):
        if kind == "apple":
            prof = _round_fruit_profile(
                R,
                0.5 * H,
                0.08 * H * uniform(rng, 0.5, 1.5),
                0.12 * H * uniform(rng, 0.5, 1.5),
                uniform(rng, 0.05, 0.15),
            )
            prof = _stem_top(prof, 0.035 * R, 0.25 * H * uniform(rng, 0.6, 1.2))
            lobes = uniform(rng, 0.01, 0.04)
            ph = uniform(rng, 0, 2 * np.pi)
            mod = lambda th, z: 1.0 + lobes * np.cos(5 * th + ph) * np.clip(0.5 - z / H, 0, 1)  # noqa: E731
            base = [(200, 30, 30), (120, 190, 60), (230, 200, 60), (170, 40, 40)][int(rng.integers(4))]
        else:
            prof = _round_fruit_profile(R, 0.5 * H, 0.02 * H, 0.03 * H, 0.0)
            prof = _stem_top(prof, 0.04 * R, 0.02 * H)
            amps = rng.normal(0, 0.012, 3)
            phs = rng.uniform(0, 2 * np.pi, 3)

            def mod(th, z, amps=amps, phs=phs):
                return (
                    1.0
                    + amps[0] * np.cos(2 * th + phs[0])
                    + amps[1] * np.cos(3 * th + phs[1])
                    + amps[2] * np.cos(z / H * 6 + phs[2])
                )

            base = (240, 140, 20) if rng.random() < 0.8 else (230, 220, 60)
        mesh = _revolve(prof, 32, mod)
        stem_z = prof[-5, 1] + 1e-9
        v = mesh.vertices
        cols = _pick(
            (v[:, 2] > stem_z) & (np.linalg.norm(v[:, :2], axis=1) < 0.06 * R),
            _rgba(90, 60, 30),
            _jitter(rng, base, 15),
        )
    elif kind == "pear":
        Rb = R
        zb = H * uniform(rng, 0.3, 0.38)
        Rn = Rb * uniform(rng, 0.45, 0.6)
        zn = H * uniform(rng, 0.7, 0.8)
        ht = H * 0.9
        prof = _bez_chain(
            (0.0, 0.0),
            [
                ((0.6 * Rb, 0.0), (Rb, 0.3 * zb), (Rb, zb)),
                ((Rb, zb + 0.4 * (zn - zb)), (Rn, zn - 0.4 * (zn - zb)), (Rn, zn)),
                ((Rn, zn + 0.5 * (ht - zn)), (0.5 * Rn, ht), (0.08 * Rb, ht)),
            ],
            count=7,
        )
        prof = np.vstack([prof, [(0.04 * Rb, ht + 0.04 * H), (0.035 * Rb, H), (0.0, H)]])
        ph = uniform(rng, 0, 2 * np.pi)
        amp = uniform(rng, 0.0, 0.04)
        mesh = _revolve(prof, 32, lambda th, z: 1.0 + amp * np.cos(th + ph) * (z / H))
        v = mesh.vertices
        cols = _pick(
            v[:, 2] > ht + 1e-9,
            _rgba(90, 60, 30),
            _jitter(rng, [(170, 200, 70), (200, 170, 60), (150, 90, 40)][int(rng.integers(3))], 15),
        )
    else:
        L = 1.0
        Rc = L * uniform(rng, 0.5, 0.9)
        span = L / Rc
        s = np.linspace(0.0, 1.0, 20)
        ang = -0.5 * span + span * s
        r = 0.09 * L * uniform(rng, 0.85, 1.15) * np.sin(np.pi * np.clip(0.04 + 0.92 * s, 0, 1)) ** 0.45
        stalk = s > 0.9
        r = np.where(stalk, np.minimum(r, 0.028 * L), r)
        path = np.column_stack([Rc * np.sin(ang), -Rc * np.cos(ang), r + 0.15 * L * (2 * s - 1) ** 4])
        mesh = _sweep(path, r, r, n=10, side=(0, 0, 1), p=2.6, ext=(0.6 * r[0], 0.3 * r[-1]))
        v = mesh.vertices
        tip = (np.abs(v[:, 0] - path[0, 0]) < 0.05 * L) & (np.abs(v[:, 1] - path[0, 1]) < 0.05 * L)
        cols = np.tile(_jitter(rng, (240, 210, 60), 12), (len(v), 1))
        ends = np.linalg.norm(v[:, :2] - path[-1, :2], axis=1) < 0.1 * L
        cols[ends | tip] = _rgba(110, 90, 40)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


_VEG = {
    "carrot": (0.2, 0.035, 0.12),
    "pepper": (0.09, 0.1, 0.22),
    "eggplant": (0.18, 0.075, 0.12),
    "broccoli": (0.14, 0.14, 0.22),
    "cucumber": (0.16, 0.045, 0.08),
    "cabbage": (0.16, 0.13, 0.24),
}


@register_generator("vegetables")
def generate_vegetables(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A vegetable: carrot(s), bell pepper, eggplant, broccoli, cucumber / zucchini or cabbage.

    Carrot: 1-3 tapered tubes lying fanned out from a common top, each with 2-4 leaf stalks.
    Pepper: standing revolved body with 3-4 lobes (radial modulation), dimpled top and a thick
    stem.  Eggplant: bulbous tube on a slight arc with a green calyx and stem.  Broccoli:
    tapered stem and a crown of floret spheres.  Cucumber: long, nearly cylindrical tube with
    rounded ends.  Cabbage / lettuce: oblate head with twisted leaf ribs (radial modulation)
    and a flat stalk base.  Each kind keeps natural proportions; the class mean matches the prior.
    Varies: kind, size, lengths / radii, lobes, curvature, counts; colours per part.
    """
    kinds = list(_VEG)
    probs = np.array([_VEG[k][2] for k in kinds])
    wm = float(np.dot(probs, [_VEG[k][0] for k in kinds]))
    hm = float(np.dot(probs, [_VEG[k][1] for k in kinds]))
    kind = kinds[int(rng.choice(len(kinds), p=probs))]
    nw, nh, _ = _VEG[kind]
    W, H = _targets(rng, mean_size, nw / wm, nh / hm)
    green = _jitter(rng, (60, 140, 50), 15)
    if kind == "carrot":
        n = int(rng.choice([1, 2, 3], p=[0.3, 0.35, 0.35]))
        parts = []
        L = 1.0
        rmax = 0.075 * L
        for i in range(n):
            yaw = (i - 0.5 * (n - 1)) * uniform(rng, 0.3, 0.5)
            Li = L * uniform(rng, 0.8, 1.1)
            ri = rmax * uniform(rng, 0.8, 1.15)
            s = np.linspace(0.0, 1.0, 12)
            r = ri * (1.0 - 0.9 * s**1.2)
            x = s * Li
            pts = np.column_stack([x * math.cos(yaw), x * math.sin(yaw), r])
            c = _sweep(pts, r, r, n=10, side=(0, 0, 1), ext=(0.5 * ri, 0.08 * Li))
            parts.append(c)
            for _ in range(int(rng.integers(2, 5))):
                gy = yaw + math.pi + uniform(rng, -0.5, 0.5)
                gl = L * uniform(rng, 0.25, 0.45)
                gs = np.linspace(0.0, 1.0, 5)
                gp = np.column_stack(
                    [
                        -0.2 * ri * math.cos(yaw) + gs * gl * math.cos(gy),
                        -0.2 * ri * math.sin(yaw) + gs * gl * math.sin(gy),
                        ri * (1 - gs) + 0.012 * gs,
                    ]
                )
                parts.append(_sweep(gp, 0.012, 0.012, n=6, side=(0, 0, 1), ext=(0, 0.01)))
        mesh = _drop_voids(_union(parts))
        v = mesh.vertices
        # the greens fan out behind the carrots' tops (towards -x)
        cols = _pick(v[:, 0] > -0.25 * rmax, _jitter(rng, (240, 120, 20), 12), green)
    elif kind == "pepper":
        R = 0.5 * W
        prof = _round_fruit_profile(R, 0.5 * H * 0.85, 0.1 * H, 0.12 * H, -0.05)
        prof[:, 0] = np.where(prof[:, 0] > 0, prof[:, 0] ** 0.85 * R**0.15, 0.0)
        prof = _stem_top(prof, 0.07 * R, 0.22 * H)
        k = int(rng.integers(3, 5))
        ph = uniform(rng, 0, 2 * np.pi)
        amp = uniform(rng, 0.05, 0.1)
        mesh = _revolve(prof, 36, lambda th, z: 1.0 + amp * np.cos(k * th + ph))
        v = mesh.vertices
        col = _jitter(
            rng, [(210, 30, 25), (240, 200, 30), (60, 150, 40), (240, 130, 20)][int(rng.integers(4))], 12
        )
        cols = _pick(
            (v[:, 2] > prof[-5, 1] + 1e-9) & (np.linalg.norm(v[:, :2], axis=1) < 0.15 * R), green, col
        )
    elif kind in ("eggplant", "cucumber"):
        L = 1.0
        s = np.linspace(0.0, 1.0, 16)
        if kind == "eggplant":
            rmax = 0.22 * L * uniform(rng, 0.85, 1.15)
            r = (
                rmax
                * (0.45 + 0.55 * np.clip(s / 0.75, 0, 1) ** 1.5)
                * np.sqrt(np.clip(1.0 - ((s - 0.75) / 0.26) ** 2, 0.05, 1) * (s > 0.75) + (s <= 0.75))
            )
            bend = uniform(rng, 0.0, 0.15)
        else:
            rmax = 0.12 * L * uniform(rng, 0.8, 1.2)
            r = rmax * np.sqrt(np.clip(1.0 - ((s - 0.5) / 0.52) ** 8, 0.05, 1.0))
            bend = uniform(rng, 0.0, 0.08)
        r = np.maximum(r, 0.2 * rmax)
        path = np.column_stack([s * L, bend * L * np.sin(np.pi * s), r])
        body = _sweep(path, r, r, n=14, side=(0, 0, 1), ext=(0.3 * r[0], 0.4 * r[-1]))
        calyx_r = 1.15 * r[1]
        parts = [body]
        if kind == "eggplant":
            cp = np.array([(-0.02, 0.0, r[1]), (0.05, 0.0, r[1]), (0.09, 0.0, r[1])])
            parts.append(
                _sweep(
                    cp,
                    [calyx_r, calyx_r * 1.02, 0.7 * calyx_r],
                    [calyx_r, calyx_r * 1.02, 0.7 * calyx_r],
                    n=14,
                    side=(0, 0, 1),
                )
            )
        sp = np.array([(0.02, 0.0, r[0]), (-0.06, 0.0, r[0]), (-0.1, 0.0, r[0] + 0.01)])
        parts.append(_sweep(sp, 0.035 * L, 0.035 * L, n=8, side=(0, 0, 1), ext=(0, 0.01)))
        mesh = _union(parts)
        v = mesh.vertices
        col = (70, 30, 80) if kind == "eggplant" else (40, 90, 40)
        cols = _pick(v[:, 0] < (0.09 if kind == "eggplant" else 0.0) - 1e-9, green, _jitter(rng, col, 10))
    elif kind == "cabbage":
        R = 0.5 * W
        prof = _round_fruit_profile(R, 0.5 * H, 0.03 * H, 0.05 * H, uniform(rng, -0.05, 0.05))
        k = int(rng.integers(5, 9))
        amp = uniform(rng, 0.03, 0.06)
        tw = uniform(rng, 2.0, 5.0)
        ph = uniform(rng, 0, 2 * np.pi)
        mesh = _revolve(
            prof,
            40,
            lambda th, z: 1.0 + amp * np.cos(k * th + ph + tw * z / H) * np.sin(np.pi * np.clip(z / H, 0, 1)),
        )
        v = mesh.vertices
        r = np.linalg.norm(v[:, :2], axis=1)
        cols = _pick(
            (r < 0.35 * R) & (v[:, 2] < 0.1 * H),
            _jitter(rng, (200, 230, 160), 10),
            _jitter(rng, [(120, 180, 80), (90, 160, 70), (130, 60, 120)][int(rng.integers(3))], 12),
        )
    else:  # broccoli
        R = 0.5 * W
        rs = R * uniform(rng, 0.15, 0.22)
        rf = min(R * uniform(rng, 0.4, 0.5), 0.3 * H)
        top = H - rf
        zc = top - 0.5 * rf  # stem top, inside the central floret
        stem = _revolve([(0.0, 0.0), (rs, 0.0), (rs * 0.9, zc * 0.6), (rs * 1.6, zc), (0.0, zc)], 16)
        parts = [stem]
        parts.append(trimesh.creation.icosphere(subdivisions=1, radius=rf))
        parts[-1].apply_translation((0, 0, top))
        nf = int(rng.integers(5, 8))
        ph = uniform(rng, 0, 2 * np.pi)
        for j in range(nf):
            a = ph + 2 * np.pi * j / nf + uniform(rng, -0.2, 0.2)
            rr = rf * uniform(rng, 0.7, 0.9)
            s = trimesh.creation.icosphere(subdivisions=1, radius=rr)
            dz = uniform(rng, 0.25, 0.5) * rf
            d = math.sqrt(max((0.8 * (rf + rr)) ** 2 - dz**2, 0.0))
            s.apply_translation((d * math.cos(a), d * math.sin(a), top - dz))
            parts.append(s)
        mesh = _drop_voids(_union(parts))
        v = mesh.vertices
        cols = _pick(
            v[:, 2] < zc - 0.5 * rf, _jitter(rng, (150, 190, 100), 10), _jitter(rng, (40, 100, 40), 10)
        )
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)
