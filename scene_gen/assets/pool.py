"""A deterministic pool of procedural assets: `variants` instances per class, shared by scenes.

Scenes draw (class, variant) pairs instead of making a fresh mesh each time. Their collision
geometry (CoACD, cached on disk by content) is then computed once per pool member, not once per
scene, and the same pool seed gives the same meshes on every machine. Variant k of class c is
`procedural_asset(c, make_rng(pool_seed, "pool", c, k))`. The pool seed is independent of the run
seed, so many runs share one warm collision cache.
"""

from __future__ import annotations

import functools

from scene_gen.assets.library import procedural_asset
from toolkit.contracts import MeshAsset
from toolkit.seeding import make_rng


@functools.lru_cache(maxsize=4096)
def pool_asset(pool_seed: int, class_name: str, variant: int) -> MeshAsset:
    """Variant `variant` of `class_name` in the pool of `pool_seed` (cached in memory per process)."""
    return procedural_asset(class_name, make_rng(pool_seed, "pool", class_name, variant), tag=f"pool{pool_seed}-{variant}")
