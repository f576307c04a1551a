"""Convex collision parts of a closed mesh by exact plane splits (no CoACD): ~0.1 s per procedural mesh.

Procedural meshes are closed manifolds made by manifold booleans, so they can be cut exactly: a piece
is the solid intersected with a convex cell, computed by manifold3d's `split_by_plane`, which closes
each cut with caps. The pieces always add up to the solid exactly; only the convex hull of a piece
adds volume, its "excess" (hull volume minus piece volume: the part of a cavity, notch or gap the
hull bridges). Physics collides with the hulls.

Greedy best-first: the piece with the largest excess is cut, until every piece is convex enough
(excess at most `excess_share` of the whole solid's volume, or spread over its hull surface thinner
than `gap_depth`) or `max_parts` pieces exist. The cut is the candidate plane (through the piece's
box centre with normal x, y, z, x+y or x-y; through the vertical axis and the piece's centroid;
across its longest side at eighths) whose two exact pieces have the smallest total hull volume.
Thin revolved walls (bowls, vases, pans, hats) defeat such cuts; when they do not converge and the
solid, turned by 45 degrees about the vertical axis through the middle of its base, mostly matches
itself, it is first cut into `sectors` sectors about that axis, each then cut across its height,
thickness and diagonals, and the result with the smaller total hull volume is kept. So a mug's or
bowl's cavity, the inside of a box and the gap under a laptop lid stay free.

The mesh is first simplified (manifold3d, `simplify` metres); parts are clipped to the mesh's box.
Deterministic: no randomness, ties break in candidate order. Frame and units are the mesh's (metres).
"""

from __future__ import annotations

import hashlib
import heapq
import json
from dataclasses import asdict, dataclass

import numpy as np
from manifold3d import Manifold, Mesh
from scipy.spatial import ConvexHull, QhullError

from toolkit.contracts import ConvexPart

#: Bump when the splitting changes, so cached parts of an older method are not reused.
METHOD_VERSION = 2
_AXES = np.eye(3)
_DIAGONALS = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0]]) / np.sqrt(2.0)
#: Positions (share of the box) of extra cuts across the longest side of a piece.
_FRACTIONS = (0.125, 0.25, 0.375, 0.625, 0.75, 0.875)


