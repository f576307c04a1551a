"""Independent geometric probes for mesh tests: exact ray/triangle hits and parity containment.

Written in plain numpy (Moller-Trumbore), so the tests do not depend on the ray-casting code under test.
"""

from __future__ import annotations

import numpy as np
import trimesh


def ray_hits(mesh: trimesh.Trimesh, origin, direction) -> np.ndarray:
    """Sorted distances of all ray/triangle hits (Moller-Trumbore, t > 0)."""
    tri = mesh.triangles
    o = np.asarray(origin, dtype=float)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    v0 = tri[:, 0]
    e1 = tri[:, 1] - v0
    e2 = tri[:, 2] - v0
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-20
    inv = np.zeros_like(det)
    inv[ok] = 1.0 / det[ok]
    tv = o - v0
    u = np.einsum("ij,ij->i", tv, p) * inv
    q = np.cross(tv, e1)
    v = (q @ d) * inv
    t = np.einsum("ij,ij->i", q, e2) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-12)
    return np.sort(t[hit])


#: Generic directions, so rays do not graze edges or vertices.
GENERIC_DIRECTIONS = [(0.2131, 0.1271, 0.9687), (-0.6113, 0.4237, -0.6684), (0.5351, -0.8012, 0.2679)]


def inside(mesh: trimesh.Trimesh, point) -> bool:
    """Parity point-in-solid test; all three generic directions must agree."""
    votes = [len(ray_hits(mesh, point, d)) % 2 == 1 for d in GENERIC_DIRECTIONS]
    assert len(set(votes)) == 1, f"ambiguous containment at {point}: {votes}"
    return votes[0]
