"""Procedural generators: electronics classes.

camera, clock, keyboard, display, earphone, lamp, laptop, microphone, printer,
remote_control, phone, alarm, calculator, charger, radio.

Every generator first builds its object at realistic nominal proportions (in
metres, z up, front facing -y), unions the parts into one watertight solid
(manifold booleans), paints per-part vertex colours by a geometric rule and
then scales it (:func:`_fit`) so that its *yaw-averaged* footprint width
(convex-hull perimeter / pi, see :mod:`scene_gen.assets.sizing`) is
``mean(dx, dy) * factor(rng)`` and its height ``dz * factor(rng)``; the laptop
is scaled uniformly (geometric mean of the two) so its lid angle is kept.  A few elongated
classes carry a small width multiplier (``w_mult`` 1-2 %) that balances the errors of the larger
and smaller yaw-randomised horizontal extents against the dataset's sorted mean size.
Classes with sub-types of very different real size (earbud case vs
headphones, power bank vs plug) give each sub-type a relative size whose
probability-weighted mean is one.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from manifold3d import Manifold, Mesh, OpType

from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, clean, factor, finalize, revolve, shell_profile, uniform
from scene_gen.assets.sizing import mean_yaw_width

# --------------------------------------------------------------------------
# helpers (module-local)
# --------------------------------------------------------------------------

_BOX_V = np.array(
    [[0, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 1], [1, 0, 0], [1, 0, 1], [1, 1, 0], [1, 1, 1]], dtype=np.float64
)
_BOX_F = np.array(
    [[1, 3, 0], [4, 1, 0], [0, 3, 2], [2, 4, 0], [1, 7, 3], [5, 1, 4],
     [5, 7, 1], [3, 7, 2], [6, 4, 2], [2, 7, 6], [6, 5, 4], [7, 5, 6]], dtype=np.int64
)

BLACK = (28, 28, 30)
DARK = (55, 57, 62)
GREY = (120, 122, 128)
SILVER = (188, 190, 194)
WHITE = (232, 232, 228)
SCREEN = (18, 22, 30)
BODY_COLOURS = (BLACK, DARK, GREY, SILVER, WHITE)


def _pick(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]


def _boxes(lo, hi) -> trimesh.Trimesh:
    """K axis-aligned 12-face boxes ``lo[k] .. hi[k]`` as one mesh (disjoint boxes -> valid manifold input)."""
    lo = np.atleast_2d(np.asarray(lo, dtype=np.float64))
    hi = np.atleast_2d(np.asarray(hi, dtype=np.float64))
    k = len(lo)
    verts = lo[:, None, :] + _BOX_V[None, :, :] * (hi - lo)[:, None, :]
    faces = _BOX_F[None, :, :] + 8 * np.arange(k)[:, None, None]
    return trimesh.Trimesh(vertices=verts.reshape(-1, 3), faces=faces.reshape(-1, 3), process=False)


def _box(lo, hi) -> trimesh.Trimesh:
    return _boxes([lo], [hi])


def _rrect(w: float, ln: float, r: float, n: int = 3) -> np.ndarray:
    """Counter-clockwise rounded rectangle ``w`` (x) by ``ln`` (y) centred at 0, corner radius ``r``."""
    r = float(np.clip(r, 1e-4, 0.499 * min(w, ln)))
    cx, cy = 0.5 * w - r, 0.5 * ln - r
    pts = []
    for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        a = 0.5 * np.pi * (k + np.linspace(0.0, 1.0, n + 1))
        pts.append(np.column_stack([sx * cx + r * np.cos(a), sy * cy + r * np.sin(a)]))
    return np.vstack(pts)


def _loft(rings: np.ndarray) -> trimesh.Trimesh:
    """Closed solid through ``rings`` (K, M, 3): each ring convex and counter-clockwise seen from
    the direction of travel, capped by centre fans at both ends."""
    rings = np.asarray(rings, dtype=np.float64)
    k, m, _ = rings.shape
    c0 = rings[0].mean(axis=0)
    c1 = rings[-1].mean(axis=0)
    verts = np.vstack([rings.reshape(-1, 3), c0, c1])
    i0, i1 = k * m, k * m + 1
    j = np.arange(m)
    j1 = (j + 1) % m
    faces = []
    for r in range(k - 1):
        a, b = r * m + j, r * m + j1
        c, d = (r + 1) * m + j1, (r + 1) * m + j
        faces.append(np.column_stack([a, b, c]))
        faces.append(np.column_stack([a, c, d]))
    faces.append(np.column_stack([np.full(m, i0), j1, j]))
    last = (k - 1) * m
    faces.append(np.column_stack([np.full(m, i1), last + j, last + j1]))
    mesh = trimesh.Trimesh(vertices=verts, faces=np.vstack(faces), process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _rbox(w, ln, h, r=0.0, bevel=0.0, center=(0.0, 0.0), z0=0.0, n=3, steps=2, bottom=True, slope=0.0):
    """Rounded box: ``w`` x ``ln`` footprint with corner radius ``r`` from ``z0`` to ``z0 + h``; the top
    (and, if ``bottom``, the bottom) edges are rounded by ``bevel``.  ``slope`` raises the top
    linearly towards +y (a wedge: top height ``h + slope * (y - y_min)``)."""
    bevel = float(min(bevel, 0.45 * h, 0.45 * min(w, ln)))
    r = max(r, bevel + 5e-4)
    prof = []  # (inset, z)
    phi = np.linspace(0.0, 0.5 * np.pi, steps + 2)
    if bevel > 0 and bottom:
        prof += [(bevel * (1 - np.sin(p)), bevel * (1 - np.cos(p))) for p in phi[:-1]]
    else:
        prof.append((0.0, 0.0))
    if bevel > 0:
        prof += [(bevel * (1 - np.cos(p)), h - bevel + bevel * np.sin(p)) for p in phi]
    else:
        prof.append((0.0, h))
    rings = []
    for inset, z in prof:
        p = _rrect(w - 2 * inset, ln - 2 * inset, r - inset, n)
        zz = np.full(len(p), z)
        if slope:
            zz = zz + slope * (p[:, 1] + 0.5 * ln) * (z / h)
        rings.append(np.column_stack([p[:, 0] + center[0], p[:, 1] + center[1], zz + z0]))
    return _loft(np.array(rings))


def _frustum(w0, l0, w1, l1, z0, z1, r0, r1, center=(0.0, 0.0), n=3):
    """Rounded-rectangle frustum from a ``w0 x l0`` ring at ``z0`` to a ``w1 x l1`` ring at ``z1``."""
    a = _rrect(w0, l0, r0, n)
    b = _rrect(w1, l1, r1, n)
    rings = [np.column_stack([a + center, np.full(len(a), z0)]), np.column_stack([b + center, np.full(len(b), z1)])]
    return _loft(np.array(rings))


def _cyl(r, z0, z1, sections=16, r_top=None):
    """Cylinder (or cone frustum) about the z axis."""
    r_top = r if r_top is None else r_top
    return revolve(np.array([(0.0, z0), (r, z0), (r_top, z1), (0.0, z1)]), sections)


_TO_AXIS = {
    "z": np.eye(4),
    "-y": trimesh.transformations.rotation_matrix(0.5 * np.pi, (1, 0, 0)),
    "y": trimesh.transformations.rotation_matrix(-0.5 * np.pi, (1, 0, 0)),
    "x": trimesh.transformations.rotation_matrix(0.5 * np.pi, (0, 1, 0)),
    "-x": trimesh.transformations.rotation_matrix(-0.5 * np.pi, (0, 1, 0)),
}


def _place(mesh: trimesh.Trimesh, axis: str = "z", at=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Rotate a z-axis part so its axis points along ``axis`` and translate it by ``at``."""
    mesh.apply_transform(_TO_AXIS[axis])
    mesh.apply_translation(at)
    return mesh


def _rod(p0, p1, r, sections=12):
    """Cylinder of radius ``r`` from point ``p0`` to ``p1``."""
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    d = p1 - p0
    length = float(np.linalg.norm(d))
    m = _cyl(r, 0.0, length, sections)
    m.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], d / length))
    m.apply_translation(p0)
    return m


def _ball(c, r, sub=1):
    m = trimesh.creation.icosphere(subdivisions=sub, radius=r)
    m.apply_translation(c)
    return m


def _sweep(path: np.ndarray, section: np.ndarray, up) -> trimesh.Trimesh:
    """Sweep a convex counter-clockwise ``(u, v)`` section along a planar ``path`` (N, 3); ``v`` is
    along ``up`` (normal of the path plane) and ``u = up x tangent``.  Ends are capped."""
    path = np.asarray(path, dtype=np.float64)
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    tan = np.gradient(path, axis=0)
    tan /= np.linalg.norm(tan, axis=1)[:, None]
    u = np.cross(up[None, :], tan)
    u /= np.linalg.norm(u, axis=1)[:, None]
    rings = path[:, None, :] + section[None, :, :1] * u[:, None, :] + section[None, :, 1:2] * up[None, None, :]
    return _loft(rings)


# Booleans use the manifold engine (manifold3d, as trimesh.boolean(engine="manifold") does) but stay
# lazy: _union/_cut return Manifold CSG nodes, evaluated once per object in _solid().


