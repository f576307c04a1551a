"""The default procedural pool's collision parts and resting poses, computed ahead and shipped.

Every procedural pool mesh (`scene_gen.assets.pool`, pool seed 0, 8 variants per class: the
defaults) needs its exact convex split (`scene_gen.assets.convex_split`, 0.1-1 s a mesh) and, when
it is laid on its side, its resting poses (0.05-0.3 s). Both are cached on disk by mesh content, but
a fresh machine would pay them the first time each mesh enters a scene: 1-2 s per scene of a
first run. This table holds them for the default pool so that a fresh machine starts warm:

    scene_gen/data/pool_cache.npz
        split/<mesh digest>-<settings digest>/{vertices, faces, vertex_counts, face_counts}
            one decomposition cache entry of the generator's mesh (before UV seams are cut) (`scene_gen.assets.collision.DecompositionCache`), same arrays
        poses/<mesh digest>/{poses, probs}
            `scene_gen.scenes.layout.stable_rest_poses` of the mesh

Entries are exactly what the computation gives on this platform (float64, no rounding), so a scene
made from them has the same bytes as one made after computing them. A mesh whose digest is not in the
table (another pool seed, a changed generator) is computed and cached on disk as before; a test
checks that the table covers the current generators. Rebuild with `python -m scene_gen.assets.pool_cache`
(about 4 minutes on one core).
"""

from __future__ import annotations

import functools
import sys
from importlib import resources

import numpy as np

DATA = "data/pool_cache.npz"
POOL_SEED = 0
POOL_VARIANTS = 8
_enabled = True  # False while building the table: everything is computed


@functools.cache
def _table():
    """The open table (members are read on demand), or None when the package ships none."""
    ref = resources.files("scene_gen").joinpath(DATA)
    if not ref.is_file():
        return None
    with resources.as_file(ref) as path:
        return np.load(path, allow_pickle=False)


@functools.cache
def _members() -> frozenset[str]:
    table = _table()
    return frozenset(table.files) if table is not None else frozenset()


def shipped_split(digest: str, settings_digest: str) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The shipped convex parts [(vertices (V, 3) float64, faces (F, 3) int32), ...] of the mesh, or None."""
    key = f"split/{digest}-{settings_digest}"
    if not _enabled or f"{key}/vertices" not in _members():
        return None
    t = _table()
    verts, faces = t[f"{key}/vertices"], t[f"{key}/faces"]
    hulls, v0, f0 = [], 0, 0
    for nv, nf in zip(t[f"{key}/vertex_counts"].tolist(), t[f"{key}/face_counts"].tolist(), strict=True):
        hulls.append((verts[v0:v0 + nv], faces[f0:f0 + nf]))
        v0, f0 = v0 + nv, f0 + nf
    return hulls


def shipped_rest_poses(digest: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The shipped (poses (n, 4, 4) float64, probabilities (n,) float64) of the mesh, or None."""
    if not _enabled or f"poses/{digest}/poses" not in _members():
        return None
    t = _table()
    return np.array(t[f"poses/{digest}/poses"]), np.array(t[f"poses/{digest}/probs"])


def build(path) -> None:
    """Compute the default pool's entries (with an empty, private cache, so nothing stale is copied) and
    write the table to `path` atomically."""
    import os
    import tempfile

    from tqdm import tqdm

    global _enabled
    _enabled = False

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["TABLETOP_CACHE"] = tmp
        from scene_gen.assets.collision import DecompositionCache, mesh_digest
        from scene_gen.assets.library import procedural_class_names
        from scene_gen.assets.pool import pool_asset
        from scene_gen.scenes.layout import stable_rest_poses
        from toolkit.io import write_npz_atomic

        out: dict[str, np.ndarray] = {}
        cache = DecompositionCache()
        jobs = [(c, k) for c in procedural_class_names() for k in range(POOL_VARIANTS)]
        for class_name, k in tqdm(jobs, desc="pool meshes", unit="mesh"):
            asset = pool_asset(POOL_SEED, class_name, k)  # splits its (undressed) mesh into the private cache
            poses, probs = stable_rest_poses(asset)  # of the dressed asset, as scenes lay it down
            digest = mesh_digest(asset.vertices, asset.faces)
            out[f"poses/{digest}/poses"] = poses
            out[f"poses/{digest}/probs"] = probs
        for entry in sorted(cache.root.rglob("*.npz")):  # every split the pool needed, as stored
            with np.load(entry, allow_pickle=False) as z:
                for name in ("vertices", "faces", "vertex_counts", "face_counts"):
                    out[f"split/{entry.stem}/{name}"] = z[name]
        write_npz_atomic(path, out, compress=True)


if __name__ == "__main__":
    from scene_gen.assets import pool_cache  # the package's module, whose switch the cache lookups read

    target = sys.argv[1] if len(sys.argv) > 1 else str(resources.files("scene_gen").joinpath(DATA))
    pool_cache.build(target)
    print(f"wrote {target}")
