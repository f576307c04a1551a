"""The convex parts shipped for the YCB meshes: they fit the mesh they were made for, and only that mesh."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from scene_gen.assets.ycb import ycb_object_names
from scene_gen.assets.ycb_assets import ycb_asset, ycb_mesh_asset
from scene_gen.assets.ycb_hulls import shipped_ycb_parts


def test_every_ycb_object_has_shipped_parts():
    names = ycb_object_names()
    assert len(names) == 78
    assert all(ycb_asset(n).collision for n in names)


@pytest.mark.parametrize("name", ["011_banana", "025_mug", "065-a_cups", "003_cracker_box", "035_power_drill"])
def test_parts_fit_the_mesh(name):
    asset = ycb_asset(name)
    mesh = trimesh.Trimesh(asset.vertices, asset.faces, process=False)
    surface, _ = trimesh.sample.sample_surface(mesh, 3000, seed=0)
    hulls = [trimesh.Trimesh(p.vertices, p.faces, process=False) for p in asset.collision]
    # distance of each surface sample to the nearest part (0 inside one)
    dist = np.full(len(surface), np.inf)
    for h in hulls:
        inside = h.contains(surface)
        d = np.where(inside, 0.0, np.abs(trimesh.proximity.signed_distance(h, surface)))
        dist = np.minimum(dist, d)
    assert np.quantile(dist, 0.99) < 0.004, np.quantile(dist, 0.99)  # the parts cover the surface
    # and they do not bloat it: their joint box stays within a few mm of the mesh's box
    lo = np.min([h.bounds[0] for h in hulls], axis=0)
    hi = np.max([h.bounds[1] for h in hulls], axis=0)
    np.testing.assert_allclose(lo, mesh.bounds[0], atol=0.005)
    np.testing.assert_allclose(hi, mesh.bounds[1], atol=0.005)


def test_parts_are_only_used_for_the_mesh_they_were_made_for():
    asset = ycb_mesh_asset("025_mug")
    assert shipped_ycb_parts("025_mug", asset)
    moved = replace(asset, vertices=asset.vertices * 1.01)  # another release of the mesh
    assert shipped_ycb_parts("025_mug", moved) == ()
    assert shipped_ycb_parts("no_such_object", asset) == ()
