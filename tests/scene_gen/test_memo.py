"""Per-mesh memos: a hit returns what a fresh computation gives, keys follow content, resting poses persist."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from scene_gen.assets.collision import convex_hull_parts, mesh_digest
from scene_gen.assets.memo import ContentMemo, mesh_key
from scene_gen.assets.physics import _physical_properties_or_hull, physical_properties_or_hull
from scene_gen.scenes import layout
from toolkit.contracts import MeshAsset


def _asset(name="box", extents=(0.1, 0.06, 0.03)) -> MeshAsset:
    m = trimesh.creation.box(extents)
    v = m.vertices - [0, 0, m.vertices[:, 2].min()]
    return MeshAsset(name=name, class_id=1, vertices=v, faces=m.faces.astype(np.int32),
                     vertex_colors=np.full((8, 3), 128, np.uint8))


def test_memo_keys_follow_content_and_evict_least_recent():
    a = np.zeros((4, 3))
    b = a.copy()
    b[0, 0] = 1e-9
    f = np.zeros((1, 3), np.int32)
    assert mesh_key(a, f) == mesh_key(a.copy(), f.copy()) != mesh_key(b, f)
    calls = []
    memo = ContentMemo(size=2)
    for k in ("x", "y", "x", "z", "y"):
        memo.get(k, lambda k=k: calls.append(k) or k.upper())
    assert calls == ["x", "y", "z", "y"]  # "x" hit once; "y" was the least recent when "z" came in
    assert len(memo) == 2


def test_memoised_hull_and_properties_equal_fresh_ones():
    asset = _asset()
    (v1, f1), = convex_hull_parts(asset.vertices, asset.faces)
    (v2, f2), = convex_hull_parts(asset.vertices.copy(), asset.faces.copy())
    assert v1 is v2 and not v1.flags.writeable  # shared, so nobody may change it
    fresh = trimesh.Trimesh(asset.vertices, asset.faces).convex_hull
    assert np.isclose(trimesh.Trimesh(v1, f1).volume, fresh.volume)
    props, hull = physical_properties_or_hull(asset.vertices, asset.faces, 500.0, 0.7)
    assert (props, hull) == _physical_properties_or_hull(asset.vertices, asset.faces, 500.0, 0.7)
    assert props.mass == pytest.approx(500.0 * 0.1 * 0.06 * 0.03)
    other, _ = physical_properties_or_hull(asset.vertices, asset.faces, 1000.0, 0.7)
    assert other.mass == pytest.approx(2 * props.mass)  # density is part of the key


def test_resting_poses_are_kept_on_disk_and_a_damaged_entry_is_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("TABLETOP_CACHE", str(tmp_path))
    layout._REST_POSES.clear()
    asset = _asset("slab", (0.2, 0.1, 0.02))
    poses, probs = layout.cached_stable_rest_poses(asset)
    path = layout.rest_pose_cache_dir() / f"{mesh_digest(asset.vertices, asset.faces)}.v{layout.REST_POSE_CACHE_FORMAT}.npz"
    assert path.is_file()
    # a new process (empty memo) reads the file instead of computing
    layout._REST_POSES.clear()
    monkeypatch.setattr(layout, "stable_rest_poses", lambda a: pytest.fail("recomputed although cached"))
    again, again_p = layout.cached_stable_rest_poses(asset)
    np.testing.assert_array_equal(again, poses)
    np.testing.assert_array_equal(again_p, probs)
    # the most likely pose of a flat slab lies it on its largest face: height 2 cm
    T = poses[np.argmax(probs)]
    z = (asset.vertices @ T[:3, :3].T + T[:3, 3])[:, 2]
    assert z.min() == pytest.approx(0.0, abs=1e-9) and z.max() == pytest.approx(0.02, abs=1e-6)
    # damaged: computed again and rewritten
    path.write_bytes(b"not an npz")
    layout._REST_POSES.clear()
    monkeypatch.undo()
    monkeypatch.setenv("TABLETOP_CACHE", str(tmp_path))
    third, _ = layout.cached_stable_rest_poses(asset)
    np.testing.assert_array_equal(third, poses)
    with np.load(path) as z:
        np.testing.assert_array_equal(z["poses"], poses)