def _man(part) -> Manifold:
    if isinstance(part, Manifold):
        return part
    return Manifold(mesh=Mesh(vert_properties=np.asarray(part.vertices, dtype=np.float32),
                              tri_verts=np.asarray(part.faces, dtype=np.uint32)))


def _union(parts) -> Manifold:
    parts = [_man(p) for p in parts if p is not None]
    return parts[0] if len(parts) == 1 else Manifold.batch_boolean(parts, OpType.Add)


def _cut(solid, cutters) -> Manifold:
    cutters = [c for c in cutters if c is not None]
    if not cutters:
        return _man(solid)
    return _man(solid) - _union(cutters)


def _xf(part, matrix):
    """Apply a 4x4 transform to a trimesh (in place) or a Manifold (returns the new node)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    if isinstance(part, Manifold):
        return part.transform(matrix[:3, :4])
    return part.apply_transform(matrix)


def _solid(part) -> trimesh.Trimesh:
    if isinstance(part, trimesh.Trimesh):
        return part
    out = part.to_mesh()
    return trimesh.Trimesh(vertices=out.vert_properties[:, :3], faces=out.tri_verts, process=False)


def _paint(v: np.ndarray, base, rules) -> np.ndarray:
    """(V, 4) uint8 colours: ``base`` everywhere, then each ``(mask, rgb)`` of ``rules`` in order."""
    col = np.empty((len(v), 4), dtype=np.uint8)
    col[:, :3] = base
    col[:, 3] = 255
    for mask, rgb in rules:
        col[mask, :3] = rgb
    return col


def _fit(mesh, rng, mean_size, paint=None, rigid=False, w_mult=1.0, h_mult=1.0, meta=None):
    """Clean, paint (``paint(vertices) -> (V, 4)`` in the build frame), scale to the sampled
    yaw-averaged width / height (see module docstring) and finalize."""
    mesh = clean(_solid(mesh))
    if not np.all(mesh.area_faces > 1e-14):
        mesh = _simplify(mesh)
    colors = paint(np.asarray(mesh.vertices)) if paint is not None else None
    width = mean_yaw_width(mesh)
    height = float(mesh.extents[2])
    target_w = 0.5 * (mean_size[0] + mean_size[1]) * w_mult * factor(rng)
    target_h = mean_size[2] * h_mult * factor(rng)
    sxy, sz = target_w / width, target_h / height
    if rigid:
        sxy = sz = math.sqrt(sxy * sz)
    mesh.apply_transform(np.diag([sxy, sxy, sz, 1.0]))
    mesh = finalize(mesh)
    v = np.array(mesh.vertices)
    v[:, 2] -= v[:, 2].min()  # exactly 0 (the homogeneous translation can leave ~1e-17)
    mesh.vertices = v
    if colors is not None:
        mesh.visual.vertex_colors = colors
    if meta:
        mesh.metadata.update(meta)
    return mesh


def _simplify(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Collapse the (rare) sliver triangles a boolean left behind (manifold simplify, 1 um)."""
    out = _man(mesh).simplify(1e-6).to_mesh()
    fixed = clean(trimesh.Trimesh(vertices=out.vert_properties, faces=out.tri_verts, process=False))
    if fixed.is_watertight and fixed.is_winding_consistent and len(fixed.faces) > 0:
        return fixed
    return mesh


def _variant(rng, table):
    """Pick a sub-type from ``table`` = [(prob, width_rel, height_rel), ...]; returns
    ``(index, w_mult, h_mult)`` with multipliers normalised to a probability-weighted mean of 1."""
    p = np.array([t[0] for t in table], dtype=np.float64)
    p /= p.sum()
    w = np.array([t[1] for t in table], dtype=np.float64)
    h = np.array([t[2] for t in table], dtype=np.float64)
    i = int(rng.choice(len(table), p=p))
    return i, float(w[i] / (p @ w)), float(h[i] / (p @ h))


def _key_grid(rows, x0, x1, y0, pitch_y, gap, z_lo, z_hi_fn, row_pitch=None):
    """Boxes of a keyboard layout.  ``rows`` front to back, each a list of key widths in units;
    each row spans ``x0 .. x1``.  Returns (lo, hi) arrays; key tops at ``z_hi_fn(y_back)``."""
    lo, hi = [], []
    y = y0
    for r, row in enumerate(rows):
        py = pitch_y if row_pitch is None else row_pitch[r]
        units = float(sum(row))
        u = (x1 - x0) / units
        x = x0
        for kw in row:
            lo.append((x + 0.5 * gap, y + 0.5 * gap, z_lo(y)))
            hi.append((x + kw * u - 0.5 * gap, y + py - 0.5 * gap, z_hi_fn(y + py)))
            x += kw * u
        y += py
    return np.array(lo), np.array(hi)


_KB_ROWS = (
    [1.25, 1.25, 1.25, 6.25, 1.25, 1.25, 1.25, 1.25],
    [2.25] + [1.0] * 10 + [2.75],
    [1.75] + [1.0] * 11 + [2.25],
    [1.5] + [1.0] * 12 + [1.5],
    [1.0] * 13 + [2.0],
)
_KB_FN = [1.0] * 15


# --------------------------------------------------------------------------
# keyboard
# --------------------------------------------------------------------------


