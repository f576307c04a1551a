"""Generators of miscellaneous tabletop classes.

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

from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, box, clean, factor, finalize, revolve, shell_profile, uniform
from scene_gen.assets.sizing import mean_yaw_width, rectangle_sides_for_mean_width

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


def _boxes(lo: np.ndarray, hi: np.ndarray) -> trimesh.Trimesh:
    """One mesh of several disjoint axis-aligned boxes (lo, hi: (n, 3))."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    g = np.stack([lo, hi], axis=1)  # (n, 2, 3)
    c = np.empty((len(lo), 2, 2, 2, 3))
    for ix in (0, 1):
        for iy in (0, 1):
            for iz in (0, 1):
                c[:, ix, iy, iz] = np.column_stack([g[:, ix, 0], g[:, iy, 1], g[:, iz, 2]])
    return _hexas(c)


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


def _ring_xz(outer: np.ndarray, inner: np.ndarray, y0: float, y1: float) -> trimesh.Trimesh:
    """Closed ring solid between two loops (n, 2) in the xz plane, extruded y0..y1."""
    n = len(outer)

    def lift(loop, y):
        return np.column_stack([loop[:, 0], np.full(n, y), loop[:, 1]])

    loops = [lift(outer, y0), lift(outer, y1), lift(inner, y1), lift(inner, y0)]
    verts = np.vstack(loops)
    k = np.arange(n)
    k1 = (k + 1) % n
    faces = []
    for j in range(4):
        j1 = (j + 1) % 4
        a0, b0, c0, d0 = j * n + k, j * n + k1, j1 * n + k, j1 * n + k1
        faces.append(np.column_stack([a0, b0, c0]))
        faces.append(np.column_stack([b0, d0, c0]))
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
WOOD = [(200, 160, 110), (170, 120, 70), (215, 185, 140)]
SKIN = [(240, 200, 170), (210, 160, 120), (150, 100, 70)]
HAIR = [(60, 40, 20), (230, 200, 120), (20, 20, 20), (160, 80, 30)]
GREEN = (60, 130, 50)


# --------------------------------------------------------------------------
# bag
# --------------------------------------------------------------------------


