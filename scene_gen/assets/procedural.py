"""Procedural mesh generators for TO-Scene tabletop object classes.

Each generator builds one randomised instance of a class as a single
watertight :class:`trimesh.Trimesh` and is registered under its TO-Scene class
name, so that new classes (eventually all 52) can be added with
:func:`register_generator` without touching the callers.

Frame and unit conventions (shared by every generator):

* Units are metres; the frame is right-handed with **z up**.
* The object is in its canonical upright resting pose (a book lies flat,
  cups/bowls/plates stand on their base, the mug handle points towards +x,
  the file box's open top faces +z).
* After generation the mesh is translated so that its lowest point is at
  exactly ``z = 0`` and its axis-aligned bounding box is centred at
  ``x = y = 0``.
* The mesh is watertight, consistently wound with outward normals
  (positive volume), free of NaNs and of zero-area faces, and small
  (< 5,000 faces) because scenes ray-cast it many times.

Randomness comes only from the ``np.random.Generator`` passed in; the same
generator state yields a bit-identical mesh.  ``mean_size`` is the dataset's
mean axis-aligned box size ``(dx, dy, dz)`` for the class.  Every dimension is
sampled as ``mean * f`` with ``f ~ N(1, SIZE_SD)`` clipped to
``[SIZE_CLIP_LO, SIZE_CLIP_HI]``; rotationally symmetric objects use
``max(dx, dy)`` as the mean diameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import trimesh

__all__ = [
    "GeneratorFn",
    "MEAN_SIZES",
    "SIZE_CLIP_HI",
    "SIZE_CLIP_LO",
    "SIZE_SD",
    "generate_mesh",
    "generator_names",
    "register_generator",
]

GeneratorFn = Callable[[np.random.Generator, tuple[float, float, float]], trimesh.Trimesh]

#: Standard deviation of the multiplicative size factor of each dimension.
SIZE_SD = 0.11
#: Clip range of the multiplicative size factor.
SIZE_CLIP_LO = 0.7
SIZE_CLIP_HI = 1.3

#: TO-Scene mean axis-aligned box sizes (dx, dy, dz) in metres of the classes
#: that have a generator here (convenience defaults for callers).
MEAN_SIZES: dict[str, tuple[float, float, float]] = {
    "book": (0.206, 0.208, 0.042),
    "can": (0.075, 0.075, 0.126),
    "bowl": (0.158, 0.158, 0.063),
    "mug": (0.104, 0.106, 0.101),
    "plate": (0.230, 0.230, 0.024),
    "file_box": (0.284, 0.268, 0.274),
}

_REGISTRY: dict[str, GeneratorFn] = {}


# --------------------------------------------------------------------------
# registry
# --------------------------------------------------------------------------


def register_generator(class_name: str) -> Callable[[GeneratorFn], GeneratorFn]:
    """Decorator registering ``fn`` as the generator of ``class_name``.

    Raises ``ValueError`` if the name is empty or already registered.
    """
    if not isinstance(class_name, str) or not class_name:
        raise ValueError(f"class_name must be a non-empty string, got {class_name!r}")

    def decorator(fn: GeneratorFn) -> GeneratorFn:
        if class_name in _REGISTRY:
            raise ValueError(f"a generator for class {class_name!r} is already registered")
        _REGISTRY[class_name] = fn
        return fn

    return decorator


def generator_names() -> tuple[str, ...]:
    """Sorted names of all classes that have a registered generator."""
    return tuple(sorted(_REGISTRY))


def generate_mesh(
    class_name: str,
    rng: np.random.Generator,
    mean_size: tuple[float, float, float],
) -> trimesh.Trimesh:
    """Generate one random instance of ``class_name`` (see module docstring).

    Raises ``KeyError`` (listing the known names) for an unknown class and
    ``ValueError`` for a ``mean_size`` that is not three positive finite numbers.
    """
    try:
        fn = _REGISTRY[class_name]
    except KeyError:
        raise KeyError(
            f"no procedural generator for class {class_name!r}; "
            f"known classes: {', '.join(generator_names())}"
        ) from None
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    size = np.asarray(mean_size, dtype=np.float64)
    if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise ValueError(f"mean_size must be three positive finite numbers, got {mean_size!r}")
    return fn(rng, (float(size[0]), float(size[1]), float(size[2])))


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def _factor(rng: np.random.Generator, sd: float = SIZE_SD) -> float:
    """Multiplicative size factor ~ N(1, sd) clipped to the size clip range."""
    return float(np.clip(1.0 + sd * rng.standard_normal(), SIZE_CLIP_LO, SIZE_CLIP_HI))


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _finalize(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Translate so that min z == 0 exactly and the bbox is centred at x = y = 0."""
    lo, hi = mesh.bounds
    mesh.apply_translation([-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), -lo[2]])
    return mesh


