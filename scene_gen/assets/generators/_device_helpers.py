"""Shared helpers of the computing, audio, handheld, home_devices generators (split out of the former electronics.py).

Procedural generators: electronics classes.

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

from scene_gen.assets.shapes import clean, factor, finalize, revolve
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