@register_generator("keyboard")
def generate_keyboard(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A compact computer keyboard: a rounded, slightly wedged base plate with a grid of raised keys.

    Parts: base plate (rounded corners, rounded top edge, top rising towards the back), optionally a
    shallow key well, and a standard 15-unit key layout of 12-face key boxes (space row, shift,
    caps, tab and number rows, plus a low function row with probability 0.6: 62 or 77 keys),
    overlapping the plate so the union is one solid.  Varies: key pitch, key gap and height,
    margins (the back strip), plate thickness, wedge slope, corner radius, well, colours.
    Long side along x.
    """
    u = 0.019
    fn = rng.random() < 0.7
    gap = u * uniform(rng, 0.1, 0.2)
    ms = u * uniform(rng, 0.3, 0.7)
    mf = u * uniform(rng, 0.4, 1.0)
    mb = u * uniform(rng, 0.8, 2.4)
    rows = list(_KB_ROWS) + ([_KB_FN] if fn else [])
    pitches = [u] * 5 + ([u * uniform(rng, 0.65, 0.8)] if fn else [])
    w = 15 * u + 2 * ms
    d = sum(pitches) + mf + mb
    tp = uniform(rng, 0.008, 0.016)
    use_well = rng.random() < 0.35
    slope = 0.0 if use_well else uniform(rng, 0.0, 0.06)
    hk = uniform(rng, 0.004, 0.009)
    plate = _rbox(w, d, tp, r=uniform(rng, 0.003, 0.012), bevel=uniform(rng, 0.0008, 0.003), slope=slope)
    y_front = -0.5 * d

    def top(y):
        return tp + slope * (y - y_front)

    well = None
    well_d = 0.0
    if use_well:
        well_d = uniform(rng, 0.0015, 0.003)
        e = 0.4 * ms
        yb = y_front + mf + sum(pitches) + 0.4 * mb
        well = _box((-0.5 * w + e, y_front + 0.5 * mf, tp - well_d), (0.5 * w - e, yb, tp + 0.2))
    lo, hi = _key_grid(
        rows, -0.5 * w + ms, 0.5 * w - ms, y_front + mf, u, gap,
        lambda y: top(y) - well_d - 0.0008, lambda y: top(y) + hk, row_pitch=pitches,
    )
    if well is not None:
        plate = _cut(plate, [well])
    kb = _union([plate, _boxes(lo, hi)])
    body, keys = _pick(rng, ((BLACK, DARK), (DARK, BLACK), (SILVER, WHITE), (WHITE, GREY), (SILVER, BLACK)))

    def paint(v):
        return _paint(v, body, [(v[:, 2] > top(v[:, 1]) + 2e-4, keys)])

    return _fit(kb, rng, mean_size, paint, w_mult=1.005)


# --------------------------------------------------------------------------
# laptop
# --------------------------------------------------------------------------


@register_generator("laptop")
def generate_laptop(
    rng: np.random.Generator, mean_size: tuple[float, float, float], lid_angle_deg: float | None = None
) -> trimesh.Trimesh:
    """An open laptop: base with keyboard well (+ keys) and touchpad, hinge barrel and a lid.

    The lid (with a recessed, dark-painted screen) is hinged at the back edge of the base and opened
    at ``lid_angle_deg`` between base and lid (sampled uniformly in 90-130 deg unless given; stored
    in ``mesh.metadata["lid_angle_deg"]``).  With probability 0.75 the well holds a 6 x 14-ish grid of
    chiclet keys, otherwise it is a plain recess.  Varies: aspect (1.38-1.55), base and lid
    thickness, lid length, well/touchpad size, corner radius, colours.  Scaled uniformly.
    """
    w = 0.31
    d = w / uniform(rng, 1.38, 1.55)
    tb = uniform(rng, 0.012, 0.02)
    tl = uniform(rng, 0.004, 0.008)
    lid_len = d * uniform(rng, 0.95, 1.0)
    theta = math.radians(uniform(rng, 90.0, 130.0) if lid_angle_deg is None else float(lid_angle_deg))
    rad = uniform(rng, 0.004, 0.012)
    base = _rbox(w, d, tb, r=rad, bevel=uniform(rng, 0.001, 0.003), steps=1)
    # keyboard well and touchpad
    kw = w * uniform(rng, 0.82, 0.9)
    k_front = -0.5 * d + d * uniform(rng, 0.4, 0.47)
    k_back = 0.5 * d - d * uniform(rng, 0.05, 0.09)
    wd = uniform(rng, 0.0008, 0.0016)
    well = _box((-0.5 * kw, k_front, tb - wd), (0.5 * kw, k_back, tb + 0.05))
    tw = w * uniform(rng, 0.3, 0.42)
    t_front = -0.5 * d + d * uniform(rng, 0.04, 0.07)
    t_back = k_front - d * uniform(rng, 0.04, 0.07)
    pad = _box((-0.5 * tw, t_front, tb - 0.0005), (0.5 * tw, t_back, tb + 0.05))
    base = _cut(base, [well, pad])
    parts = [base]
    keys_on = rng.random() < 0.75
    if keys_on:
        rows = [[1.0] * 3 + [5.5] + [1.0] * 5, [2.25] + [1.0] * 10 + [2.25], [1.75] + [1.0] * 11 + [1.75],
                [1.5] + [1.0] * 12 + [1.0], [1.0] * 13 + [1.5], [1.0] * 14]
        pitch = (k_back - k_front - 0.002) / 6
        lo, hi = _key_grid(rows, -0.5 * kw + 0.002, 0.5 * kw - 0.002, k_front + 0.001, pitch,
                           pitch * uniform(rng, 0.12, 0.22), lambda y: tb - wd - 0.0005,
                           lambda y: tb - 0.0002)
        parts.append(_boxes(lo, hi))
    # lid in its local frame: hinge edge at y = 0, screen face at z = 0 (facing -z when closed)
    lid = _rbox(w, lid_len, tl, r=rad, bevel=0.4 * tl, steps=1, center=(0.0, -0.5 * lid_len))
    bz = w * uniform(rng, 0.02, 0.045)
    sd = 0.0006
    screen = _box((-0.5 * w + bz, -lid_len + bz, -0.01), (0.5 * w - bz, -bz * uniform(rng, 1.3, 2.2), sd))
    hinge = np.array([0.0, 0.5 * d - 0.5 * tl, tb])
    rot = trimesh.transformations.rotation_matrix(-theta, (1.0, 0.0, 0.0))
    lid = _xf(_cut(lid, [screen]), trimesh.transformations.translation_matrix(hinge) @ rot)
    barrel = _place(_cyl(0.65 * tl, -0.42 * w, 0.42 * w, 12), "x", hinge)
    laptop = _union(parts + [lid, barrel])
    body = _pick(rng, (SILVER, GREY, DARK, BLACK, WHITE))
    keyc = BLACK if body != BLACK else DARK
    inv = np.linalg.inv(rot)[:3, :3]

    def paint(v):
        loc = (v - hinge) @ inv.T
        in_lid = (loc[:, 2] < sd + 1e-4) & (loc[:, 2] > sd - 1e-4) & (loc[:, 1] < -0.5 * bz)
        in_well = (np.abs(v[:, 0]) < 0.5 * kw - 1e-4) & (v[:, 1] > k_front + 1e-4) & (v[:, 1] < k_back - 1e-4)
        keys = in_well & (v[:, 2] > tb - wd + 1e-4) & (v[:, 2] < tb + 1e-4) if keys_on else in_well & (v[:, 2] < tb - 1e-4)
        return _paint(v, body, [(keys, keyc), (in_lid, SCREEN)])

    return _fit(laptop, rng, mean_size, paint, rigid=True, w_mult=0.983, h_mult=0.983,
                meta={"lid_angle_deg": math.degrees(theta)})


# --------------------------------------------------------------------------
# display
# --------------------------------------------------------------------------


@register_generator("display")
def generate_display(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desktop monitor: thin panel with a recessed screen, rear housing, neck and foot.

    Parts: panel (16:9 / 16:10 / 4:3 / 5:4 face, 1-3 % bezel, thickness 1.5-3 % of the width),
    a smaller rear housing box, tilted back 0-12 deg about its bottom edge; a vertical neck from
    the foot to the housing; a foot that is a rounded rectangle, a disc or a flat trapezoid.
    Varies: aspect, lift of the panel above the foot, tilt, thicknesses, neck size, foot type and
    size (depth 38-58 % of the width), colours.  Screen faces -y.
    """
    w = 0.5
    aspect = _pick(rng, (0.5625, 0.625, 0.75, 0.8))
    bez = w * uniform(rng, 0.01, 0.03)
    hp = w * aspect + 2 * bez
    tp = w * uniform(rng, 0.015, 0.03)
    lift = w * uniform(rng, 0.16, 0.36)
    tilt = math.radians(uniform(rng, 0.0, 12.0))
    hw, hh = w * uniform(rng, 0.4, 0.7), hp * uniform(rng, 0.45, 0.7)
    hd = w * uniform(rng, 0.02, 0.07)
    hz = hp * uniform(rng, 0.35, 0.5)  # housing centre height in the panel frame
    panel = _rbox(w, hp, tp, r=w * 0.01, bevel=0.3 * tp, steps=1)
    # panel built lying: x width, y height, z thickness -> rotate so z (thickness) points +y
    scr = _box((-0.5 * w + bez, -0.5 * hp + bez, -0.01), (0.5 * w - bez, 0.5 * hp - bez, 0.0008))
    panel = _cut(panel, [scr])
    housing = _frustum(hw, hh, hw * 0.85, hh * 0.85, tp - 0.002, tp + hd, 0.01, 0.008,
                       center=(0.0, hz - 0.5 * hp))
    grp = _union([panel, housing])
    # local: x, y = up (panel height, centred), z = back -> world: -x, y = z_local, z = y_local
    to_world = np.array([[-1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0.5 * hp], [0, 0, 0, 1]], dtype=np.float64)
    rot = trimesh.transformations.rotation_matrix(-tilt, (1.0, 0.0, 0.0))
    m = rot @ to_world
    ft = w * uniform(rng, 0.012, 0.03)
    grp = _xf(grp, trimesh.transformations.translation_matrix((0.0, 0.0, ft + lift)) @ m)
    # neck to the housing back
    c_back = m @ np.array([0.0, hz - 0.5 * hp, tp + hd, 1.0])
    c_back = c_back[:3] + (0.0, 0.0, ft + lift)
    nw = w * uniform(rng, 0.07, 0.16)
    nd = w * uniform(rng, 0.025, 0.05)
    ov = 0.006
    neck = _rbox(nw, nd, c_back[2] + 0.25 * hh * math.cos(tilt) - 0.5 * ft, r=0.3 * nd, bevel=0.0,
                 center=(0.0, c_back[1] - ov + 0.5 * nd), z0=0.5 * ft)
    fd = w * uniform(rng, 0.45, 0.65)
    y_c = c_back[1] - ov + 0.5 * nd - fd * uniform(rng, 0.0, 0.15)
    kind = int(rng.integers(3))
    if kind == 0:
        foot = _rbox(w * uniform(rng, 0.4, 0.65), fd, ft, r=w * uniform(rng, 0.02, 0.08), bevel=0.4 * ft,
                     center=(0.0, y_c))
    elif kind == 1:
        foot = _cyl(0.5 * fd, 0.0, ft, 32, r_top=0.5 * fd - 0.4 * ft)
        foot.apply_translation((0.0, y_c, 0.0))
    else:
        fw = w * uniform(rng, 0.5, 0.7)
        foot = _frustum(fw, fd, fw * 0.96, fd * 0.96, 0.0, ft, 0.02 * w, 0.02 * w, center=(0.0, y_c))
        front_cut = _box((-0.25 * fw, y_c - fd, -0.01), (0.25 * fw, y_c - 0.5 * fd + 0.15 * fd, 0.1))
        foot = _cut(foot, [front_cut]) if rng.random() < 0.5 else foot
    disp = _union([grp, neck, foot])
    body = _pick(rng, (BLACK, DARK, SILVER, WHITE))
    nrm_front = rot[:3, :3] @ np.array([0.0, -1.0, 0.0])
    origin = np.array([0.0, 0.0, ft + lift])

    def paint(v):
        s = (v - origin) @ nrm_front  # distance in front of the panel's front plane
        on_screen = (np.abs(s + 0.0008) < 2e-4) & (np.abs(v[:, 0]) < 0.5 * w - bez + 1e-4)
        return _paint(v, body, [(on_screen, SCREEN)])

    return _fit(disp, rng, mean_size, paint)


# --------------------------------------------------------------------------
# lamp
# --------------------------------------------------------------------------


def _shade(rng, r_rim, depth, thick, closed_top_r=0.0):
    """Open-bottom lamp shade (revolved shell), apex/top at z = 0, opening downward."""
    r0 = max(closed_top_r, 0.15 * r_rim)
    a1 = uniform(rng, 0.2, 0.6)
    a2 = uniform(rng, 0.2, 0.7)
    ctrl = np.array([(r0, 0.0), (r0 + a1 * (r_rim - r0), 0.0), (r_rim - a2 * 0.3 * (r_rim - r0), a2 * depth),
                     (r_rim, depth)])
    mid = np.vstack([[(0.0, 0.0)], bezier(ctrl, 10, include_start=True)])
    prof = shell_profile(mid, thick, cap_points=4)
    m = revolve(prof, 28)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi, (1, 0, 0)))  # open side down
    return m