def _revolve(profile: np.ndarray, sections: int) -> trimesh.Trimesh:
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
    start = 0
    end = 1 + m * n
    verts = np.vstack([[0.0, 0.0, prof[0, 1]], ring_verts.reshape(-1, 3), [0.0, 0.0, prof[-1, 1]]])

    k = np.arange(n)
    k1 = (k + 1) % n
    faces = []
    # bottom fan: axis start -> first ring
    r0 = 1 + k
    r0n = 1 + k1
    faces.append(np.column_stack([np.full(n, start), r0n, r0]))
    # quads between consecutive rings
    i = np.arange(m - 1)[:, None]
    a = 1 + i * n + k[None, :]
    b = 1 + i * n + k1[None, :]
    d = 1 + (i + 1) * n + k[None, :]
    e = 1 + (i + 1) * n + k1[None, :]
    faces.append(np.stack([a, b, d], axis=-1).reshape(-1, 3))
    faces.append(np.stack([b, e, d], axis=-1).reshape(-1, 3))
    # top fan: last ring -> axis end
    rl = 1 + (m - 1) * n + k
    rln = 1 + (m - 1) * n + k1
    faces.append(np.column_stack([rl, rln, np.full(n, end)]))
    return trimesh.Trimesh(vertices=verts, faces=np.vstack(faces), process=False)


def _bezier(p: np.ndarray, count: int, include_start: bool = False) -> np.ndarray:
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


def _shell_profile(mid: np.ndarray, thickness: float, cap_points: int = 6) -> np.ndarray:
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