@dataclass(frozen=True)
class SplitSettings:
    """Attributes:
    max_parts: at most this many convex parts.
    excess_share: a piece is convex enough when its hull adds at most this share of the solid's volume...
    gap_depth: ... or when the volume its hull adds, spread over the hull's surface, is thinner than this (m).
    max_parts_revolved: the same for a (mostly) revolved mesh (one that, turned by 45 degrees about z,
        differs from itself by at most `revolved_share` of its volume) when plain cuts do not converge:
        it is first cut into `sectors` sectors, and the result with the smaller hull volume is kept.
    simplify: the mesh is first simplified by manifold3d within this distance (m).
    convex_ratio: a mesh with at least this share of its hull's volume is its hull (one part).
    min_volume: hulls smaller than this (m^3) are dropped (slivers a cut may shave off).
    """

    max_parts: int = 24
    max_parts_revolved: int = 64
    sectors: int = 16
    revolved_share: float = 0.6
    simplify: float = 0.0005
    excess_share: float = 0.01
    gap_depth: float = 0.0008
    min_volume: float = 1e-9
    convex_ratio: float = 0.95

    def digest(self) -> str:
        """Cache key of these settings and of the method's version."""
        text = json.dumps({"method": "convex_split", "version": METHOD_VERSION, **asdict(self)}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class _Piece:
    solid: Manifold
    hull: Manifold
    volume: float
    hull_volume: float
    _points: np.ndarray | None = None

    @property
    def excess(self) -> float:
        return max(self.hull_volume - self.volume, 0.0)

    @property
    def points(self) -> np.ndarray:
        """(N, 3) the piece's vertices (read out of manifold3d on first use)."""
        if self._points is None:
            self._points = np.asarray(self.solid.to_mesh().vert_properties, dtype=np.float64)[:, :3]
        return self._points


def _piece(solid: Manifold) -> _Piece:
    hull = solid.hull()
    return _Piece(solid, hull, float(solid.volume()), float(hull.volume()))


def _candidates(p: _Piece, revolved: bool) -> list[tuple[np.ndarray, float]]:
    """Cut planes (n, d), meaning n . x = d, to try on a piece."""
    pts = p.points
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    g = pts.mean(axis=0)
    r = float(np.hypot(g[0], g[1]))
    if revolved and r > 1e-4:
        # a sector of a revolved wall: cut across its height, through its thickness, along its diagonals
        # in the (radius, z) plane, or into two narrower sectors
        radial = np.array([g[0] / r, g[1] / r, 0.0])
        tangent = np.array([-radial[1], radial[0], 0.0])
        normals = [_AXES[2], radial, (radial + _AXES[2]) / np.sqrt(2.0), (radial - _AXES[2]) / np.sqrt(2.0)]
        out = [(n, float(n @ centre)) for n in normals] + [(tangent, 0.0)]
    else:
        out = [(n, float(n @ centre)) for n in _AXES] + [(n, float(n @ centre)) for n in _DIAGONALS]
        if r > 1e-3:
            out.append((np.array([-g[1] / r, g[0] / r, 0.0]), 0.0))
        k = int(np.argmax(hi - lo))  # more cuts across the longest side (a bottle's shoulder, a lamp's arm)
        out += [(_AXES[k], float(lo[k] + f * (hi[k] - lo[k]))) for f in _FRACTIONS]
    return out


def _split(p: _Piece, revolved: bool) -> tuple[_Piece, _Piece] | None:
    """The exact two pieces of the candidate cut with the smallest total hull volume."""
    best, best_score = None, np.inf
    for n, d in _candidates(p, revolved):
        a, b = p.solid.split_by_plane(tuple(float(x) for x in n), float(d))
        if a.is_empty() or b.is_empty():
            continue
        pa, pb = _piece(a), _piece(b)
        score = pa.hull_volume + pb.hull_volume
        if score < best_score - 1e-15:
            best, best_score = (pa, pb), score
    return best


def _sectors(solid: Manifold, count: int) -> list[Manifold]:
    """The solid cut into `count` (a power of two) equal sectors about the z axis by binary radial cuts."""
    pieces = [(solid, -0.5 * np.pi, 1.5 * np.pi)]  # (piece, start angle, end angle)
    while len(pieces) < count:
        out = []
        for piece, a0, a1 in pieces:
            mid = 0.5 * (a0 + a1)
            n = (-np.sin(mid), np.cos(mid), 0.0)  # n . x >= 0: angles above mid
            above, below = piece.split_by_plane(n, 0.0)
            out += [(below, a0, mid), (above, mid, a1)]
        pieces = out
    return [p for p, _, _ in pieces if not p.is_empty()]


def _revolved(solid: Manifold, share: float) -> bool:
    """Whether the solid is (mostly) a solid of revolution about the z axis: turned by 45 degrees about
    z, it differs from itself by at most `share` of its volume (a handle or a spout may break symmetry)."""
    turned = solid.rotate((0.0, 0.0, 45.0))
    return float((solid - turned).volume()) <= share * float(solid.volume())


def _fits(p: _Piece, total: float, s: SplitSettings) -> bool:
    """Whether the piece's hull adds little: at most `excess_share` of the solid's volume, or a layer
    thinner than `gap_depth` spread over the hull's surface."""
    if p.excess <= s.excess_share * total:
        return True
    area = float(p.hull.surface_area())
    return area > 0 and p.excess / area <= s.gap_depth


def _greedy(starts: list[_Piece], revolved: bool, max_parts: int, total: float, s: SplitSettings) -> list[_Piece]:
    """Best-first: cut the piece with the largest excess until all fit or `max_parts` pieces exist."""
    done: list[_Piece] = []
    heap = [(-p.excess, i, p) for i, p in enumerate(starts)]
    heapq.heapify(heap)
    counter = len(heap)
    while heap:
        _, _, p = heapq.heappop(heap)
        if _fits(p, total, s) or len(done) + len(heap) + 2 > max_parts:
            done.append(p)
            continue
        pair = _split(p, revolved)
        if pair is None:
            done.append(p)
            continue
        for q in pair:
            heapq.heappush(heap, (-q.excess, counter, q))
            counter += 1
    return done


def split_convex(vertices: np.ndarray, faces: np.ndarray, settings: SplitSettings = SplitSettings()) -> tuple[ConvexPart, ...]:
    """Convex parts of the closed mesh (`vertices` (V, 3) metres, `faces` (F, 3) outward), see the module doc.

    Returns ConvexPart items (hull vertices (N, 3) float64 and outward hull faces (M, 3) int32, in the
    mesh frame), largest first. Raises ValueError for a mesh that is not a closed manifold.
    """
    mesh = Mesh(vert_properties=np.ascontiguousarray(vertices, dtype=np.float32),
                tri_verts=np.ascontiguousarray(faces, dtype=np.uint32))
    solid = Manifold(mesh=mesh)
    if solid.is_empty() or solid.volume() <= 0:
        raise ValueError(f"split_convex: not a closed manifold with positive volume ({solid.status()})")
    box_lo, box_hi = np.min(vertices, axis=0), np.max(vertices, axis=0)
    solid = solid.simplify(settings.simplify)
    root = _piece(solid)
    total = root.volume
    if total >= settings.convex_ratio * root.hull_volume:  # nearly convex: its hull (as settling did before)
        done = [root]
    else:
        done = _greedy([root], False, settings.max_parts, total, settings)
    if len(done) >= settings.max_parts - 1 and not all(_fits(p, total, settings) for p in done):
        # the plain cuts did not converge: a (partly) revolved wall may split better into sectors first
        # its axis: through the middle of its base (a handle moves the box centre off a pan's axis)
        v = np.asarray(vertices, dtype=np.float64)
        base = v[v[:, 2] <= v[:, 2].min() + 0.05 * np.ptp(v[:, 2])]
        axis = (float(base[:, 0].mean()), float(base[:, 1].mean()), 0.0)
        centred = solid.translate(tuple(-a for a in axis))
        if _revolved(centred, settings.revolved_share):
            sectors = [_piece(p) for p in _sectors(centred, settings.sectors)]
            alt = _greedy(sectors, True, settings.max_parts_revolved, total, settings)
            if sum(p.hull_volume for p in alt) < sum(p.hull_volume for p in done):
                for p in alt:
                    p.hull = p.hull.translate(axis)
                done = alt
    parts = []
    for p in sorted(done, key=lambda q: -q.hull_volume):
        if p.hull_volume < settings.min_volume:
            continue
        out = p.hull.to_mesh()
        # simplification may move a vertex by a fraction of its tolerance: keep parts inside the mesh's
        # box, so an object rests on its lowest vertex exactly
        v = np.clip(np.asarray(out.vert_properties, dtype=np.float64)[:, :3], box_lo, box_hi)
        part = _hull_part(v)
        if part is not None:
            parts.append(part)
    return tuple(parts)


def _hull_part(points: np.ndarray) -> ConvexPart | None:
    """The convex hull of `points` as a ConvexPart (its own vertices, outward triangles), None if flat."""
    try:
        hull = ConvexHull(points)
    except QhullError:
        return None
    used, inverse = np.unique(hull.simplices, return_inverse=True)
    v = points[used]
    f = inverse.reshape(-1, 3)
    tri = v[f]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inward = np.einsum("ij,ij->i", normal, tri.mean(axis=1) - v.mean(axis=0)) < 0
    f[inward] = f[inward][:, ::-1]
    return ConvexPart(vertices=v, faces=f.astype(np.int32)) if len(v) >= 4 else None


def cached_split_convex(vertices: np.ndarray, faces: np.ndarray, settings: SplitSettings = SplitSettings(),
                        cache=None) -> tuple[ConvexPart, ...]:
    """`split_convex`, cached on disk by mesh content (see scene_gen.assets.collision.DecompositionCache)."""
    from scene_gen.assets.collision import DecompositionCache

    cache = cache or DecompositionCache()

    def compute(v, f):
        return [(p.vertices, p.faces) for p in split_convex(v, f, settings)]

    result = cache.cached(vertices, faces, settings, compute)
    return tuple(ConvexPart(vertices=v, faces=f) for v, f in result.hulls)