@register_generator("bag")
def generate_bag(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Handbag / tote: rounded, upward-tapering body plus one or two handle loops.

    Parts: convex body (hull of eight corner spheres, narrower at the top),
    one centred or two front/back arched handle tubes rooted in the top, and
    optionally a front flap.  Varies: footprint aspect (1.4-1.8), size
    (factor on the yaw-averaged width and on the height), handle share of the
    height (20-38 %), tapers, corner radius, handle count/span/thickness,
    flap presence and size, colours.
    """
    aspect = uniform(rng, 1.3, 1.7)
    target_w = _mean_h(mean_size) * factor(rng)
    w, d = rectangle_sides_for_mean_width(target_w, aspect)
    height = mean_size[2] * factor(rng)
    hb = height * (1.0 - uniform(rng, 0.2, 0.38))
    tw, td = uniform(rng, 0.72, 1.0), uniform(rng, 0.6, 0.95)
    rc = min(d * uniform(rng, 0.1, 0.2), 0.2 * hb)
    pts = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            pts.append(_sphere_pts((sx * (0.5 * w - rc), sy * (0.5 * d - rc), rc), (rc, rc, rc)))
            pts.append(_sphere_pts((sx * (0.5 * w * tw - rc), sy * (0.5 * d * td - rc), hb - rc), (rc, rc, rc)))
    body = _hull(np.vstack(pts))
    parts = [body]
    tube_r = uniform(rng, 0.004, 0.007)
    two = rng.random() < 0.7
    hx = (0.5 * w * tw - rc) * uniform(rng, 0.45, 0.8)
    rise = height - hb - tube_r
    ys = [0.0] if not two else [s * 0.5 * (0.5 * d * td - rc) for s in (-1, 1)]
    phi = np.linspace(0.0, np.pi, 17)
    for y in ys:
        arc = np.column_stack([hx * np.cos(phi), np.full(17, y), hb + rise * np.sin(phi)])
        path = np.vstack([[(hx, y, hb - 0.012)], arc, [(-hx, y, hb - 0.012)]])
        parts.append(_tube(path, tube_r, nv=8))
    flap = rng.random() < 0.4
    if flap:
        fw = 0.5 * w * tw * uniform(rng, 0.5, 0.85)
        z0 = hb * uniform(rng, 0.45, 0.7)
        ft = uniform(rng, 0.002, 0.004)

        def y_front(z):  # front (-y) face of the body's flat region at height z
            f = (z - rc) / (hb - 2 * rc)
            return -(0.5 * d + (0.5 * d * td - 0.5 * d) * f)

        fpts = []
        for z in (z0, hb - 0.5 * rc):
            for x in (-fw, fw):
                fpts += [(x, y_front(z) - ft, z), (x, y_front(z) + 0.01, z)]
        parts.append(_hull(fpts))
    bag = finalize(_union(parts))
    _fit_xy(bag, target_w)
    finalize(bag)
    body_c = _pick(rng, FABRIC)
    handle_c = (body_c * 0.55).astype(np.uint8)
    col = _fill(bag, body_c)
    col[bag.vertices[:, 2] > hb + 0.001] = handle_c
    return _paint(bag, col)


# --------------------------------------------------------------------------
# cap
# --------------------------------------------------------------------------


@register_generator("cap")
def generate_cap(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Baseball cap: hollow oval dome crown, flat D-shaped front brim, top button.

    The crown is a filled superellipse dome minus a slightly smaller dome (so it
    is a shell open at the bottom); the brim is a convex D-shaped slab,
    optionally tilted up at the front, joined to the crown front and cut by
    the crown's interior.  Varies: crown oval ratio, dome fullness, brim length,
    width and tilt, shell and brim thickness, button size, overall size
    (yaw-averaged width and height factors), colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    ay = 0.095  # nominal half-length; _fit_xy rescales
    ax = ay * uniform(rng, 0.82, 0.92)
    btn = uniform(rng, 0.004, 0.007)
    hc = height - 0.8 * btn
    t = uniform(rng, 0.003, 0.005)
    pw = uniform(rng, 2.0, 2.8)  # superellipse fullness of the dome
    ang = np.linspace(0.0, 0.5 * np.pi, 14)
    s, c = np.sin(ang), np.cos(ang)
    r_out = s ** (2.0 / pw)
    z_out = hc * c ** (2.0 / pw)
    outer = np.vstack([[(0.0, 0.0)], np.column_stack([r_out, z_out])[::-1][:-1], [(0.0, hc)]])
    outer[:, 0] *= ay
    outer = np.vstack([[(0.0, 0.0), (ay, 0.0)], outer[1:]])
    # inner dome: same shape shrunk by t, bottom below z = 0
    inner = np.column_stack([(ay - t) * r_out, (hc - t) * c ** (2.0 / pw)])[::-1][:-1]
    inner = np.vstack([[(0.0, -0.01), (ay - t, -0.01)], inner, [(0.0, hc - t)]])
    crown = revolve(_dedupe(outer), sections=40)
    hole = revolve(_dedupe(inner), sections=40)
    sx = np.diag([ax / ay, 1.0, 1.0, 1.0])
    crown.apply_transform(sx)
    hole.apply_transform(sx)
    bl = ay * uniform(rng, 0.5, 0.75)  # brim reach beyond the crown front
    bw = ax * uniform(rng, 0.85, 1.0)
    tb = uniform(rng, 0.0025, 0.004)
    tilt = math.tan(math.radians(uniform(rng, 0.0, 10.0)))
    y_join = -0.3 * ay
    ph = np.linspace(0.0, np.pi, 15)
    ox = bw * np.cos(ph)
    oy = y_join - (ay - 0.3 * ay + bl) * np.sin(ph)
    lift = tilt * np.maximum(-(oy + ay), 0.0)
    bpts = np.vstack([np.column_stack([ox, oy, lift]), np.column_stack([ox, oy, lift + tb])])
    brim = _hull(bpts)
    button = _ellipsoid((0.0, 0.0, hc - 0.3 * btn), (btn, btn, 0.8 * btn))
    cap = _difference([_union([crown, brim, button]), hole])
    finalize(cap)
    _fit_xy(cap, target_w)
    finalize(cap)
    main = _pick(rng, FABRIC)
    col = _fill(cap, main)
    if rng.random() < 0.35:
        col[(cap.vertices[:, 2] < tb + lift.max() + 1e-4) & (cap.vertices[:, 1] < cap.bounds[0, 1] + 0.6 * bl)] = _pick(rng, FABRIC)
    return _paint(cap, col)


def _dedupe(prof: np.ndarray) -> np.ndarray:
    keep = np.ones(len(prof), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(prof, axis=0), axis=1) > 1e-9
    return prof[keep]


# --------------------------------------------------------------------------
# chessboard
# --------------------------------------------------------------------------


def _piece_profile(rb: float, h: float, kind: str) -> np.ndarray:
    """(r, z) revolve profile of a simple chess piece with base radius rb and height h."""
    if kind == "pawn":
        head_r = 0.55 * rb
        body = [(0.0, 0.0), (rb, 0.0), (rb, 0.1 * h), (0.75 * rb, 0.2 * h), (0.4 * rb, 0.45 * h), (0.6 * rb, 0.55 * h), (0.3 * rb, 0.6 * h)]
        zc = h - head_r
    elif kind == "rook":
        return np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.12 * h), (0.7 * rb, 0.25 * h), (0.6 * rb, 0.7 * h),
                         (0.8 * rb, 0.78 * h), (0.8 * rb, h), (0.0, h)])
    else:  # king / queen / bishop: tall body with a collar and a ball/knob top
        head_r = 0.35 * rb
        body = [(0.0, 0.0), (rb, 0.0), (rb, 0.08 * h), (0.7 * rb, 0.16 * h), (0.38 * rb, 0.55 * h), (0.7 * rb, 0.62 * h),
                (0.35 * rb, 0.68 * h), (0.55 * rb, 0.8 * h)]
        zc = h - head_r
    a = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 7)[1:]
    head = np.column_stack([head_r * np.cos(a), zc + head_r * np.sin(a)])
    head[-1, 0] = 0.0
    prof = np.vstack([np.array(body), head])
    # drop head points inside the body's last radius step
    return _dedupe(prof)


@register_generator("chessboard")
def generate_chessboard(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Square chessboard: slab with 32 raised dark squares, usually with pieces on it.

    With probability 0.25 a closed chess box (thick slab, height = the sampled
    height, no pieces); otherwise a 12-30 mm board with 3-8 revolved pieces
    (the tallest is a king reaching the sampled height) on random squares.
    Varies: side (square, yaw-averaged width factor), border width, thickness,
    chequer relief, piece count, types, positions and colours.
    """
    side = rectangle_sides_for_mean_width(_mean_h(mean_size) * factor(rng), 1.0)[0]
    height = mean_size[2] * factor(rng)
    is_box = rng.random() < 0.25
    tb = height if is_box else uniform(rng, 0.012, 0.03)
    border = side * uniform(rng, 0.03, 0.08)
    sq = (side - 2 * border) / 8.0
    relief = uniform(rng, 0.0004, 0.0012)
    gap = 0.06 * sq
    half = 0.5 * side
    parts = [_rounded_box((-half, -half, 0.0), (half, half, tb), min(0.003, 0.2 * tb))]
    dark = [(-half + border + i * sq, -half + border + j * sq) for i in range(8) for j in range(8) if (i + j) % 2 == 0]
    d0 = np.array(dark)
    parts.append(_boxes(np.column_stack([d0 + gap, np.full(32, tb - 0.001)]),
                        np.column_stack([d0 + sq - gap, np.full(32, tb + relief)])))
    pieces = []
    if not is_box:
        n = int(rng.integers(3, 9))
        cells = rng.choice(64, size=n, replace=False)
        hk = height - tb
        kinds = ["king"] + [str(rng.choice(["pawn", "pawn", "rook", "queen"])) for _ in range(n - 1)]
        rel = {"king": 1.0, "queen": 0.9, "rook": 0.6, "pawn": 0.5}
        for cell, kind in zip(cells, kinds, strict=True):
            i, j = divmod(int(cell), 8)
            cx = -half + border + (i + 0.5) * sq + uniform(rng, -0.05, 0.05) * sq
            cy = -half + border + (j + 0.5) * sq + uniform(rng, -0.05, 0.05) * sq
            rb = sq * uniform(rng, 0.3, 0.38)
            h = hk * rel[kind] * (1.0 if kind == "king" else uniform(rng, 0.9, 1.05))
            prof = _piece_profile(rb, h + 0.001, "queen" if kind == "king" else kind)
            pc = revolve(prof, sections=14)
            pc.apply_translation((cx, cy, tb - 0.001))
            parts.append(pc)
            pieces.append((cx, cy, rb, bool(rng.random() < 0.5)))
    board = finalize(_union(parts))
    v = board.vertices
    col = _fill(board, _pick(rng, WOOD))
    darkc = np.array((90, 55, 30), dtype=np.uint8)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    on_top = z > tb + 1e-6
    for x0, y0 in dark:
        col[on_top & (x > x0) & (x < x0 + sq) & (y > y0) & (y < y0 + sq) & (z < tb + relief + 1e-6)] = darkc
    for cx, cy, rb, black in pieces:
        m = on_top & ((x - cx) ** 2 + (y - cy) ** 2 < (1.05 * rb) ** 2)
        col[m] = (30, 30, 30) if black else (235, 225, 200)
    return _paint(board, col)


# --------------------------------------------------------------------------
# comb
# --------------------------------------------------------------------------


@register_generator("comb")
def generate_comb(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A comb lying flat: a spine (long side along x) and a row of tapered teeth towards -y.

    Sub-types: plain comb (teeth along the whole spine; with probability 0.6
    a coarse half and a fine half) or handle comb (probability 0.3; a tapered
    handle without teeth at +x).  Varies: length and width (aspect 2.4-3.4,
    yaw-averaged width factor), spine share of the width, thickness
    (3-6 mm), tooth pitch and width, colour.  Heights: realistic combs are
    3-6 mm thick; TO-Scene's mean height (32 mm) is not reproduced.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    aspect = uniform(rng, 2.4, 3.4)
    length, width = rectangle_sides_for_mean_width(target_w, aspect)
    t = uniform(rng, 0.003, 0.006)
    ws = width * uniform(rng, 0.25, 0.4)  # spine width
    y_sp = 0.5 * width - ws  # spine's lower (teeth-side) edge
    handle = rng.random() < 0.3
    x0, x1 = -0.5 * length, 0.5 * length
    teeth_x1 = x1 - (length * uniform(rng, 0.3, 0.4) if handle else 0.0)
    parts = [_rounded_rect_prism(teeth_x1 - x0, ws, 0.3 * ws, 0.0, t)]
    parts[0].apply_translation((0.5 * (x0 + teeth_x1), y_sp + 0.5 * ws, 0.0))
    if handle:
        hw = ws * uniform(rng, 0.7, 1.0)
        hp = []
        for z in (0.0, t):
            hp += [(teeth_x1 - 0.005, y_sp, z), (teeth_x1 - 0.005, y_sp + ws, z)]
            hp += list(_sphere_pts((x1 - 0.5 * hw, y_sp + 0.5 * ws, z), (0.5 * hw, 0.5 * hw, 0.0)))
        parts.append(_hull(hp))
    tt = t * uniform(rng, 0.7, 0.9)
    zt0, zt1 = 0.5 * (t - tt), 0.5 * (t + tt)
    split = rng.random() < 0.6
    coarse = uniform(rng, 0.0028, 0.0038)
    fine = uniform(rng, 0.0014, 0.002) if split else coarse
    x = x0 + 0.002
    x_mid = 0.5 * (x0 + teeth_x1)
    tl = y_sp - (-0.5 * width)
    cells = []
    while True:
        pitch = coarse if x < x_mid else fine
        tw = 0.5 * pitch
        if x + tw > teeth_x1 - 0.002:
            break
        tip = tw * 0.55
        c = np.empty((2, 2, 2, 3))
        for ix in (0, 1):
            for iz in (0, 1):
                c[ix, 1, iz] = (x + ix * tw, y_sp + 0.001, (zt0, zt1)[iz])  # root (in the spine)
                c[ix, 0, iz] = (x + 0.5 * (tw - tip) + ix * tip, y_sp - tl, (zt0 + 0.15 * tt, zt1 - 0.15 * tt)[iz])
        cells.append(c)
        x += pitch
    parts.append(_hexas(np.array(cells)))
    comb = finalize(_union(parts))
    _fit_xy(comb, target_w)
    finalize(comb)
    return _paint(comb, _fill(comb, _pick(rng, [(30, 30, 30), (120, 70, 40), (200, 60, 90), (60, 60, 160), (230, 230, 230)])))


# --------------------------------------------------------------------------
# doll
# --------------------------------------------------------------------------


@register_generator("doll")
def generate_doll(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A standing doll facing -y: head (optional hair and bun), neck, torso, arms, legs, feet.

    Sub-types: trousers/bare legs, a knee-length dress, or a floor-length gown
    (the doll stands on its hem); optionally on a round display base.
    Varies: height (size factor), head-to-height ratio (3.8-6.5, baby doll to
    fashion doll), shoulder and hip width, arm angle, limb thickness, leg
    spread, dress flare and length, hair, colours; the footprint is scaled to
    the yaw-averaged width.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    hr = uniform(rng, 3.8, 6.5)
    base_t = uniform(rng, 0.006, 0.012) if rng.random() < 0.25 else 0.0
    hh = height / hr  # head height
    h_body = height - base_t
    head_c = (0.0, 0.0, height - 0.5 * hh)
    z_neck = height - hh
    sw = hh * uniform(rng, 0.65, 0.9)  # shoulder half-width
    hip = sw * uniform(rng, 0.65, 0.85)
    leg_frac = float(np.clip(0.3 + 0.045 * (hr - 4.0) + uniform(rng, -0.03, 0.03), 0.28, 0.5))
    z_hip = base_t + h_body * leg_frac
    z_sh = z_neck - 0.25 * hh
    td = sw * uniform(rng, 0.45, 0.6)
    parts = [_ellipsoid(head_c, (0.42 * hh, 0.45 * hh, 0.5 * hh), fine=True)]
    parts.append(_cyl((0, 0, z_sh), (0, 0, z_neck + 0.3 * hh), 0.16 * hh, 10))
    torso_pts = np.vstack([
        _sphere_pts((0, 0, z_sh - 0.1 * hh), (sw, td, 0.2 * hh)),
        _sphere_pts((0, 0, z_hip + 0.1 * hh), (hip, td * 0.95, 0.25 * hh)),
    ])
    parts.append(_hull(torso_pts))
    ar = hh * uniform(rng, 0.11, 0.16)
    arm_len = (height - base_t) * uniform(rng, 0.3, 0.36)
    arm_ang = math.radians(uniform(rng, 5.0, 25.0))
    for sx in (-1, 1):
        sh = np.array((sx * (sw - 0.8 * ar), 0.0, z_sh - 0.8 * ar))
        hand = sh + arm_len * np.array((sx * math.sin(arm_ang), -0.12, -math.cos(arm_ang)))
        parts.append(_capsule(sh, hand, ar, 1.15 * ar))
    style = rng.choice(["legs", "dress", "gown"], p=[0.45, 0.4, 0.15])
    lr = hh * uniform(rng, 0.14, 0.2)
    foot_h = 1.6 * lr
    foot_len = uniform(rng, 0.7, 1.0) * hh
    spread = uniform(rng, 0.0, 0.4) * hip
    if style != "gown":
        for sx in (-1, 1):
            top = (sx * 0.5 * hip, 0.0, z_hip + 0.1 * hh)
            ankle = (sx * (0.5 * hip + spread * 0.3), -0.1 * foot_len, base_t + foot_h)
            parts.append(_capsule(top, ankle, lr * 1.1, lr * 0.85))
            parts.append(_ellipsoid((ankle[0], -0.35 * foot_len, base_t + 0.5 * foot_h),
                                    (1.05 * lr, 0.5 * foot_len + lr, 0.5 * foot_h)))
    if style != "legs":
        z_waist = z_hip + 0.35 * (z_sh - z_hip)
        z_hem = base_t if style == "gown" else z_hip - uniform(rng, 0.2, 0.6) * (z_hip - base_t)
        r_hem = sw * uniform(rng, 1.0, 1.7) if style == "dress" else sw * uniform(rng, 1.2, 1.8)
        prof = np.array([(0.0, z_hem), (r_hem, z_hem), (r_hem * 0.97, z_hem + 0.004), (0.75 * hip, z_waist), (0.0, z_waist)])
        skirt = revolve(prof, sections=24)
        skirt.apply_transform(np.diag([1.0, 0.7, 1.0, 1.0]))
        parts.append(skirt)
    hair = rng.random() < 0.8
    if hair:
        parts.append(_ellipsoid((0.0, 0.07 * hh, head_c[2] + 0.06 * hh), (0.46 * hh, 0.47 * hh, 0.48 * hh)))
        if rng.random() < 0.4:
            parts.append(_ellipsoid((0.0, 0.5 * hh, head_c[2] + 0.05 * hh), (0.2 * hh, 0.2 * hh, 0.2 * hh)))
    if base_t > 0:
        rb = max(sw * 1.2, foot_len)
        parts.append(_cyl((0, -0.2 * foot_len, 0.0), (0, -0.2 * foot_len, base_t + 0.002), rb, 24))
    doll = finalize(_union(parts))
    _fit_xy(doll, target_w)
    finalize(doll)
    z = doll.vertices[:, 2]
    skin, cloth = _pick(rng, SKIN), _pick(rng, FABRIC)
    col = _fill(doll, cloth)
    x_abs = np.abs(doll.vertices[:, 0])
    sw_s = sw * (doll.extents[0] / max(doll.extents[0], 1e-9))
    col[z > z_neck - 0.1 * hh] = skin
    col[(z < z_sh) & (z > z_hip) & (x_abs > 0.9 * sw_s)] = skin
    if hair:
        col[(z > head_c[2]) & (doll.vertices[:, 1] > doll.bounds[0, 1] + 0.55 * doll.extents[1])] = _pick(rng, HAIR)
    col[z < base_t + foot_h * 1.2] = (40, 30, 30)
    return _paint(doll, col)


# --------------------------------------------------------------------------
# eraser
# --------------------------------------------------------------------------


@register_generator("eraser")
def generate_eraser(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A rubber eraser: rounded block, optionally with a paper sleeve or a bevelled end.

    Sub-types: plain rounded block (0.5), block with a slightly larger sleeve
    around its middle (0.3), block with one end bevelled (0.2).  Varies:
    aspect (1.45-1.9), size (yaw-averaged width and height factors), edge
    radius, sleeve length and thickness, bevel depth, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    length, width = rectangle_sides_for_mean_width(target_w, uniform(rng, 1.25, 1.65))
    sleeve_t = uniform(rng, 0.0006, 0.001)
    kind = rng.choice(["plain", "sleeve", "bevel"], p=[0.5, 0.3, 0.2])
    if kind == "sleeve":
        width -= 2 * sleeve_t
        hb = height - 2 * sleeve_t
    else:
        hb = height
    r = min(width, hb) * uniform(rng, 0.08, 0.25)
    lo = np.array((-0.5 * length, -0.5 * width, 0.0))
    hi = np.array((0.5 * length, 0.5 * width, hb))
    if kind == "bevel":
        bev = length * uniform(rng, 0.08, 0.2)
        pts = []
        for x in (lo[0] + r, hi[0] - r):
            for y in (lo[1] + r, hi[1] - r):
                for z in (lo[2] + r, hi[2] - r):
                    xx = x - bev if (x > 0 and z > 0.5 * hb) else x
                    pts.append(_sphere_pts((xx, y, z), (r, r, r)))
        body = _hull(np.vstack(pts))
    else:
        body = _rounded_box(lo, hi, r)
    parts = [body]
    if kind == "sleeve":
        body.apply_translation((0, 0, sleeve_t))
        sl = length * uniform(rng, 0.45, 0.7)
        sx0 = uniform(rng, -0.15, 0.15) * (length - sl)
        parts.append(_rounded_box((sx0 - 0.5 * sl, lo[1] - sleeve_t, 0.0), (sx0 + 0.5 * sl, hi[1] + sleeve_t, height),
                                  min(r + sleeve_t, 0.45 * height)))
    eraser = finalize(_union(parts))
    rubber = _pick(rng, [(245, 245, 240), (240, 150, 170), (120, 160, 220), (250, 240, 200)])
    col = _fill(eraser, rubber)
    if kind == "sleeve":
        v = eraser.vertices
        y_out = np.abs(v[:, 1]) > 0.5 * width + 0.3 * sleeve_t
        z_out = (v[:, 2] < 0.7 * sleeve_t) | (v[:, 2] > height - 0.7 * sleeve_t)
        col[y_out | z_out] = _pick(rng, [(40, 80, 160), (200, 40, 40), (30, 30, 30)])
    return _paint(eraser, col)


# --------------------------------------------------------------------------
# eye_glasses
# --------------------------------------------------------------------------

#: Nominal yaw-averaged width of the generator's glasses mixture at scale 1 (calibrated).
_GLASSES_REF_W = 0.150


@register_generator("eye_glasses")
def generate_eye_glasses(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Spectacle frame standing on its rims (no lenses): two rims, a bridge and two temples.

    Rims are superellipse rings (oval to rounded-rectangular) in the xz plane;
    the arched bridge and the temples are tubes.  With probability 0.67 the
    temples are open (running back along +y, splayed, with ear bends down to
    the table), otherwise folded behind the frame.  Realistic dimensions
    (lens 44-54 mm, bridge 15-21 mm, temples 135-150 mm) are scaled by the
    class mean width relative to the mixture's nominal width and by a size
    factor.  Varies: lens shape, size and height, rim width and depth, bridge
    width and arch, temple length, radius, splay and fold, colour.
    """
    k = _mean_h(mean_size) / _GLASSES_REF_W * factor(rng, 0.07)
    lw = uniform(rng, 0.044, 0.054) * k
    lh = uniform(rng, 0.034, 0.048) * k
    rw = uniform(rng, 0.0025, 0.004) * k
    tf = uniform(rng, 0.003, 0.005) * k
    bridge = uniform(rng, 0.015, 0.021) * k
    p = uniform(rng, 2.2, 4.5)
    n = 28
    cx = 0.5 * bridge + rw + 0.5 * lw
    cz = 0.5 * lh + rw
    parts = []
    mids = []
    for sx in (-1, 1):
        outer = _superellipse(0.5 * lw + rw, 0.5 * lh + rw, p, n, sx * cx, cz)
        inner = _superellipse(0.5 * lw, 0.5 * lh, p, n, sx * cx, cz)
        parts.append(_ring_xz(outer, inner, -0.5 * tf, 0.5 * tf))
        mids.append(0.5 * (outer + inner))
    # bridge: arch between the rims' inner sides slightly above centre
    rb = max(0.45 * rw, 0.0012 * k)
    zb = cz + 0.2 * lh
    xb = 0.5 * bridge + 0.6 * rw
    arch = uniform(rng, 0.002, 0.006) * k
    ctrl = np.array([(-xb, zb), (-0.3 * xb, zb + arch), (0.3 * xb, zb + arch), (xb, zb)])
    bpath = bezier(ctrl, 10, include_start=True)
    parts.append(_tube(np.column_stack([bpath[:, 0], np.zeros(len(bpath)), bpath[:, 1]]), rb, nv=6))
    # temples
    lt = uniform(rng, 0.135, 0.15) * k
    r_t = max(0.45 * rw, 0.0013 * k)
    zh = cz + 0.25 * lh
    x_o = cx + 0.5 * lw + 0.5 * rw
    open_ = rng.random() < 0.67
    splay = uniform(rng, 0.0, 0.012) * k
    for i, sx in enumerate((-1, 1)):
        h0 = np.array((sx * (x_o - 0.3 * rw), 0.0, zh))
        h1 = np.array((sx * (x_o + 1.2 * r_t), 0.5 * tf + r_t, zh))
        if open_:
            straight = lt * uniform(rng, 0.62, 0.72)
            yy = np.linspace(h1[1] + 0.004, straight, 8)
            xs = sx * (x_o + 1.2 * r_t + splay * (yy - yy[0]) / (straight - yy[0]))
            run = np.column_stack([xs, yy, np.full(8, zh)])
            drop = zh - r_t
            bend = bezier(np.array([(straight, zh), (straight + 0.4 * (lt - straight), zh),
                                    (lt, zh - 0.4 * drop), (lt, zh - drop)]), 8)
            ear = np.column_stack([np.full(8, xs[-1]), bend[:, 0], bend[:, 1]])
            path = np.vstack([h0, h1, run, ear])
        else:
            yf = 0.5 * tf + r_t + 0.002 * k + i * (2.2 * r_t + 0.001 * k)
            zf = zh - i * 0.0005 * k
            xe = sx * x_o - sx * 0.85 * 2 * x_o
            xs = np.linspace(sx * x_o, xe, 9)
            run = np.column_stack([xs, np.full(9, yf), np.full(9, zf)])
            path = np.vstack([h0, (sx * (x_o + r_t), 0.5 * (h1[1] + yf), zh), run])
        parts.append(_tube(path, r_t, nv=6))
        # end piece joining rim and temple
        parts.append(_capsule(h0, h1, 0.6 * rw + 0.0005 * k))
    glasses = finalize(_union(parts))
    return _paint(glasses, _fill(glasses, _pick(rng, [(20, 20, 20), (90, 60, 40), (150, 150, 160), (120, 30, 40)])))


# --------------------------------------------------------------------------
# globe
# --------------------------------------------------------------------------


@register_generator("globe")
def generate_globe(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Desk globe: sphere on a tilted axis, a meridian arc (half or full ring), post and round base.

    The sphere's axis is tilted 0-25 deg about y; pins along the axis join the
    sphere to the meridian, whose lowest point sits on a vertical post standing
    on a revolved base.  The sphere, ring and base scale together (the sphere
    stays round) so the yaw-averaged width matches; the post length takes up
    the sampled height (correlated with the width factor).  Varies: size, tilt, meridian gap/thickness, half or
    full ring, base radius, thickness and profile, land-mass colouring.
    """
    f = factor(rng)  # sphere and stand scale together (proportions stay realistic)
    target_w = _mean_h(mean_size) * f
    height = mean_size[2] * f * factor(rng, 0.06)
    alpha = math.radians(uniform(rng, 0.0, 25.0))
    gap = uniform(rng, 0.03, 0.07)
    tube_r = uniform(rng, 0.02, 0.035)
    rm = 1.0 + gap + tube_r
    full = rng.random() < 0.3
    # unit-radius top assembly centred at the sphere centre
    ang = np.linspace(0.0, np.pi, 17)
    prof = np.column_stack([np.sin(ang), -np.cos(ang)])
    prof[0, 0] = prof[-1, 0] = 0.0
    sph = revolve(prof, sections=32)
    axis = np.array((math.sin(alpha), 0.0, math.cos(alpha)))
    sph.apply_transform(trimesh.transformations.rotation_matrix(alpha, (0, 1, 0)))
    if full:
        th = 2.0 * np.pi * np.arange(40) / 40
        ring = _tube(np.column_stack([rm * np.sin(th), np.zeros(40), rm * np.cos(th)]), tube_r, nv=8, closed=True)
    else:
        th = np.linspace(alpha, alpha + np.pi, 25)
        ring = _tube(np.column_stack([rm * np.sin(th), np.zeros(25), rm * np.cos(th)]), tube_r, nv=8)
    pins = [_cyl(s * 0.9 * axis, s * (rm + 0.4 * tube_r) * axis, 0.6 * tube_r, 10) for s in (-1, 1)]
    top = _union([sph, ring] + pins)
    s = target_w / mean_yaw_width(top)
    top.apply_scale(s)
    r_base = s * uniform(rng, 0.45, 0.7)
    t_base = s * uniform(rng, 0.05, 0.12)
    post_r = s * tube_r * uniform(rng, 0.8, 1.3)
    z_low = height - (top.bounds[1, 2] + s * rm)  # z of the ring's bottom centre line
    z_low = max(z_low, t_base + 0.003)
    top.apply_translation((0.0, 0.0, z_low + s * rm))
    dome = uniform(rng, 0.2, 0.6)
    base = revolve(np.array([(0.0, 0.0), (r_base, 0.0), (r_base, 0.3 * t_base), (r_base * (1 - 0.5 * dome), t_base),
                             (0.0, t_base + 0.001)]), sections=36)
    post = _cyl((0, 0, 0.5 * t_base), (0, 0, z_low + 0.3 * s * tube_r), post_r, 12)
    globe = _union([top, base, post])
    lo, hi = globe.bounds
    c_world = np.array((-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), z_low + s * rm - lo[2]))
    finalize(globe)
    # colours: sea / land on the sphere, metal elsewhere
    v = globe.vertices
    d = np.linalg.norm(v - c_world, axis=1)
    on_sphere = np.abs(d - s) < 1e-4 * s
    col = _fill(globe, _pick(rng, [(190, 160, 60), (60, 60, 60), (150, 110, 70)]))
    col[on_sphere] = (40, 90, 170)
    nland = int(rng.integers(4, 8))
    dirs = rng.standard_normal((nland, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    radii = rng.uniform(0.3, 0.7, nland)
    u = (v - c_world) / np.maximum(d, 1e-12)[:, None]
    land = np.any(u @ dirs.T > np.cos(radii)[None, :], axis=1)
    col[on_sphere & land] = (70, 140, 60)
    return _paint(globe, col)


# --------------------------------------------------------------------------
# hat
# --------------------------------------------------------------------------


@register_generator("hat")
def generate_hat(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Brimmed hat resting on its brim: hollow crown and a wide brim, one revolved shell.

    The mid-surface runs from the crown top over a rounded shoulder down the
    (tapered) crown wall and out along the brim, which may curl up or droop;
    it is thickened with :func:`shell_profile`, revolved, and made oval.  An
    optional hat band is unioned around the crown base.  Varies: brim width
    share, crown taper and shoulder rounding, brim curl, thickness, oval
    ratio, band presence/height, overall size, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    rt_ = 0.11  # nominal outer radius; _fit_xy rescales
    t = uniform(rng, 0.003, 0.005)
    rc = rt_ * (1.0 - uniform(rng, 0.22, 0.36))
    r_top = rc * uniform(rng, 0.8, 1.0)
    sh = min(r_top, height) * uniform(rng, 0.1, 0.45)  # shoulder rounding
    curl = uniform(rng, -0.35, 0.5) * height * 0.25
    zb = 0.5 * t + max(0.0, -curl)  # brim root mid-surface height
    ht = height - 0.5 * t
    pts = [(0.0, ht), (r_top - sh, ht)]
    a = np.linspace(0.0, 0.5 * np.pi, 6)[1:]
    pts += [(r_top - sh + sh * math.sin(q), ht - sh + sh * math.cos(q)) for q in a]
    f = 0.006
    wall = np.linspace(0.0, 1.0, 6)[1:-1]
    pts += [(r_top + (rc - r_top) * w, ht - sh + (zb + f - (ht - sh)) * w) for w in wall]
    pts += [(rc, zb + f), (rc + 0.4 * f, zb + 0.3 * f)]
    bx = np.linspace(0.0, 1.0, 7)[1:]
    pts += [(rc + f + (rt_ - 0.5 * t - rc - f) * u, zb + curl * u**2) for u in bx]
    mid = np.array(pts)
    prof = shell_profile(mid, t)
    hat_shell = revolve(prof, sections=40)
    parts = [hat_shell]
    band = rng.random() < 0.6
    band_h = uniform(rng, 0.15, 0.3) * (ht - zb)
    if band:
        z0 = zb + f
        rr0 = rc + (r_top - rc) * (band_h / (ht - sh - zb))
        bp = np.array([(0.0, z0), (rc - 0.002, z0), (rc + 0.0025, z0), (rr0 + 0.0025, z0 + band_h), (rr0 - 0.002, z0 + band_h),
                       (0.0, z0 + band_h)])
        ring = revolve(bp, sections=40)
        inner = revolve(np.array([(0.0, z0 - 0.01), (rc - 0.5 * t - 0.0005, z0 - 0.01), (rr0 - 0.5 * t - 0.0005, z0 + band_h + 0.01),
                                  (0.0, z0 + band_h + 0.01)]), sections=40)
        parts = [_difference([_union([hat_shell, ring]), inner])]
    hat = parts[0]
    hat.apply_transform(np.diag([uniform(rng, 0.84, 0.95), 1.0, 1.0, 1.0]))
    finalize(hat)
    _fit_xy(hat, target_w)
    finalize(hat)
    col = _fill(hat, _pick(rng, FABRIC + [(210, 190, 140)]))
    if band:
        v = hat.vertices
        zmin = hat.bounds[0, 2]
        bandz = (v[:, 2] > zb + f - 0.5 * t - 1e-4 + (zmin - 0.0)) & (v[:, 2] < zb + f + band_h + 1e-4)
        col[bandz] = _pick(rng, [(20, 20, 20), (120, 30, 30), (230, 230, 220)])
    return _paint(hat, col)


# --------------------------------------------------------------------------
# mirror
# --------------------------------------------------------------------------


@register_generator("mirror")
def generate_mirror(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Standing table mirror: framed glass facing -y on a stand.

    Sub-types: pivot mirror (round/oval frame held at its sides by two posts
    of a yoke on an oval foot), stem mirror (frame on a single post and a round
    base) and easel mirror (rounded-rectangle frame leaning back 8-18 deg on a
    rear kick-stand).  The glass is a shallow recess in the frame's front.
    Varies: sub-type, frame shape (superellipse exponent), size and aspect,
    frame depth and rim width, post/base sizes, lean angle, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    kind = rng.choice(["pivot", "stem", "easel"], p=[0.4, 0.35, 0.25])
    fw = 0.12  # nominal frame width; _fit_xy rescales
    tf = uniform(rng, 0.01, 0.018)
    rim = uniform(rng, 0.006, 0.012)
    rec = uniform(rng, 0.0015, 0.003)
    parts = []
    if kind == "easel":
        p = uniform(rng, 4.0, 8.0)
        lean = math.radians(uniform(rng, 8.0, 18.0))
        fh = (height - 0.5 * tf * math.sin(lean)) / math.cos(lean)
        fw = fh * uniform(rng, 0.6, 0.85)
        zc = 0.5 * fh
    else:
        p = 2.0 if rng.random() < 0.6 else uniform(rng, 2.5, 4.0)
        fh = fw * uniform(rng, 1.0, 1.35)
        zc = height - 0.5 * fh
    n = 40
    outer = _superellipse(0.5 * fw, 0.5 * fh, p, n, 0.0, zc)
    inner = _superellipse(0.5 * fw - rim, 0.5 * fh - rim, p, n, 0.0, zc)
    frame = _hull(np.vstack([np.column_stack([outer[:, 0], np.full(n, y), outer[:, 1]]) for y in (-0.5 * tf, 0.5 * tf)]))
    glass = _hull(np.vstack([np.column_stack([inner[:, 0], np.full(n, y), inner[:, 1]]) for y in (-0.5 * tf - 0.01, -0.5 * tf + rec)]))
    frame = _difference([frame, glass])
    post_r = uniform(rng, 0.004, 0.007)
    if kind == "pivot":
        gap = uniform(rng, 0.004, 0.01)
        xp = 0.5 * fw + gap + post_r
        tb = uniform(rng, 0.008, 0.015)
        depth = uniform(rng, 0.05, 0.08)
        base = _hull(np.vstack([_sphere_pts((sx * xp, 0.0, z), (0.5 * depth, 0.5 * depth, 0.0)) for sx in (-1, 1) for z in (0.0, tb)]))
        parts += [base]
        for sx in (-1, 1):
            parts.append(_cyl((sx * xp, 0.0, 0.5 * tb), (sx * xp, 0.0, zc + 1.5 * post_r), post_r, 12))
            parts.append(_cyl((sx * (xp + 0.5 * post_r), 0.0, zc), (sx * (0.5 * fw - 0.5 * rim), 0.0, zc), 0.7 * post_r, 10))
    elif kind == "stem":
        tb = uniform(rng, 0.008, 0.015)
        rb = fw * uniform(rng, 0.3, 0.45)
        parts.append(revolve(np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.5 * tb), (0.7 * rb, tb), (0.0, tb + 0.001)]), sections=32))
        parts.append(_cyl((0, 0, 0.5 * tb), (0, 0, zc - 0.5 * fh + 0.6 * rim), post_r * 1.3, 12))
    else:
        # lean back (top towards +y) about the bottom edge, then a kick-stand behind
        frame.apply_transform(trimesh.transformations.rotation_matrix(-lean, (1, 0, 0), point=(0, 0.5 * tf, 0)))
        lo_z = frame.bounds[0, 2]
        frame.apply_translation((0, 0, -lo_z))
        sw = fw * uniform(rng, 0.15, 0.3)
        zt = 0.6 * fh * math.cos(lean)
        yt = 0.5 * tf + 0.6 * fh * math.sin(lean) - 0.002
        reach = uniform(rng, 0.05, 0.08)
        st = 0.004
        kp = []
        for x in (-0.5 * sw, 0.5 * sw):
            kp += [(x, yt, zt), (x, yt - st, zt), (x, yt + reach, 0.0), (x, yt + reach - st * 1.5, 0.0)]
        parts.append(_hull(kp))
    parts.insert(0, frame)
    mirror = finalize(_union(parts))
    _fit_xy(mirror, target_w)
    finalize(mirror)
    col = _fill(mirror, _pick(rng, [(200, 170, 80), (30, 30, 30), (230, 230, 230), (150, 100, 60)]))
    return _paint(mirror, col)


# --------------------------------------------------------------------------
# notebook
# --------------------------------------------------------------------------


@register_generator("notebook")
def generate_notebook(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed notebook lying flat: page block with covers, spiral rings or an elastic band.

    Sub-types: spiral-bound (0.5; partial wire rings loop around the -x edge
    through the block), hardcover with an elastic closure band (0.25), plain
    (0.25).  Varies: aspect (1.3-1.45), size (yaw-averaged width factor),
    thickness (height factor), corner radius, ring pitch and wire radius,
    band position, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    length, width = rectangle_sides_for_mean_width(target_w, uniform(rng, 1.3, 1.45))
    kind = rng.choice(["spiral", "band", "plain"], p=[0.5, 0.25, 0.25])
    rc = uniform(rng, 0.001, 0.008)
    parts = []
    if kind == "spiral":
        wire = uniform(rng, 0.0006, 0.001)
        delta = uniform(rng, 0.0015, 0.003)
        t = height - 2 * (delta + wire)
        rho = 0.5 * t + delta
        inset = uniform(rng, 0.004, 0.007)
        # block along y = length, x = width; spiral edge at x = -width/2 (rings outside it)
        bw = width - (rho - inset + wire)
        block = _rounded_rect_prism(bw, length, rc, 0.0, t)
        block.apply_translation((0.5 * (width - bw), 0.0, 0.0))
        x_edge = 0.5 * width - bw
        xc = x_edge + inset - rho  # ring centre: the ring passes through the hole at x_edge + inset
        parts.append(block)
        pitch = uniform(rng, 0.008, 0.012)
        nring = max(int((length - 0.02) / pitch), 3)
        ys = (np.arange(nring) - 0.5 * (nring - 1)) * pitch
        phi = 2.0 * np.pi * np.arange(12) / 12
        for y in ys:
            # closed wire loop; its inner arc runs through the block near the edge
            path = np.column_stack([xc + rho * np.cos(phi), np.full(12, y), 0.5 * t + rho * np.sin(phi)])
            parts.append(_tube(path, wire, nv=5, closed=True))
        z_lo = -(delta + wire)
    else:
        t = height
        block = _rounded_rect_prism(width, length, rc, 0.0, t)
        parts.append(block)
        z_lo = 0.0
        if kind == "band":
            bt = 0.0008
            xb = 0.5 * width - width * uniform(rng, 0.1, 0.2)
            bwid = uniform(rng, 0.004, 0.007)
            t = height - 2 * bt
            block = _rounded_rect_prism(width, length, rc, 0.0, t)
            outer = box((xb - 0.5 * bwid, -0.5 * length - bt, -bt), (xb + 0.5 * bwid, 0.5 * length + bt, t + bt))
            cut = box((xb - bwid, -0.5 * length + 0.0003, 0.0003), (xb + bwid, 0.5 * length - 0.0003, t - 0.0003))
            parts = [block, _difference([outer, cut])]
    nb = finalize(_union(parts))
    cover = _pick(rng, FABRIC)
    col = _fill(nb, cover)
    v = nb.vertices
    if kind == "spiral":
        x_in = v[:, 0] < nb.bounds[0, 0] + (rho + wire - inset) * 1.02
        z_out = (v[:, 2] < -z_lo - 1e-6) | (v[:, 2] > -z_lo + t + 1e-6)
        col[x_in | z_out] = (180, 180, 190)
    elif kind == "band":
        col[(v[:, 2] < bt - 1e-6) | (v[:, 2] > t + bt + 1e-6) | (np.abs(v[:, 1]) > 0.5 * length + 1e-6)] = (20, 20, 20)
    return _paint(nb, col)


# --------------------------------------------------------------------------
# pencil
# --------------------------------------------------------------------------


@register_generator("pencil")
def generate_pencil(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A wooden pencil lying flat along x (a rod, not a holder cup: TO-Scene's widths fit a lying pencil).

    Hexagonal (resting on a flat, sharpened as the intersection of the hex
    prism and a cone, 0.65) or round body; graphite tip; with probability 0.6
    a round metal ferrule and eraser at the back end.  Varies: length (from
    the yaw-averaged width factor), diameter (7-8 mm, jumbo 9.5-11 mm with
    probability 0.2), cone length, lead size, ferrule/eraser lengths, colours.
    Height: a real pencil is 7-11 mm tall; TO-Scene's 19 mm mean is not
    reproduced.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    jumbo = rng.random() < 0.2
    d = uniform(rng, 0.0095, 0.011) if jumbo else uniform(rng, 0.0069, 0.008)
    length = target_w * math.pi / 2.0 - d  # yaw-averaged width of a thin rod of length L: 2 (L + d) / pi
    hexa = rng.random() < 0.65
    R = d / math.cos(math.pi / 6) / 2.0 if hexa else 0.5 * d  # circumradius
    cone = d * uniform(rng, 2.0, 3.0)
    r_lead = uniform(rng, 0.0009, 0.0014) * (1.4 if jumbo else 1.0)
    tip = r_lead * uniform(rng, 0.05, 0.3)
    eraser = rng.random() < 0.6
    fer_l = uniform(rng, 0.008, 0.012) if eraser else 0.0
    er_l = uniform(rng, 0.005, 0.009) if eraser else 0.0
    body_end = length - fer_l - er_l
    # along z: tip at z = 0
    lead_h = cone * r_lead / R
    sharp = revolve(np.array([(0.0, 0.0), (tip, 0.0), (1.15 * R, cone * 1.15 - 0.0), (1.15 * R, body_end), (0.0, body_end)]),
                    sections=24)
    if hexa:
        prism = revolve(np.array([(0.0, 0.0), (R, 0.0), (R, body_end), (0.0, body_end)]), sections=6)
        wood = _flip_degenerate(clean(trimesh.boolean.intersection([sharp, prism], engine="manifold", check_volume=False)))
    else:
        wood = revolve(np.array([(0.0, 0.0), (tip, 0.0), (R, cone), (R, body_end), (0.0, body_end)]), sections=16)
    parts = [wood]
    if eraser:
        rf = 0.5 * d * 0.99
        parts.append(revolve(np.array([(0.0, body_end - 0.001), (rf, body_end - 0.001), (rf, body_end + fer_l),
                                       (0.0, body_end + fer_l)]), sections=16))
        re = rf * 0.93
        a = np.linspace(0.0, 0.5 * np.pi, 4)[1:]
        rnd = re * 0.35
        er = [(0.0, body_end + fer_l - 0.001), (re, body_end + fer_l - 0.001), (re, length - rnd)]
        er += [(re - rnd + rnd * math.cos(q), length - rnd + rnd * math.sin(q)) for q in a]
        er[-1] = (0.0, length)
        er.insert(-1, (re - rnd, length))
        parts.append(revolve(_dedupe(np.array(er)), sections=16))
    pencil = clean(_union(parts))
    # rotate so a hex flat faces down, then lay the axis along +x
    pencil.apply_transform(_rot_z(math.pi / 6 if hexa else 0.0))
    pencil.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, (0, 1, 0)))
    finalize(pencil)
    v = pencil.vertices
    tipd = v[:, 0] - pencil.bounds[0, 0]  # distance from the tip (the tip is at -x)
    xs = pencil.bounds[1, 0] - v[:, 0]  # distance from the back end
    body = _pick(rng, [(240, 200, 40), (200, 40, 40), (40, 90, 160), (30, 30, 30), (60, 140, 60)])
    col = _fill(pencil, body)
    r_axis = np.hypot(v[:, 1], v[:, 2] - 0.5 * pencil.extents[2])
    col[(tipd < cone) & (r_axis < 0.999 * 0.5 * d)] = (225, 190, 140)
    col[tipd < lead_h * 1.05] = (50, 50, 50)
    if eraser:
        col[xs < fer_l + er_l + 1e-6] = (190, 190, 190)
        col[xs < er_l - 1e-6] = (240, 140, 150)
    return _paint(pencil, col)


def _rot_z(a: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(a, (0, 0, 1))


# --------------------------------------------------------------------------
# plant
# --------------------------------------------------------------------------


@register_generator("plant")
def generate_plant(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Potted plant: revolved pot (optional lip) with a recessed soil surface, stems and leaves.

    Sub-types: leafy plant (4-8 curved tapering stems each ending in a leaf,
    some with a second leaf), rosette (8-12 leaves radiating from the soil)
    and upright blades (6-10 tall narrow leaves, snake-plant style).  Leaves
    are thin ellipsoids whose bases overlap their stems / the soil, so the
    whole plant is one solid.  The footprint is scaled to the yaw-averaged
    width, heights come from the height factor.  Varies: sub-type, pot height
    share, taper, lip, soil depth, stem/leaf counts, directions, curvature and
    sizes, pot colour.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    kind = rng.choice(["leafy", "rosette", "blades"], p=[0.5, 0.2, 0.3])
    hp = height * (uniform(rng, 0.3, 0.42) if kind != "rosette" else uniform(rng, 0.45, 0.6))
    rp = 0.05  # nominal pot radius; the plant spreads ~2x beyond it; _fit_xy rescales
    rb = rp * uniform(rng, 0.65, 0.85)
    wall = uniform(rng, 0.004, 0.007)
    soil_d = uniform(rng, 0.006, 0.015)
    z_soil = hp - soil_d
    prof = [(0.0, 0.0), (rb, 0.0), (rb, 0.003)]
    lip = rng.random() < 0.6
    if lip:
        lh = hp * uniform(rng, 0.12, 0.2)
        lw = uniform(rng, 0.003, 0.007)
        r_lb = rb + (rp - rb) * (hp - lh) / hp
        prof += [(r_lb, hp - lh), (r_lb + lw, hp - lh), (rp + lw, hp)]
    else:
        prof += [(rp, hp)]
    prof += [(rp - wall, hp), (rp - wall - (rp - rb) * soil_d / hp, z_soil), (0.0, z_soil)]
    pot = revolve(np.array(prof), sections=32)
    r_soil = rp - wall - (rp - rb) * soil_d / hp
    parts = [pot]
    h_fol = height - z_soil
    thick = uniform(rng, 0.0012, 0.002)

    def leaf(base, direction, ll, lw):
        dvec = np.asarray(direction, dtype=np.float64)
        dvec /= np.linalg.norm(dvec)
        side = np.cross(dvec, (0.0, 0.0, 1.0))
        if np.linalg.norm(side) < 1e-6:
            side = np.array((1.0, 0.0, 0.0))
        side /= np.linalg.norm(side)
        nrm = np.cross(dvec, side)
        rot = np.column_stack([dvec, side, nrm])
        return _ellipsoid(np.asarray(base) + 0.45 * ll * dvec, (0.5 * ll, 0.5 * lw, thick), rot)

    if kind == "leafy":
        ns = int(rng.integers(4, 9))
        az0 = uniform(rng, 0.0, 2 * np.pi)
        for i in range(ns):
            az = az0 + 2 * np.pi * i / ns + uniform(rng, -0.3, 0.3)
            reach = rp * uniform(rng, 0.5, 1.1)
            top = uniform(rng, 0.45, 0.85) * h_fol
            u = np.array((math.cos(az), math.sin(az), 0.0))
            start = np.array((0.0, 0.0, z_soil - 0.004)) + 0.3 * r_soil * u * uniform(rng, 0.25, 1.0)
            end = np.array((0.0, 0.0, z_soil + top)) + reach * u
            ctrl = np.array([start, start + (0, 0, 0.5 * top), end - 0.3 * reach * u, end])
            tpar = np.linspace(0.0, 1.0, 8)[:, None]
            path = ((1 - tpar) ** 3 * ctrl[0] + 3 * (1 - tpar) ** 2 * tpar * ctrl[1]
                    + 3 * (1 - tpar) * tpar**2 * ctrl[2] + tpar**3 * ctrl[3])
            sr = uniform(rng, 0.0015, 0.0025)
            parts.append(_tube(path, np.linspace(sr, 0.7 * sr, 8), nv=5))
            ll = h_fol * uniform(rng, 0.25, 0.4)
            ldir = u * uniform(rng, 0.6, 1.2) + np.array((0, 0, uniform(rng, -0.2, 0.5)))
            parts.append(leaf(end - 0.002 * u, ldir, ll, ll * uniform(rng, 0.35, 0.55)))
            if rng.random() < 0.5:
                mid_pt = path[4]
                side = np.cross(u, (0, 0, 1))
                sgn = 1.0 if rng.random() < 0.5 else -1.0
                d2 = 0.7 * side * sgn + 0.4 * u + np.array((0, 0, 0.3))
                parts.append(leaf(mid_pt, d2, 0.7 * ll, 0.7 * ll * 0.45))
    elif kind == "rosette":
        nl = int(rng.integers(8, 13))
        for i in range(nl):
            az = 2 * np.pi * i / nl + uniform(rng, -0.2, 0.2)
            u = np.array((math.cos(az), math.sin(az), 0.0))
            elev = uniform(rng, 0.35, 1.2)
            dvec = u * math.cos(elev) + np.array((0, 0, math.sin(elev)))
            ll = max(h_fol * uniform(rng, 0.8, 1.05) / max(math.sin(elev), 0.5), rp * 1.2)
            ll = min(ll, h_fol / max(0.9 * math.sin(elev), 0.1))
            parts.append(leaf(np.array((0.0, 0.0, z_soil - 0.003)) + 0.2 * r_soil * u, dvec, ll, ll * uniform(rng, 0.25, 0.4)))
    else:
        nl = int(rng.integers(6, 11))
        for _ in range(nl):
            az = uniform(rng, 0.0, 2 * np.pi)
            u = np.array((math.cos(az), math.sin(az), 0.0))
            tilt = uniform(rng, 0.15, 0.5)
            dvec = u * math.sin(tilt) + np.array((0, 0, math.cos(tilt)))
            ll = h_fol * uniform(rng, 0.75, 1.0) / math.cos(tilt)
            b = np.array((0.0, 0.0, z_soil - 0.01)) + 0.5 * r_soil * uniform(rng, 0.0, 1.0) * u
            parts.append(leaf(b, dvec, ll * 1.05, ll * uniform(rng, 0.1, 0.18)))
    plant = finalize(_union(parts))
    # keep the requested height (leaf tips may overshoot or undershoot a little)
    s_xy = _fit_xy(plant, target_w)
    finalize(plant)
    v = plant.vertices
    r = np.hypot(v[:, 0], v[:, 1]) / s_xy
    col = np.tile(np.array(GREEN, dtype=np.uint8), (len(v), 1))
    potc = _pick(rng, [(190, 95, 60), (230, 230, 225), (60, 60, 70), (140, 160, 180)])
    on_pot = (v[:, 2] <= hp + 1e-6) & (r >= r_soil - 1e-4)
    col[on_pot] = potc
    col[v[:, 2] < z_soil - 1e-6] = potc
    col[np.abs(v[:, 2] - z_soil) < 1e-6] = (80, 55, 35)
    return _paint(plant, col)


# --------------------------------------------------------------------------
# ruler
# --------------------------------------------------------------------------


@register_generator("ruler")
def generate_ruler(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A ruler lying along x: flat bevelled bar, triangular scale rule, or safety ruler.

    Sub-types: flat ruler (0.3; 2-4 mm with a bevelled reading edge, optional
    hanging hole), triangular architect's scale (0.45; equilateral section
    with truncated edges, 19-25 mm faces) and safety ruler (0.25; thin plate
    with a raised finger-guard ridge).  The mixture's mean height is close to
    TO-Scene's 14 mm.  Varies: sub-type, length (yaw-averaged width factor),
    width, thickness, bevel, ridge size, hole, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    kind = rng.choice(["flat", "triangle", "safety"], p=[0.2, 0.55, 0.25])
    if kind == "flat":
        w = uniform(rng, 0.025, 0.04)
        t = uniform(rng, 0.002, 0.004)
        bev = w * uniform(rng, 0.1, 0.25)
        sec = [(-0.5 * w, 0.0), (0.5 * w, 0.0), (0.5 * w, 0.35 * t), (0.5 * w - bev, t), (-0.5 * w, t)]
    elif kind == "triangle":
        s = uniform(rng, 0.019, 0.025)
        w = s
        h = s * math.sqrt(3) / 2
        c = s * uniform(rng, 0.06, 0.12)  # truncation of each edge
        sec = [(-0.5 * s + c, 0.0), (0.5 * s - c, 0.0), (0.5 * s - 0.5 * c, c * 0.866), (0.5 * c, h - c * 0.866),
               (-0.5 * c, h - c * 0.866), (-0.5 * s + 0.5 * c, c * 0.866)]
    else:
        w = uniform(rng, 0.03, 0.045)
        t = uniform(rng, 0.0015, 0.0025)
        rh = uniform(rng, 0.01, 0.016)
        rwid = w * uniform(rng, 0.25, 0.4)
        sec = None
    length = target_w * math.pi / 2.0 - w
    if sec is not None:
        pts = [(x, y, z) for x in (-0.5 * length, 0.5 * length) for (y, z) in sec]
        ruler = _hull(pts)
        if kind == "flat" and rng.random() < 0.5:
            hr = uniform(rng, 0.002, 0.004)
            xh = 0.5 * length - 0.012
            ruler = _difference([ruler, _cyl((xh, 0.0, -0.01), (xh, 0.0, 0.02), hr, 12)])
    else:
        plate = box((-0.5 * length, -0.5 * w, 0.0), (0.5 * length, 0.5 * w, t))
        ry = uniform(rng, -0.1, 0.1) * w
        rl = length * uniform(rng, 0.96, 1.0)
        rp = [(x, ry + sy * 0.5 * rwid * (1.0 if z < 0.1 * rh else 0.45), z)
              for x in (-0.5 * rl, 0.5 * rl) for sy in (-1, 1) for z in (t - 0.0005, rh)]
        ruler = _union([plate, _hull(rp)])
    ruler = finalize(ruler)
    return _paint(ruler, _fill(ruler, _pick(rng, [(230, 230, 235), (200, 170, 110), (180, 180, 190), (240, 220, 60)])))