@register_generator("lamp")
def generate_lamp(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desk lamp: weighted base, arm segments with joints, and a shade opening downwards.

    Sub-types: articulated (p = 0.7; lower arm from the back of the base, elbow ball, upper arm
    reaching forward, head joint and a shade tilted 0-45 deg towards the front) or a straight
    stem (p = 0.3; shade on top, pointing down).  The base is a disc or a rounded square.
    Varies: base size/thickness/shape, arm lengths and angles, arm radius, shade rim radius,
    depth, curvature and tilt, colours.
    """
    rb = uniform(rng, 0.06, 0.085)
    tb = uniform(rng, 0.015, 0.03)
    ra = uniform(rng, 0.004, 0.007)
    if rng.random() < 0.65:
        base = revolve(np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.6 * tb), (rb * 0.85, tb), (0.0, tb)]), 32)
    else:
        base = _rbox(2 * rb * 0.9, 2 * rb * 0.9, tb, r=0.3 * rb, bevel=0.3 * tb)
    r_rim = uniform(rng, 0.045, 0.08)
    sdep = r_rim * uniform(rng, 0.7, 1.3)
    sth = uniform(rng, 0.0015, 0.003)
    shade = _shade(rng, r_rim, sdep, sth)
    parts = [base]
    if rng.random() < 0.7:
        root = np.array([0.0, rb * uniform(rng, 0.2, 0.5), tb - 0.003])
        a1 = math.radians(uniform(rng, -25.0, 10.0))  # lower arm lean (negative: towards +y, back)
        l1 = uniform(rng, 0.18, 0.26)
        elbow = root + l1 * np.array([0.0, -math.sin(a1), math.cos(a1)])
        b2 = math.radians(uniform(rng, -25.0, 20.0))  # upper arm elevation towards the front
        l2 = uniform(rng, 0.14, 0.22)
        c = math.radians(uniform(rng, 0.0, 45.0))
        z_need = tb + 0.08 + sdep * math.cos(c) + r_rim * math.sin(c)  # shade rim clear of the base
        b2 = max(b2, math.asin(float(np.clip((z_need - elbow[2]) / l2, -1.0, 1.0))))
        tip = elbow + l2 * np.array([0.0, -math.cos(b2), math.sin(b2)])
        parts += [_cyl(2.0 * ra, 0.0, 0.004, 12), _rod(root, elbow, ra), _ball(elbow, 1.7 * ra),
                  _rod(elbow, tip, ra), _ball(tip, 1.7 * ra)]
        parts[1].apply_translation(root)
        shade.apply_transform(trimesh.transformations.rotation_matrix(-c, (1, 0, 0)))
        shade.apply_translation(tip + np.array([0.0, 0.0, -1.2 * ra]))
    else:
        hs = uniform(rng, 0.22, 0.32)
        parts += [_cyl(ra * 1.4, tb - 0.003, hs + 0.004, 12), _cyl(2.2 * ra, tb - 0.002, tb + 0.01, 16)]
        shade.apply_translation((0.0, 0.0, hs))
    parts.append(shade)
    lamp = _union(parts)
    body, sh = _pick(rng, ((BLACK, BLACK), (WHITE, WHITE), (SILVER, (200, 40, 40)), (DARK, (40, 90, 60)),
                           (GREY, (230, 200, 120)), (WHITE, (40, 60, 140))))
    z_shade = float(shade.bounds[0, 2])
    shade_lo, shade_hi = shade.bounds

    def paint(v):
        inside = np.all((v >= shade_lo - 1e-4) & (v <= shade_hi + 1e-4), axis=1) & (v[:, 2] > z_shade - 1e-4)
        return _paint(v, body, [(inside, sh)])

    return _fit(lamp, rng, mean_size, paint)


# --------------------------------------------------------------------------
# microphone
# --------------------------------------------------------------------------


@register_generator("microphone")
def generate_microphone(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desk microphone: weighted base, stem, optional yoke, and a capsule with a grille head.

    Parts: base (revolved domed disc, p = 0.75, or rounded square), vertical stem, a revolved
    capsule (cylindrical body, slightly narrower neck, rounded grille head) that is upright or
    tilted 10-35 deg towards the front on a joint ball.  Varies: base radius/thickness/shape, stem
    height and radius, capsule radius, length, head shape and tilt, colours.
    """
    rb = uniform(rng, 0.06, 0.08)
    tb = uniform(rng, 0.012, 0.025)
    if rng.random() < 0.75:
        base = revolve(np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.4 * tb), (0.7 * rb, tb), (0.0, 1.05 * tb)]), 32)
    else:
        base = _rbox(1.8 * rb, 1.8 * rb, tb, r=0.35 * rb, bevel=0.3 * tb)
    rs = uniform(rng, 0.005, 0.009)
    hs = uniform(rng, 0.05, 0.1)
    stem = _cyl(rs, tb - 0.003, tb + hs, 14)
    rc = uniform(rng, 0.018, 0.028)
    lc = uniform(rng, 0.06, 0.1)
    head = uniform(rng, 0.3, 0.55) * lc
    neck = rc * uniform(rng, 0.6, 0.85)
    arc = np.linspace(0.0, 0.5 * np.pi, 7)[1:]
    rh = rc * uniform(rng, 1.0, 1.25)
    zh = lc - head
    prof = np.vstack([
        [(0.0, 0.0), (neck, 0.0), (rc, 0.25 * lc), (rc, zh - 0.004), (rh, zh)],
        np.column_stack([rh * np.cos(arc[:-1]), zh + head * np.sin(arc[:-1])]),
        [(0.0, lc)],
    ])
    cap = revolve(prof, 24)
    tilt = math.radians(uniform(rng, 10.0, 35.0)) if rng.random() < 0.5 else 0.0
    top = np.array([0.0, 0.0, tb + hs])
    parts = [base, stem]
    if tilt > 0:
        parts.append(_ball(top, 1.8 * rs))
        cap.apply_translation((0.0, 0.0, -0.3 * rs))
        cap.apply_transform(trimesh.transformations.rotation_matrix(tilt, (1, 0, 0)))
    else:
        cap.apply_translation((0.0, 0.0, -0.004))
    cap.apply_translation(top)
    parts.append(cap)
    mic = _union(parts)
    body, grille = _pick(rng, ((BLACK, DARK), (DARK, SILVER), (SILVER, GREY), (BLACK, SILVER)))
    axis = np.array([0.0, -math.sin(tilt), math.cos(tilt)])

    def paint(v):
        s = (v - top) @ axis
        return _paint(v, body, [(s > zh - 0.002, grille)])

    return _fit(mic, rng, mean_size, paint)


# --------------------------------------------------------------------------
# camera
# --------------------------------------------------------------------------