def _stadium_tube(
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


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    """Axis-aligned box spanning ``lo`` .. ``hi``."""
    lo_a = np.asarray(lo, dtype=np.float64)
    hi_a = np.asarray(hi, dtype=np.float64)
    box = trimesh.creation.box(extents=hi_a - lo_a)
    box.apply_translation(0.5 * (lo_a + hi_a))
    return box


def _clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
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


# --------------------------------------------------------------------------
# generators
# --------------------------------------------------------------------------


@register_generator("book")
def generate_book(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed book lying flat: two cover boards, a spine and a page block.

    Built as the outer block minus a C-shaped slot so that the page block is
    recessed behind the covers on the head, tail and fore-edge (spine along
    -x side, long side along y).  Varies: the two horizontal sides (the mean
    horizontal size is split into a long and a short side with aspect ratio
    ~N(1.18, 0.05)), thickness (each side scaled by the clipped size factor,
    thickness clipped to 15-70 mm), cover board thickness and page recess.
    """
    mean_h = 0.5 * (mean_size[0] + mean_size[1])
    aspect = float(np.clip(rng.normal(1.18, 0.05), 1.06, 1.35))
    long0 = 2.0 * mean_h * aspect / (1.0 + aspect)
    short0 = 2.0 * mean_h / (1.0 + aspect)
    length = long0 * _factor(rng)  # along y (spine length)
    width = short0 * _factor(rng)  # along x
    if width > length:
        width, length = length, width
    thick = float(np.clip(mean_size[2] * _factor(rng, 0.2), 0.015, 0.07))
    cover = _uniform(rng, 0.0012, 0.003)
    recess = _uniform(rng, 0.0015, 0.004)
    spine = cover * _uniform(rng, 1.0, 1.6)
    d = 0.01  # overshoot of the cutters beyond the outer block

    outer = _box((0.0, 0.0, 0.0), (width, length, thick))
    slot = _box((spine, -d, cover), (width + d, length + d, thick - cover))
    pages = _box((spine - d, recess, cover - d), (width - recess, length - recess, thick - cover + d))
    cutter = trimesh.boolean.difference([slot, pages], engine="manifold")
    book = trimesh.boolean.difference([outer, cutter], engine="manifold")
    return _finalize(_clean(book))


@register_generator("can")
def generate_can(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed cylindrical can (revolved profile).

    With probability 0.75 a beverage/food-can profile: domed bottom standing on
    a narrower foot ring, bottom and top necks, a slightly narrower top rim
    bead and a recessed lid; otherwise a plain cylinder with small chamfers.
    Varies: diameter and height (clipped size factors), rim radius, neck
    heights, lid recess depth, dome depth and chamfer size.
    """
    diameter = max(mean_size[0], mean_size[1]) * _factor(rng)
    height = mean_size[2] * _factor(rng)
    r = 0.5 * diameter
    if rng.random() < 0.75:
        rb_out = r * _uniform(rng, 0.84, 0.92)
        rb_in = rb_out - r * _uniform(rng, 0.03, 0.06)
        dome = height * _uniform(rng, 0.02, 0.05)
        neck_b = height * _uniform(rng, 0.03, 0.07)
        neck_t = height * _uniform(rng, 0.04, 0.09)
        rim_r = r * _uniform(rng, 0.90, 0.96)
        rim_w = r * _uniform(rng, 0.04, 0.07)
        rim_h = height * _uniform(rng, 0.01, 0.02)
        lid = height * _uniform(rng, 0.015, 0.035)
        prof = [
            (0.0, dome),
            (rb_in, 0.0),
            (rb_out, 0.0),
            (r, neck_b),
            (r, height - neck_t),
            (rim_r, height - rim_h),
            (rim_r, height),
            (rim_r - rim_w, height),
            (rim_r - rim_w, height - lid),
            (0.0, height - lid),
        ]
    else:
        ch = min(r, height) * _uniform(rng, 0.03, 0.08)
        prof = [
            (0.0, 0.0),
            (r - ch, 0.0),
            (r, ch),
            (r, height - ch),
            (r - ch, height),
            (0.0, height),
        ]
    return _finalize(_revolve(np.asarray(prof), sections=48))


@register_generator("bowl")
def generate_bowl(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open-top bowl with wall thickness (one revolved closed profile).

    The mid-surface is a flat base disc followed by a cubic-Bezier curved wall
    up to the rim; it is offset to an outer wall and an inner wall joined by a
    rounded rim, so the revolved solid is watertight.  Varies: diameter and
    height (clipped size factors), base radius fraction, wall curvature
    (Bezier handle lengths), rim flare and wall thickness (2.5-6 mm).
    """
    diameter = max(mean_size[0], mean_size[1]) * _factor(rng)
    height = mean_size[2] * _factor(rng)
    t = _uniform(rng, 0.0025, 0.006)
    R = 0.5 * diameter - 0.5 * t
    H = height - 0.5 * t
    z0 = 0.5 * t
    rb = R * _uniform(rng, 0.25, 0.5)
    a1 = _uniform(rng, 0.25, 0.7)
    a2 = _uniform(rng, 0.3, 0.75)
    flare = _uniform(rng, 0.0, 0.3)
    ctrl = np.array(
        [
            (rb, z0),
            (rb + a1 * (R - rb), z0),
            (R - flare * (R - rb) * 0.5, z0 + a2 * (H - z0)),
            (R, H),
        ]
    )
    mid = np.vstack([[(0.0, z0)], _bezier(ctrl, 16, include_start=True)])
    prof = _shell_profile(mid, t)
    return _finalize(_revolve(prof, sections=48))


@register_generator("plate")
def generate_plate(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A shallow plate with a flat well and a raised rim, with wall thickness.

    Mid-surface: flat well disc, cubic-Bezier rise to the rim (ending nearly
    horizontal like a plate's marly), offset to both sides and closed by a
    rounded edge, then revolved.  Varies: diameter and height (clipped size
    factors), well radius fraction, rim curve shape and thickness (3-6 mm).
    """
    diameter = max(mean_size[0], mean_size[1]) * _factor(rng)
    height = mean_size[2] * _factor(rng)
    t = min(_uniform(rng, 0.003, 0.006), 0.4 * height)
    R = 0.5 * diameter - 0.5 * t
    H = height - t
    z0 = 0.5 * t
    rw = R * _uniform(rng, 0.45, 0.7)
    a1 = _uniform(rng, 0.2, 0.5)
    a2 = _uniform(rng, 0.1, 0.45)
    ctrl = np.array(
        [
            (rw, z0),
            (rw + a1 * (R - rw), z0),
            (R - a2 * (R - rw), H + 0.5 * t),
            (R, H + 0.5 * t),
        ]
    )
    mid = np.vstack([[(0.0, z0)], _bezier(ctrl, 14, include_start=True)])
    prof = _shell_profile(mid, t)
    return _finalize(_revolve(prof, sections=56))


@register_generator("mug")
def generate_mug(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A mug: revolved cup with wall thickness and a base, plus a handle.

    The cup is a revolved outer solid (slight taper, rounded bottom edge)
    unioned with a stadium-shaped (D-loop) handle tube of circular section on
    the +x side, then minus a revolved cavity, leaving a flat rim, a wall and
    a thick base; the result is one watertight genus-1 solid (manifold
    booleans).  Varies:
    cup diameter (the horizontal mean is split so that the bbox with handle
    is ~1.21x the diameter), height, taper, wall and base thickness, handle
    protrusion, height, vertical position and tube radius.
    """
    mean_h = 0.5 * (mean_size[0] + mean_size[1])
    ratio = float(np.clip(rng.normal(1.21, 0.03), 1.16, 1.3))  # bbox dx / cup diameter
    diameter = 2.0 * mean_h / (1.0 + ratio) * _factor(rng)
    height = mean_size[2] * _factor(rng)
    r_top = 0.5 * diameter
    r_bot = r_top * _uniform(rng, 0.85, 1.0)
    wall = _uniform(rng, 0.0025, 0.005)
    base = _uniform(rng, 0.004, 0.009)
    fil = min(r_bot, height) * _uniform(rng, 0.05, 0.12)

    def radius(z: float) -> float:
        return r_bot + (r_top - r_bot) * z / height

    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    outer = np.vstack(
        [
            [(0.0, 0.0), (r_bot - fil, 0.0)],
            np.column_stack([r_bot - fil + fil * np.sin(arc), fil - fil * np.cos(arc)]),
            [(radius(fil), fil), (r_top, height), (0.0, height)],
        ]
    )
    ri_b = r_bot - wall
    ri_t = r_top - wall
    margin = 0.01
    fil_i = max(fil - wall, 0.002)
    ri_m = ri_t + (ri_t - ri_b) * margin / (height - base)
    cavity = np.vstack(
        [
            [(0.0, base), (ri_b - fil_i, base)],
            np.column_stack([ri_b - fil_i + fil_i * np.sin(arc), base + fil_i - fil_i * np.cos(arc)]),
            [(ri_b + (ri_t - ri_b) * fil_i / (height - base), base + fil_i), (ri_m, height + margin), (0.0, height + margin)],
        ]
    )
    body = _revolve(outer, sections=40)
    hole = _revolve(cavity, sections=40)

    # handle: stadium loop in the xz plane centred on the outer wall surface;
    # its inner half lies in the wall/cavity and is absorbed/removed below
    zc = height * _uniform(rng, 0.5, 0.58)
    rw = radius(zc)
    protrude = ratio * diameter - r_top - rw  # handle's outermost x beyond the wall
    tube = min(_uniform(rng, 0.0042, 0.0065), 0.3 * protrude)
    loop_r = protrude - tube
    span = height * _uniform(rng, 0.5, 0.7)  # outer vertical extent of the handle
    hs = max(0.5 * span - loop_r - tube, 0.0)
    top_clear = height - 0.004 - (hs + loop_r + tube)
    bottom_clear = base + 0.002 + hs + loop_r + tube
    zc = float(np.clip(zc, bottom_clear, max(bottom_clear, top_clear)))
    rw = radius(zc)
    handle = _stadium_tube((rw, 0.0, zc), loop_r, hs, tube, n_arc=12, nv=10)

    solid = trimesh.boolean.union([body, handle], engine="manifold")
    mug = trimesh.boolean.difference([solid, hole], engine="manifold")
    return _finalize(_clean(mug))


@register_generator("file_box")
def generate_file_box(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open-top magazine-file / storage box with a base.

    Outer box minus an inner box (walls 4-6 mm, base 4-8 mm, open top); with
    probability 0.5 also minus a slanted half-space so that the front (-x)
    wall is lower and the side walls are cut diagonally.  Varies: the three
    outer dimensions (clipped size factors), wall and base thickness and the
    slant (front height fraction 0.35-0.65, start of full height 0.3-0.7).
    """
    dx = mean_size[0] * _factor(rng)
    dy = mean_size[1] * _factor(rng)
    dz = mean_size[2] * _factor(rng)
    wall = _uniform(rng, 0.004, 0.006)
    base = _uniform(rng, 0.004, 0.008)
    d = 0.02
    outer = _box((-0.5 * dx, -0.5 * dy, 0.0), (0.5 * dx, 0.5 * dy, dz))
    inner = _box((-0.5 * dx + wall, -0.5 * dy + wall, base), (0.5 * dx - wall, 0.5 * dy - wall, dz + d))
    parts = [outer, inner]
    if rng.random() < 0.5:
        z_front = dz * _uniform(rng, 0.35, 0.65)
        x_full = -0.5 * dx + dx * _uniform(rng, 0.3, 0.7)
        angle = math.atan2(dz - z_front, x_full + 0.5 * dx)
        big = 4.0 * max(dx, dy, dz)
        cut = trimesh.creation.box(extents=(big, big, big))
        # bottom face of the cutter on the plane through (-dx/2, z_front) and (x_full, dz)
        cut.apply_translation((0.0, 0.0, 0.5 * big))
        rot = trimesh.transformations.rotation_matrix(-angle, (0.0, 1.0, 0.0))
        cut.apply_transform(rot)
        cut.apply_translation((-0.5 * dx, 0.0, z_front))
        parts.append(cut)
    box = trimesh.boolean.difference(parts, engine="manifold")
    return _finalize(_clean(box))
