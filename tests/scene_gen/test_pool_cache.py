"""The shipped pool table: covers the current generators' default pool and equals what computing gives."""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.assets import convex_split, pool_cache
from scene_gen.assets.collision import mesh_digest
from scene_gen.assets.convex_split import SplitSettings, split_convex
from scene_gen.assets.library import procedural_asset, procedural_class_names
from scene_gen.assets.procedural import generate_mesh
from scene_gen.scenes import layout
from toolkit.seeding import make_rng
from toolkit.taxonomy import tabletop_class


def _pool_mesh(class_name: str, variant: int):
    """The default pool's mesh of (class, variant), its collision taken from wherever it comes from."""
    return procedural_asset(class_name, make_rng(pool_cache.POOL_SEED, "pool", class_name, variant),
                            tag=f"pool{pool_cache.POOL_SEED}-{variant}")


def _undressed(class_name: str, variant: int):
    """The generator's mesh that procedural_asset splits (before appearance cuts UV seams)."""
    rng = make_rng(pool_cache.POOL_SEED, "pool", class_name, variant)
    return generate_mesh(class_name, rng, tabletop_class(class_name).mean_size)


def test_the_table_covers_every_class_of_the_default_pool():
    settings = SplitSettings().digest()
    missing = []
    for name in procedural_class_names():
        for variant in (0, pool_cache.POOL_VARIANTS - 1):
            a, mesh = _pool_mesh(name, variant), _undressed(name, variant)
            if (pool_cache.shipped_split(mesh_digest(mesh.vertices, mesh.faces), settings) is None
                    or pool_cache.shipped_rest_poses(mesh_digest(a.vertices, a.faces)) is None):
                missing.append(f"{name}/{variant}")
    assert not missing, f"stale scene_gen/data/pool_cache.npz (run python -m scene_gen.assets.pool_cache): {missing}"


@pytest.mark.parametrize("class_name", ["mug", "bowl", "book"])
def test_shipped_entries_equal_a_fresh_computation(class_name):
    a, mesh = _pool_mesh(class_name, 3), _undressed(class_name, 3)
    shipped = pool_cache.shipped_split(mesh_digest(mesh.vertices, mesh.faces), SplitSettings().digest())
    fresh = split_convex(mesh.vertices, mesh.faces, SplitSettings())
    assert len(shipped) == len(fresh) > 0
    for (v, f), part in zip(shipped, fresh, strict=True):
        np.testing.assert_array_equal(v, part.vertices)
        np.testing.assert_array_equal(f, part.faces)
    poses, probs = pool_cache.shipped_rest_poses(mesh_digest(a.vertices, a.faces))
    fresh_poses, fresh_probs = layout.stable_rest_poses(a)
    np.testing.assert_array_equal(poses, fresh_poses)
    np.testing.assert_array_equal(probs, fresh_probs)


def test_a_fresh_machine_splits_no_pool_mesh(tmp_path, monkeypatch):
    monkeypatch.setenv("TABLETOP_CACHE", str(tmp_path))  # an empty cache
    layout._REST_POSES.clear()
    monkeypatch.setattr(convex_split, "split_convex", lambda *a, **k: pytest.fail("split a shipped pool mesh"))
    monkeypatch.setattr(layout, "stable_rest_poses", lambda *a, **k: pytest.fail("computed shipped resting poses"))
    for name in ("mug", "plate", "laptop"):
        a = _pool_mesh(name, 5)
        assert len(a.collision) >= 1
        layout.cached_stable_rest_poses(a)
    assert not any(tmp_path.rglob("*.npz"))  # nothing had to be computed and stored