@register_generator("camera")
def generate_camera(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A camera: rounded body, hand grip, lens barrel, viewfinder hump and top controls.

    Sub-types: DSLR (p = 0.6; deep grip, prism hump, long stepped lens) or mirrorless/compact
    (small or no hump, shallow grip, short lens).  Parts: body, grip on the +x side protruding
    to the front, revolved lens barrel along -y with mount ring, zoom ring and a recessed front
    glass, hump above the lens, shutter button and mode dial.  Varies: body size ratios, grip
    size, lens radius/length/steps, hump size, colours.
    """
    dslr = rng.random() < 0.6
    w = 0.13
    h = w * uniform(rng, 0.6, 0.75)
    d = w * uniform(rng, 0.38, 0.55) if dslr else w * uniform(rng, 0.28, 0.4)
    body = _rbox(w, d, h, r=uniform(rng, 0.006, 0.014), bevel=uniform(rng, 0.003, 0.008), steps=1)
    gw = w * uniform(rng, 0.18, 0.26)
    gp = d * (uniform(rng, 0.35, 0.7) if dslr else uniform(rng, 0.1, 0.3))
    grip = _rbox(gw, d + gp, h * uniform(rng, 0.8, 0.95), r=0.45 * gw, bevel=0.004, steps=1,
                 center=(0.5 * w - 0.5 * gw - 0.002, -0.5 * gp))
    lx = -w * uniform(rng, 0.0, 0.1)
    lz = h * uniform(rng, 0.45, 0.52)
    rl = min(h * (uniform(rng, 0.33, 0.42) if dslr else uniform(rng, 0.25, 0.36)), lz - 0.002)
    ll = (d * uniform(rng, 1.0, 2.0) if dslr else d * uniform(rng, 0.5, 1.2)) + 0.5 * d
    r2 = rl * uniform(rng, 0.85, 1.0)
    rg = 0.75 * r2
    gd = uniform(rng, 0.002, 0.006)
    lens_prof = np.array([(0.0, 0.0), (rl * 1.05, 0.0), (rl * 1.05, 0.5 * d + 0.006), (rl, 0.5 * d + 0.008),
                          (rl, 0.5 * d + 0.5 * (ll - 0.5 * d)), (r2, 0.5 * d + 0.55 * (ll - 0.5 * d)), (r2, ll),
                          (rg, ll), (rg, ll - gd), (0.0, ll - gd)])
    lens = _place(revolve(lens_prof, 28), "-y", (lx, 0.0, lz))
    parts = [body, grip, lens]
    if dslr or rng.random() < 0.4:
        hw = w * uniform(rng, 0.28, 0.4)
        hh = h * uniform(rng, 0.15, 0.25) * (1.0 if dslr else 0.6)
        hdp = d * uniform(rng, 0.6, 0.9)
        parts.append(_frustum(hw, hdp, hw * 0.6, hdp * 0.7, h - 0.004, h + hh, 0.004, 0.003, center=(lx, 0.0)))
    parts.append(_cyl(w * 0.035, h - 0.003, h + 0.004, 12).apply_translation((0.5 * w - 0.5 * gw, -0.15 * d, 0.0)))
    parts.append(_cyl(w * 0.07, h - 0.003, h + 0.006, 20).apply_translation((-0.32 * w, 0.0, 0.0)))
    cam = _union(parts)
    body_c = _pick(rng, (BLACK, BLACK, DARK, SILVER))

    def paint(v):
        front = v[:, 1] < -0.5 * d - 0.012
        rr = np.hypot(v[:, 0] - lx, v[:, 2] - lz)
        glass = (v[:, 1] > -ll + 0.5 * gd) & (v[:, 1] < -ll + 1.5 * gd) & (rr < rg + 1e-4)
        return _paint(v, body_c, [(front & (rr < rl * 1.1), (20, 20, 22)), (glass, (40, 50, 70))])

    return _fit(cam, rng, mean_size, paint)


# --------------------------------------------------------------------------
# clock
# --------------------------------------------------------------------------


@register_generator("clock")
def generate_clock(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A standing desk clock facing -y, with a recessed dial and raised hands.

    Sub-types: round face on a pedestal base (p = 0.5; revolved bezel/dial disc, short neck, rounded
    plinth), round face on two feet (p = 0.2), or an upright rectangular case with a round dial
    (p = 0.3).  Hour and minute hands (thin boxes at sampled angles) stand on the dial.  Varies:
    face diameter, case depth, bezel width, dial recess, neck height, base/feet size, hand angles,
    colours.
    """
    df = uniform(rng, 0.1, 0.13)
    rf = 0.5 * df
    depth = df * uniform(rng, 0.2, 0.4)
    kind = int(rng.choice(3, p=[0.5, 0.2, 0.3]))
    rec = uniform(rng, 0.002, 0.005)
    rdial = rf * uniform(rng, 0.78, 0.9)
    parts = []
    if kind < 2:
        neck_h = df * uniform(rng, 0.08, 0.35) if kind == 0 else df * uniform(rng, 0.03, 0.08)
        base_h = df * uniform(rng, 0.06, 0.12)
        zc = base_h + neck_h + rf
        face = revolve(np.array([(0.0, 0.0), (rf * 0.97, 0.0), (rf, 0.1 * depth), (rf, depth), (rdial, depth),
                                 (rdial, depth - rec), (0.0, depth - rec)]), 40)
        parts.append(_place(face, "-y", (0.0, 0.5 * depth, zc)))
        if kind == 0:
            bw = df * uniform(rng, 0.7, 1.0)
            bd = max(depth * uniform(rng, 1.5, 2.4), df * 0.5)
            parts.append(_rbox(bw, bd, base_h, r=0.2 * bd, bevel=0.3 * base_h))
            nw = df * uniform(rng, 0.15, 0.4)
            parts.append(_rbox(nw, depth * 0.8, neck_h + 0.2 * rf, r=0.2 * nw, z0=base_h - 0.002))
        else:
            fd = max(depth * uniform(rng, 1.5, 2.5), df * 0.5)
            for sx in (-1.0, 1.0):
                fx = sx * rf * uniform(rng, 0.45, 0.6)
                parts.append(_rbox(df * 0.12, fd, base_h + neck_h + 0.3 * rf, r=0.01, bevel=0.002,
                                   center=(fx, 0.0)))
    else:
        cw = df * uniform(rng, 1.0, 1.15)
        ch = cw * uniform(rng, 1.1, 1.45)
        cd = max(depth * uniform(rng, 1.2, 2.0), 0.4 * cw)
        parts.append(_rbox(cw, cd, ch, r=cw * uniform(rng, 0.03, 0.15), bevel=0.004, steps=1))
        zc = ch - 0.5 * cw
        depth = cd
        rdial = min(rdial, 0.5 * cw - 0.004)
        hole = _place(_cyl(rdial, 0.0, rec + 0.01, 40), "-y", (0.0, -0.5 * cd + rec, zc))
        parts[0] = _cut(parts[0], [hole])
    y_dial = -0.5 * depth + rec
    hands = []
    for length, width, ang in ((0.55, 0.06, uniform(rng, 0, 2 * np.pi)), (0.8, 0.04, uniform(rng, 0, 2 * np.pi))):
        hl, hw = length * rdial, width * rdial
        hand = _box((-0.5 * hw, -0.0015, -0.1 * hl), (0.5 * hw, 0.0005, hl))
        hand.apply_transform(trimesh.transformations.rotation_matrix(ang, (0, 1, 0)))
        hand.apply_translation((0.0, y_dial, zc))
        hands.append(hand)
    hands.append(_place(_cyl(0.06 * rdial, -0.0005, 0.0022, 12), "-y", (0.0, y_dial, zc)))
    clock = _union(parts + [_union(hands)])
    case, dial = _pick(rng, ((DARK, WHITE), (SILVER, WHITE), ((120, 80, 50), (235, 225, 200)), (WHITE, WHITE),
                             (BLACK, (240, 240, 240))))

    def paint(v):
        on_face = (v[:, 1] > y_dial - 2e-4) & (np.hypot(v[:, 0], v[:, 2] - zc) < rdial + 1e-4)
        on_face &= v[:, 1] < -0.5 * depth + rec + 2e-4
        hand_pts = v[:, 1] < y_dial - 5e-4
        hand_pts &= np.hypot(v[:, 0], v[:, 2] - zc) < rdial
        return _paint(v, case, [(on_face, dial), (hand_pts, BLACK)])

    return _fit(clock, rng, mean_size, paint)


# --------------------------------------------------------------------------
# alarm
# --------------------------------------------------------------------------


@register_generator("alarm")
def generate_alarm(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A twin-bell alarm clock: round body facing -y, two bells, hammer, two feet, dial and hands.

    Parts: revolved body (drum with front bezel and recessed dial, slightly domed back), two
    revolved bells tilted outwards at +-(30-48) deg from the top on short posts, a hammer post
    between them (lower than the bells), optional carry handle arc, two ball-ended legs at
    +-(30-45) deg from the bottom, and two hands.  Varies: body radius and depth, bell size and
    angle, leg angle and length, handle, hand angles, colours.
    """
    r = 0.05
    depth = r * uniform(rng, 0.85, 1.25)
    rec = uniform(rng, 0.002, 0.004)
    rdial = r * uniform(rng, 0.78, 0.88)
    drum = revolve(np.array([(0.0, 0.0), (0.9 * r, 0.0), (r, 0.12 * depth), (r, depth), (rdial, depth),
                             (rdial, depth - rec), (0.0, depth - rec)]), 40)
    leg_a = math.radians(uniform(rng, 30.0, 45.0))
    leg_l = r * uniform(rng, 0.2, 0.45)
    zc = r * math.cos(leg_a) + leg_l + 0.3 * r
    parts = [_place(drum, "-y", (0.0, 0.5 * depth, zc))]
    rbell = r * uniform(rng, 0.34, 0.46)
    hbell = rbell * uniform(rng, 0.6, 0.9)
    bell_a = math.radians(uniform(rng, 30.0, 48.0))
    bell_prof = np.vstack([[(0.0, 0.0), (rbell, 0.0)],
                           np.column_stack([rbell * np.cos(np.linspace(0.15, 1.3, 6)),
                                            hbell * np.sin(np.linspace(0.15, 1.3, 6))]),
                           [(0.0, hbell)]])
    for sx in (-1.0, 1.0):
        a = sx * bell_a
        d = np.array([math.sin(a), 0.0, math.cos(a)])
        p_body = np.array([0.0, 0.0, zc]) + (r - 0.004) * d
        p_bell = np.array([0.0, 0.0, zc]) + (r + 0.2 * r) * d
        parts.append(_rod(p_body, p_bell + 0.003 * d, 0.12 * rbell, 10))
        bell = revolve(bell_prof, 24)
        bell.apply_transform(trimesh.transformations.rotation_matrix(a, (0, 1, 0)))
        bell.apply_translation(p_bell)
        parts.append(bell)
        la = sx * leg_a
        dl = np.array([math.sin(la), 0.0, -math.cos(la)])
        p0 = np.array([0.0, 0.0, zc]) + (r - 0.004) * dl
        foot = np.array([p0[0] + sx * 0.2 * leg_l, 0.0, 0.0045])
        parts.append(_rod(p0, foot, 0.004, 10))
        parts.append(_ball(foot, 0.0045))
    # hammer: post above the top, lower than the bell tops
    top = zc + r
    parts.append(_rod((0.0, 0.0, top - 0.004), (0.0, 0.0, top + 0.35 * rbell), 0.003, 8))
    parts.append(_ball((0.0, 0.0, top + 0.35 * rbell), 0.005))
    if rng.random() < 0.4:
        hr = r * uniform(rng, 0.45, 0.65)
        t = np.linspace(0.0, np.pi, 20)
        z_end = zc + math.sqrt(r * r - hr * hr) - 0.004
        path = np.column_stack([hr * np.cos(t), np.full_like(t, 0.25 * depth), z_end + (top - z_end + 0.5 * hr) * np.sin(t)])
        sec = 0.0025 * np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 8, endpoint=False)),
                                        np.sin(np.linspace(0, 2 * np.pi, 8, endpoint=False))])
        parts.append(_sweep(path, sec, (0.0, 1.0, 0.0)))
    y_dial = -0.5 * depth + rec
    for length, ang in ((0.55, uniform(rng, 0, 2 * np.pi)), (0.8, uniform(rng, 0, 2 * np.pi))):
        hand = _box((-0.03 * rdial, -0.0015, -0.1 * length * rdial), (0.03 * rdial, 0.0005, length * rdial))
        hand.apply_transform(trimesh.transformations.rotation_matrix(ang, (0, 1, 0)))
        hand.apply_translation((0.0, y_dial, zc))
        parts.append(hand)
    alarm = _union(parts)
    case = _pick(rng, ((200, 40, 40), SILVER, BLACK, (40, 90, 160), (240, 200, 60), WHITE))

    def paint(v):
        rr = np.hypot(v[:, 0], v[:, 2] - zc)
        dial = (rr < rdial + 1e-4) & (v[:, 1] > y_dial - 2e-4) & (v[:, 1] < y_dial + 2e-4)
        hands = (rr < rdial) & (v[:, 1] < y_dial - 5e-4) & (v[:, 1] > -0.5 * depth - 0.003)
        return _paint(v, case, [(dial, WHITE), (hands, BLACK)])

    return _fit(alarm, rng, mean_size, paint)


# --------------------------------------------------------------------------
# earphone
# --------------------------------------------------------------------------


@register_generator("earphone")
def generate_earphone(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Headphones lying flat (p = 0.88) or an earbud charging case (p = 0.12).

    Headphones: a headband swept along a half-ellipse in the horizontal plane (rounded rectangular
    section, standing on edge at ear-cup centre height), and two revolved ear cups (shell + cushion,
    axis along x, facing each other) resting on their rims, with slider stubs joining band and
    cups.  Case: a pill-shaped rounded box with a lid seam groove, hinge bulge and LED.  The case is
    sized realistically (~0.38x the headphones' width, ~0.4x their height; mixture-normalised).
    Varies: band span/reach/section, cup radius/thickness/cushion, case dimensions, colours.
    """
    kind, wm, hm = _variant(rng, [(0.88, 1.0, 1.0), (0.12, 0.38, 0.4)])
    col = _pick(rng, (BLACK, DARK, SILVER, WHITE, (40, 60, 120), (150, 30, 40)))
    if kind == 1:
        w = 0.065 * uniform(rng, 0.85, 1.15)
        d = w * uniform(rng, 0.4, 0.8)
        h = w * uniform(rng, 0.35, 0.5)
        case = _rbox(w, d, h, r=0.48 * d, bevel=0.35 * min(h, d), steps=2)
        zs = h * uniform(rng, 0.55, 0.7)
        ring = _rbox(w + 0.01, d + 0.01, 0.0008, z0=zs - 0.0004)
        inner = _rbox(w - 0.0016, d - 0.0016, 0.003, r=0.48 * d - 0.0008, z0=zs - 0.0015)
        groove = _cut(ring, [inner])
        case = _cut(case, [groove])
        case = _union([case, _rod((-0.25 * w, 0.5 * d - 0.002, zs), (0.25 * w, 0.5 * d - 0.002, zs), 0.003, 10)])
        return _fit(case, rng, mean_size, lambda v: _paint(v, col, []), w_mult=wm, h_mult=hm)
    rc = uniform(rng, 0.034, 0.045)
    tc = uniform(rng, 0.022, 0.036)
    a = uniform(rng, 0.07, 0.09)
    b = uniform(rng, 0.1, 0.13)
    bt = uniform(rng, 0.006, 0.01)
    bh = uniform(rng, 0.02, 0.032)
    t = np.linspace(-0.08, np.pi + 0.08, 36)
    path = np.column_stack([a * np.cos(t), b * np.sin(t), np.full_like(t, rc)])
    sec = _rrect(bt, bh, 0.45 * min(bt, bh), 2)
    band = _sweep(path, sec, (0.0, 0.0, 1.0))
    parts = [band]
    yc = -rc + 0.25 * rc
    rp = rc * uniform(rng, 0.85, 0.97)
    cush = tc * uniform(rng, 0.3, 0.45)
    cup_prof = np.array([(0.0, 0.0), (rc * 0.8, 0.0), (rc, 0.3 * (tc - cush)), (rc, tc - cush),
                         (rp, tc - cush + 0.001), (rp, tc - 0.2 * cush), (rp * 0.85, tc), (0.0, tc)])
    for sx in (-1.0, 1.0):
        cup = revolve(cup_prof, 28)
        # cushion faces inward (towards x = 0)
        cup.apply_transform(_TO_AXIS["-x" if sx > 0 else "x"])
        cup.apply_translation((sx * (a + 0.5 * tc), yc, rc))
        parts.append(cup)
        parts.append(_rod((sx * a, 0.012, rc), (sx * a, yc + 0.6 * rc, rc), 0.35 * bh, 10))
    hp = _union(parts)
    cush_c = BLACK if col != BLACK else DARK

    def paint(v):
        ax = np.abs(v[:, 0])
        cushion = (ax < a + 0.5 * tc - (tc - cush) + 1e-4) & (v[:, 1] < 0.2 * rc) & (ax > a - 0.6 * tc)
        return _paint(v, col, [(cushion, cush_c)])

    return _fit(hp, rng, mean_size, paint, w_mult=wm, h_mult=hm)


# --------------------------------------------------------------------------
# printer
# --------------------------------------------------------------------------


@register_generator("printer")
def generate_printer(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desktop inkjet/laser printer: box body with output slot, trays and control panel.

    Parts: rounded body box, a front paper-output slot (cut), an optional pull-out output tray below
    it, an optional rear input tray (slanted plate rising from the top back with a paper sheet), a
    scanner-lid seam groove (all-in-one, p = 0.5) and a control panel block with buttons on the
    top front.  Varies: body aspect/height, slot position/size, tray presence/length/angle, panel
    position, colours.
    """
    w = 0.42
    d = w / uniform(rng, 1.1, 1.45)
    hb = w * uniform(rng, 0.3, 0.45)
    body = _rbox(w, d, hb, r=uniform(rng, 0.005, 0.02), bevel=uniform(rng, 0.002, 0.006), steps=1)
    sw = w * uniform(rng, 0.55, 0.75)
    sz = hb * uniform(rng, 0.25, 0.5)
    sh = uniform(rng, 0.008, 0.02)
    slot = _box((-0.5 * sw, -0.5 * d - 0.01, sz), (0.5 * sw, -0.5 * d + d * uniform(rng, 0.15, 0.3), sz + sh))
    cutters = [slot]
    if rng.random() < 0.5:
        zs = hb * uniform(rng, 0.72, 0.85)
        cutters.append(_box((-0.6 * w, -0.6 * d, zs), (0.6 * w, 0.6 * d, zs + 0.002)))
        cutters[-1] = _cut(cutters[-1], [_box((-0.5 * w + 0.003, -0.5 * d + 0.003, zs - 0.01),
                                              (0.5 * w - 0.003, 0.5 * d - 0.003, zs + 0.01))])
    body = _cut(body, cutters)
    parts = [body]
    if rng.random() < 0.6:
        tl = d * uniform(rng, 0.2, 0.45)
        parts.append(_box((-0.45 * sw, -0.5 * d - tl, sz - 0.001), (0.45 * sw, -0.5 * d + 0.04, sz + 0.003)))
    if rng.random() < 0.6:
        tw = w * uniform(rng, 0.5, 0.7)
        tl = d * uniform(rng, 0.3, 0.55)
        ang = math.radians(uniform(rng, 50.0, 72.0))
        tray = _box((-0.5 * tw, 0.0, -0.002), (0.5 * tw, tl, 0.0025))
        sheet = _box((-0.45 * tw, 0.01, 0.0024), (0.45 * tw, tl * 0.9, 0.0034))
        place = trimesh.transformations.translation_matrix((0.0, 0.5 * d - d * uniform(rng, 0.15, 0.3), hb - 0.006))
        parts.append(_xf(_union([tray, sheet]), place @ trimesh.transformations.rotation_matrix(ang, (1, 0, 0))))
    pw = w * uniform(rng, 0.2, 0.4)
    px = (0.5 * w - 0.5 * pw - 0.02) * (1 if rng.random() < 0.5 else -1) if rng.random() < 0.7 else 0.0
    pd = d * uniform(rng, 0.12, 0.2)
    ph = uniform(rng, 0.006, 0.015)
    panel = _rbox(pw, pd, ph, r=0.004, center=(px, -0.5 * d + 0.5 * pd + 0.01), z0=hb - 0.002, slope=-0.3 * ph / pd)
    btn_x = px + pw * np.array([-0.3, -0.1, 0.1, 0.3])
    bl = np.column_stack([btn_x - 0.006, np.full(4, -0.5 * d + 0.5 * pd + 0.005), np.full(4, hb + 0.3 * ph)])
    parts += [panel, _boxes(bl, bl + (0.012, 0.008, 0.8 * ph))]
    pr = _union(parts)
    body_c, accent = _pick(rng, ((WHITE, GREY), (DARK, BLACK), (BLACK, DARK), (SILVER, DARK), ((225, 225, 215), DARK)))

    def paint(v):
        top_panel = (v[:, 2] > hb + 1e-4) & (v[:, 1] < 0.0) & (np.abs(v[:, 0] - px) < 0.5 * pw + 1e-4)
        return _paint(v, body_c, [(top_panel, accent)])

    return _fit(pr, rng, mean_size, paint)


# --------------------------------------------------------------------------
# remote control
# --------------------------------------------------------------------------


@register_generator("remote_control")
def generate_remote_control(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A TV/media remote: a thin rounded bar (long side along y) with buttons on top.

    Parts: body bar with rounded edges (optionally slightly wedged), a round power button near the
    top end, a d-pad (ring + centre button, p = 0.7), a grid of small rectangular buttons (3 cols x
    3-6 rows).  Varies: aspect (2.2-3.0), thickness, corner radius,
    button size/height/grid, d-pad, colours.
    """
    length = 0.17
    w = length / uniform(rng, 2.2, 3.0)
    t = uniform(rng, 0.014, 0.02)
    slope = uniform(rng, -0.02, 0.02)
    body = _rbox(w, length, t, r=w * uniform(rng, 0.15, 0.45), bevel=uniform(rng, 0.002, 0.005), slope=slope)

    def top(y):
        return t + slope * (y + 0.5 * length)

    bh = uniform(rng, 0.0015, 0.004)
    parts = [body]
    y = 0.5 * length - w * 0.35
    pr = w * 0.1
    parts.append(_cyl(pr, 0, 1, 16).apply_transform(np.diag([1, 1, bh + 0.003, 1])).apply_translation(
        (0.25 * w, y, top(y) - 0.003 - 0.01 * abs(slope))))
    y -= w * 0.45
    if rng.random() < 0.7:
        rd = w * uniform(rng, 0.28, 0.36)
        y -= rd
        ring = _cyl(rd, top(y) - 0.004, top(y) + bh, 24)
        ring = _cut(ring, [_cyl(0.62 * rd, top(y) - 0.01, top(y) + 0.1, 24)])
        centre = _cyl(0.45 * rd, top(y) - 0.004, top(y) + bh, 20)
        parts += [_xf(ring, trimesh.transformations.translation_matrix((0, y, 0))), centre.apply_translation((0, y, 0))]
        y -= rd + w * 0.12
    rows = int(rng.integers(3, 7))
    bw = w * uniform(rng, 0.16, 0.22)
    pitch = w * uniform(rng, 0.24, 0.28)
    lo, hi = [], []
    for r_ in range(rows):
        yy = y - r_ * pitch * 0.8
        if yy < -0.5 * length + 0.5 * w:
            break
        for c in (-1, 0, 1):
            lo.append((c * pitch - 0.5 * bw, yy - 0.3 * bw, top(yy - 0.3 * bw) - 0.003))
            hi.append((c * pitch + 0.5 * bw, yy + 0.3 * bw, top(yy + 0.3 * bw) + bh))
    if lo:
        parts.append(_boxes(lo, hi))
    rem = _union(parts)
    body_c, btn = _pick(rng, ((BLACK, DARK), (DARK, GREY), (SILVER, BLACK), (WHITE, GREY), (BLACK, (200, 40, 40))))

    def paint(v):
        return _paint(v, body_c, [(v[:, 2] > top(v[:, 1]) + 2e-4, btn)])

    return _fit(rem, rng, mean_size, paint, w_mult=1.01)


# --------------------------------------------------------------------------
# phone
# --------------------------------------------------------------------------


@register_generator("phone")
def generate_phone(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A smartphone lying flat (long side along y), face up or face down.

    Parts: a slab with rounded corners and rounded edges; face up (p = 0.5): recessed dark screen
    and an earpiece slot; face down: a camera bump (rounded square island near a top corner or a
    full-width bar) with 1-3 raised lens rings.  Varies: aspect (1.85-2.05), thickness, corner and
    edge radii, bezel, bump shape/size/height, lens count, colours.
    """
    length = 0.15
    w = length / uniform(rng, 1.85, 2.05)
    t = uniform(rng, 0.007, 0.011)
    rc = w * uniform(rng, 0.08, 0.16)
    col = _pick(rng, (BLACK, DARK, SILVER, WHITE, (40, 60, 100), (180, 150, 140)))
    face_up = rng.random() < 0.5
    bev = t * (uniform(rng, 0.15, 0.3) if face_up else uniform(rng, 0.2, 0.45))
    slab = _rbox(w, length, t, r=rc, bevel=bev, steps=2)
    if face_up:
        bz = max(w * uniform(rng, 0.02, 0.06), bev + 0.0004)
        screen = _rbox(w - 2 * bz, length - 2 * bz, 0.01, r=max(rc - bz, 0.002), z0=t - 0.0004)
        slot = _box((-0.12 * w, 0.5 * length - 0.6 * bz - 0.0006, t - 0.0008),
                    (0.12 * w, 0.5 * length - 0.6 * bz + 0.0006, t + 0.01))
        ph = _cut(slab, [screen, slot] if bz > 0.003 else [screen])

        def paint(v):
            scr = (v[:, 2] < t - 2e-4) & (v[:, 2] > t - 6e-4)
            scr &= (np.abs(v[:, 0]) < 0.5 * w - bz + 1e-4) & (np.abs(v[:, 1]) < 0.5 * length - bz + 1e-4)
            return _paint(v, col, [(scr, SCREEN)])
    else:
        bhgt = uniform(rng, 0.001, 0.0025)
        if rng.random() < 0.7:
            bs = w * uniform(rng, 0.3, 0.48)
            cx, cy = -0.5 * w + 0.06 * w + 0.5 * bs, 0.5 * length - 0.06 * w - 0.5 * bs
            bump = _rbox(bs, bs * uniform(rng, 1.0, 1.3), bhgt + 0.001, r=0.25 * bs, bevel=0.0005,
                         center=(cx, cy), z0=t - 0.001, bottom=False)
            nl = int(rng.integers(1, 4))
            offs = [(0.0, 0.0)] if nl == 1 else [(-0.22 * bs, 0.22 * bs), (0.22 * bs, -0.22 * bs), (-0.22 * bs, -0.22 * bs)][:nl]
            rl = (0.2 if nl > 1 else 0.32) * bs
        else:
            bs = w * uniform(rng, 0.22, 0.3)
            cx, cy = 0.0, 0.5 * length - 0.05 * w - 0.5 * bs
            bump = _rbox(w * 0.9, bs, bhgt + 0.001, r=0.45 * bs, bevel=0.0005, center=(cx, cy), z0=t - 0.001,
                         bottom=False)
            offs = [(-0.25 * w, 0.0), (0.0, 0.0), (0.25 * w, 0.0)][: int(rng.integers(1, 4))]
            rl = 0.32 * bs
        lenses = [_cyl(rl, t + bhgt - 0.0005, t + bhgt + 0.0007, 16).apply_translation((cx + ox, cy + oy, 0.0))
                  for ox, oy in offs]
        ph = _union([slab, bump] + lenses)

        def paint(v):
            return _paint(v, col, [(v[:, 2] > t + bhgt + 1e-4, SCREEN)])

    return _fit(ph, rng, mean_size, paint, w_mult=1.015)


# --------------------------------------------------------------------------
# calculator
# --------------------------------------------------------------------------


@register_generator("calculator")
def generate_calculator(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A pocket/scientific (p = 0.45) or desk (p = 0.55) calculator lying flat, keys towards the user.

    Parts: a rounded slab (desk type wedged, higher at the back), a recessed display window near the
    back, an optional solar strip (desk), and a grid of raised keys (desk 4-5 x 5-6, scientific
    5-6 x 7-9, 12-face boxes overlapping the slab).  Varies: aspect, thickness, wedge, display size,
    key grid, gaps and height, colours.  Long side along y.
    """
    sci = rng.random() < 0.45
    length = 0.17
    w = length / (uniform(rng, 1.75, 2.05) if sci else uniform(rng, 1.2, 1.5))
    t = uniform(rng, 0.008, 0.014) if sci else uniform(rng, 0.01, 0.02)
    slope = 0.0 if sci else uniform(rng, 0.0, 0.08)
    slab = _rbox(w, length, t, r=w * uniform(rng, 0.04, 0.12), bevel=uniform(rng, 0.001, 0.003), slope=slope)

    def top(y):
        return t + slope * (y + 0.5 * length)

    m = w * uniform(rng, 0.06, 0.1)
    disp_l = length * uniform(rng, 0.14, 0.22)
    y_disp = 0.5 * length - m - disp_l
    disp = _box((-0.5 * w + m, y_disp, top(y_disp) - 0.001), (0.5 * w - m, 0.5 * length - m, t + 0.2))
    slab = _cut(slab, [disp])
    cols = int(rng.integers(5, 7)) if sci else int(rng.integers(4, 6))
    rows = int(rng.integers(7, 10)) if sci else int(rng.integers(5, 7))
    y0 = -0.5 * length + m
    y1 = y_disp - m * 0.8
    pitch_x = (w - 2 * m) / cols
    pitch_y = (y1 - y0) / rows
    gap = min(pitch_x, pitch_y) * uniform(rng, 0.18, 0.32)
    kh = uniform(rng, 0.0015, 0.004)
    ix, iy = np.meshgrid(np.arange(cols), np.arange(rows))
    x_lo = -0.5 * w + m + ix.ravel() * pitch_x + 0.5 * gap
    y_lo = y0 + iy.ravel() * pitch_y + 0.5 * gap
    y_hi = y_lo + pitch_y - gap
    lo = np.column_stack([x_lo, y_lo, top(y_lo) - 0.0008])
    hi = np.column_stack([x_lo + pitch_x - gap, y_hi, top(y_hi) + kh])
    calc = _union([slab, _boxes(lo, hi)])
    body_c, key_c = _pick(rng, ((BLACK, DARK), (DARK, GREY), (SILVER, BLACK), (WHITE, GREY), (GREY, BLACK)))

    def paint(v):
        keys = v[:, 2] > top(v[:, 1]) + 2e-4
        window = (v[:, 1] > y_disp + 1e-4) & (v[:, 1] < 0.5 * length - m - 1e-4) & (np.abs(v[:, 0]) < 0.5 * w - m - 1e-4)
        window &= v[:, 2] < top(v[:, 1]) - 5e-4
        return _paint(v, body_c, [(keys, key_c), (window, (150, 165, 140))])

    return _fit(calc, rng, mean_size, paint)


# --------------------------------------------------------------------------
# charger
# --------------------------------------------------------------------------


@register_generator("charger")
def generate_charger(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A charger: wall-plug block with prongs up (p = 0.4) or sideways (p = 0.3), or a power bank.

    Plug block: rounded box with two flat blades (US) or two round pins (EU), and a USB port recess
    on the opposite face.  Power bank (p = 0.3): flat rounded slab with USB port recesses at one
    end and a row of LED dots.  Sub-types carry relative sizes (power bank wider and flatter;
    mixture-normalised).  Varies: block size, prong type/length/spacing, bank size, colours.
    """
    kind, wm, hm = _variant(rng, [(0.4, 1.0, 1.0), (0.3, 1.0, 1.25), (0.3, 1.5, 0.6)])
    col = _pick(rng, (WHITE, WHITE, BLACK, DARK, SILVER))
    if kind < 2:
        bw = uniform(rng, 0.035, 0.06)
        bd = bw * uniform(rng, 0.8, 1.2)
        bhgt = bw * uniform(rng, 0.5, 0.85)
        block = _rbox(bw, bd, bhgt, r=0.15 * bw, bevel=0.12 * bhgt, steps=2)
        pl = uniform(rng, 0.012, 0.019)
        eu = rng.random() < 0.4
        sp = bw * uniform(rng, 0.28, 0.4)
        prongs = []
        for sx in (-0.5, 0.5):
            if eu:
                prongs.append(_cyl(0.002, bhgt - 0.002, bhgt + pl, 12).apply_translation((sx * sp, 0.0, 0.0)))
            else:
                prongs.append(_box((sx * sp - 0.0008, -0.0032, bhgt - 0.002), (sx * sp + 0.0008, 0.0032, bhgt + pl)))
        port = _box((-0.006, -0.5 * bd - 0.01, 0.5 * bhgt - 0.0022), (0.006, -0.5 * bd + 0.008, 0.5 * bhgt + 0.0022))
        block = _cut(block, [port])
        ch = _union([block] + prongs)
        if kind == 1:  # prongs sideways: rotate so +z points to -y, rest on a side face
            ch = _xf(ch, _TO_AXIS["-y"])

        def paint(v):
            prong = v[:, 2] > bhgt + 1e-4 if kind == 0 else v[:, 1] < -bhgt - 1e-4
            return _paint(v, col, [(prong, SILVER)])
    else:
        bl = uniform(rng, 0.09, 0.14)
        bw = bl * uniform(rng, 0.45, 0.7)
        bt = uniform(rng, 0.014, 0.025)
        bank = _rbox(bw, bl, bt, r=0.2 * bw, bevel=0.35 * bt, steps=2)
        ports = [_box((x - 0.006, 0.5 * bl - 0.008, 0.5 * bt - 0.002), (x + 0.006, 0.5 * bl + 0.01, 0.5 * bt + 0.002))
                 for x in (-0.2 * bw, 0.2 * bw)]
        bank = _cut(bank, ports)
        leds = [_cyl(0.0012, bt - 0.001, bt + 0.0006, 8).apply_translation((x, 0.5 * bl - 0.02, 0.0))
                for x in np.linspace(-0.006, 0.006, 4)]
        ch = _union([bank] + leds)

        def paint(v):
            return _paint(v, col, [(v[:, 2] > bt + 1e-4, (60, 160, 255))])

    return _fit(ch, rng, mean_size, paint, w_mult=wm, h_mult=hm)


# --------------------------------------------------------------------------
# radio
# --------------------------------------------------------------------------


@register_generator("radio")
def generate_radio(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A portable radio facing -y: box with speaker grille, tuning window, knobs, antenna or handle.

    Parts: rounded body box, a round (p = 0.6) or slotted rectangular speaker-grille indent on the
    left of the front, a tuning-window recess and 1-3 knobs on the right, optional feet, and either
    a telescopic antenna (folded along the top or raised 15-40 deg, p = 0.45) or a carry handle
    (posts + swept bar, p = 0.35).  Varies: body proportions, grille type/size, knob count/size,
    antenna/handle, colours.
    """
    w = uniform(rng, 0.2, 0.28)
    d = w / uniform(rng, 2.0, 2.8)
    h = w * uniform(rng, 0.5, 0.7)
    body = _rbox(w, d, h, r=uniform(rng, 0.006, 0.02), bevel=uniform(rng, 0.003, 0.008), steps=1)
    gx = -0.5 * w + 0.5 * h * 0.9 + 0.01
    gz = 0.5 * h
    gdep = uniform(rng, 0.002, 0.004)
    cutters = []
    round_grille = rng.random() < 0.6
    if round_grille:
        gr = min(0.4 * h, 0.22 * w)
        gx = -0.5 * w + gr + 0.015
        cutters.append(_place(_cyl(gr, -0.01, gdep, 32), "-y", (gx, -0.5 * d + gdep, gz)))
        g_half = (gr, gr)
    else:
        gw, gh = 0.45 * w, 0.6 * h
        gx = -0.5 * w + 0.5 * gw + 0.015
        n = int(rng.integers(5, 10))
        zs = gz - 0.5 * gh + (np.arange(n) + 0.5) * gh / n
        sl = gh / n * 0.45
        lo = np.column_stack([np.full(n, gx - 0.5 * gw), np.full(n, -0.5 * d - 0.01), zs - 0.5 * sl])
        cutters.append(_boxes(lo, lo + (gw, 0.01 + gdep, sl)))
        g_half = (0.5 * gw, 0.5 * gh)
    tx0 = gx + g_half[0] + 0.01
    tx1 = 0.5 * w - 0.012
    cutters.append(_box((tx0, -0.5 * d - 0.01, 0.62 * h), (tx1, -0.5 * d + 0.0015, 0.85 * h)))
    body = _cut(body, cutters)
    parts = [body]
    nk = int(rng.integers(1, 4))
    kr = uniform(rng, 0.007, 0.013)
    for i in range(nk):
        kx = tx0 + (i + 0.5) * (tx1 - tx0) / nk
        parts.append(_place(_cyl(kr, -0.002, uniform(rng, 0.006, 0.014), 16), "-y", (kx, -0.5 * d, 0.3 * h)))
    extra = rng.random()
    if extra < 0.45:
        la = uniform(rng, 0.6, 0.95) * w
        pivot = np.array([0.5 * w - 0.015, 0.25 * d, h - 0.002])
        ang = math.radians(uniform(rng, 0.0, 5.0) if rng.random() < 0.5 else uniform(rng, 15.0, 40.0))
        tip = pivot + la * np.array([-math.cos(ang), 0.0, math.sin(ang)]) + np.array([0.0, 0.0, 0.004])
        parts += [_rod(pivot, tip, 0.0025, 10), _ball(pivot + (0, 0, 0.003), 0.005), _ball(tip, 0.0035)]
    elif extra < 0.8:
        hw = w * uniform(rng, 0.5, 0.8)
        hhh = h * uniform(rng, 0.15, 0.3)
        t = np.linspace(0.0, np.pi, 16)
        path = np.column_stack([0.5 * hw * np.cos(t), np.zeros_like(t), h - 0.004 + hhh * np.sin(t)])
        sec = _rrect(0.008, min(0.02, 0.8 * d), 0.003, 2)
        parts.append(_sweep(path, sec, (0.0, 1.0, 0.0)))
    radio = _union(parts)
    body_c, grille = _pick(rng, (((120, 80, 50), (40, 35, 30)), (SILVER, DARK), (BLACK, DARK), ((200, 40, 40), SILVER),
                                 ((220, 215, 190), (120, 100, 70)), (DARK, BLACK)))

    def paint(v):
        in_g = (np.abs(v[:, 0] - gx) < g_half[0] + 1e-4) & (np.abs(v[:, 2] - gz) < g_half[1] + 1e-4)
        in_g &= v[:, 1] > -0.5 * d + 1e-4
        in_g &= v[:, 1] < -0.5 * d + gdep + 1e-4
        return _paint(v, body_c, [(in_g, grille)])

    return _fit(radio, rng, mean_size, paint)
