"""Convex collision parts of procedural meshes (scene_gen.assets.convex_split) against their visual meshes.

Independent checks: the exact union of the parts' hulls (manifold3d booleans) against the mesh volume,
trimesh's point-to-surface distances for samples of both surfaces, and containment of a point in a
cup's cavity, plus a physics check that a ball dropped into a bowl stays inside with the shipped parts.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from manifold3d import Manifold, Mesh, OpType

from scene_gen.assets.convex_split import SplitSettings, cached_split_convex, split_convex
from scene_gen.assets.procedural import generate_mesh, generator_names
from toolkit.taxonomy import tabletop_class

#: Union of the hulls minus the mesh volume, per m^2 of mesh surface (a mean depth, m), and the 95th
#: percentile of how far samples of the hulls' surfaces outside the mesh lie from it (m).
MEAN_EXCESS = 0.004
FAR = 0.010
#: Classes whose hulls bridge a narrow gap the greedy cuts leave (a bag's handle loops, a candle's
#: holder rim): their own (mean, far) bounds.
LOOSE = {"bag": (0.004, 0.020), "candle": (0.004, 0.015)}


def _mesh(name: str, seed: int = 0) -> trimesh.Trimesh:
    return generate_mesh(name, np.random.default_rng(seed), tabletop_class(name).mean_size)


def _manifold(v, f) -> Manifold:
    return Manifold(mesh=Mesh(vert_properties=np.asarray(v, np.float32), tri_verts=np.asarray(f, np.uint32)))


def _halfspaces(part) -> tuple[np.ndarray, np.ndarray]:
    tri = part.vertices[part.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    return n, np.einsum("ij,ij->i", n, tri[:, 0])


def _outside_distance(points: np.ndarray, parts) -> np.ndarray:
    """(P,) lower bound of each point's distance outside the union of the parts (<= 0: inside one)."""
    best = np.full(len(points), np.inf)
    for p in parts:
        n, d = _halfspaces(p)
        best = np.minimum(best, (points @ n.T - d).max(axis=1))
    return best


@pytest.mark.parametrize("name", generator_names())
def test_parts_cover_the_mesh_and_stay_close_to_it(name):
    mesh = _mesh(name)
    parts = split_convex(mesh.vertices, mesh.faces)
    assert 1 <= len(parts) <= SplitSettings().max_parts_revolved
    for p in parts:  # convex and outward: every vertex on the inner side of every face plane
        n, d = _halfspaces(p)
        assert (p.vertices @ n.T - d).max() < 1e-6
    union = Manifold.batch_boolean([_manifold(p.vertices, p.faces) for p in parts], OpType.Add)
    solid = _manifold(mesh.vertices, mesh.faces)
    covered = (solid - union).volume()
    assert covered <= 0.03 * mesh.volume, f"{name}: {covered / mesh.volume:.1%} of the mesh is outside every part"
    excess = (union.volume() - solid.volume()) / mesh.area
    mean_bound, far_bound = LOOSE.get(name, (MEAN_EXCESS, FAR))
    assert excess <= mean_bound, f"{name}: parts add {excess * 1e3:.2f} mm per m^2 of surface"
    # samples of the visual surface lie within 2 mm of some part
    surface, _ = trimesh.sample.sample_surface(mesh, 1500, seed=0)
    assert np.quantile(_outside_distance(surface, parts), 0.99) < 0.002, name
    # samples of the parts' surfaces that lie outside the mesh are near its surface; those on the resting
    # plane z = 0 are left out: a hull spanning a bottle's punt or a microwave's feet rests the same way
    pts = np.vstack([trimesh.sample.sample_surface(trimesh.Trimesh(p.vertices, p.faces, process=False), 60, seed=k)[0]
                     for k, p in enumerate(parts)])
    pts = pts[pts[:, 2] > 5e-4]
    outside = pts[~mesh.contains(pts)]
    if len(outside):
        _, dist, _ = trimesh.proximity.closest_point(mesh, outside)
        assert np.quantile(dist, 0.95) < far_bound, f"{name}: {np.quantile(dist, 0.95) * 1e3:.1f} mm"


@pytest.mark.parametrize("name", ["mug", "bowl", "plate", "dishes", "file_box", "saucepan", "vase", "jar"])
def test_a_point_in_the_cavity_is_outside_every_part(name):
    mesh = _mesh(name, 3)
    parts = split_convex(mesh.vertices, mesh.faces)
    lo, hi = mesh.bounds
    x = lo[0] + 0.5 * (hi[1] - lo[1]) if name in ("mug", "saucepan") else 0.0  # the cup's axis (handle along +x)
    # the highest point on the cup's axis that is inside the mesh's hull and not inside the mesh
    zs = np.linspace(hi[2], lo[2], 200)
    probe = np.column_stack([np.full(200, x), np.zeros(200), zs])
    free = ~mesh.contains(probe) & (mesh.convex_hull.contains(probe))
    assert free.any(), f"{name} has no cavity on its axis"
    cavity = probe[free][len(probe[free]) // 2]  # the middle of the free run, away from the rim and the floor
    margin = 0.0 if name in ("plate", "dishes") else 0.003  # a shallow well: free, but only just
    assert _outside_distance(cavity[None], parts)[0] > margin, f"{name}: a part fills the cavity at {cavity}"


def test_same_mesh_same_parts():
    mesh = _mesh("mug", 5)
    a, b = split_convex(mesh.vertices, mesh.faces), split_convex(mesh.vertices, mesh.faces)
    assert len(a) == len(b) and all(np.array_equal(p.vertices, q.vertices) for p, q in zip(a, b, strict=True))


def test_cached_parts_equal_computed_ones(tmp_path):
    from scene_gen.assets.collision import DecompositionCache

    mesh = _mesh("bowl", 2)
    cache = DecompositionCache(tmp_path)
    first = cached_split_convex(mesh.vertices, mesh.faces, cache=cache)
    again = cached_split_convex(mesh.vertices, mesh.faces, cache=cache)
    direct = split_convex(mesh.vertices, mesh.faces)
    assert len(list(tmp_path.rglob("*.npz"))) == 1
    assert all(np.array_equal(p.vertices, q.vertices) and np.array_equal(p.faces, q.faces)
               for p, q, r in zip(first, again, direct, strict=True) for _ in [r])
    assert all(np.array_equal(p.vertices, r.vertices) for p, r in zip(first, direct, strict=True))


def test_procedural_assets_ship_their_parts(tmp_path, monkeypatch):
    monkeypatch.setenv("TABLETOP_CACHE", str(tmp_path))
    from scene_gen.assets.library import procedural_asset

    asset = procedural_asset("mug", np.random.default_rng(0))
    assert len(asset.collision) >= 2
    lo, hi = asset.vertices.min(axis=0), asset.vertices.max(axis=0)
    for p in asset.collision:
        assert np.all(p.vertices >= lo - 1e-4) and np.all(p.vertices <= hi + 1e-4)
    assert procedural_asset("mug", np.random.default_rng(0), collision=False).collision == ()


def test_a_ball_dropped_into_a_procedural_bowl_rests_inside_with_the_shipped_parts(tmp_path, monkeypatch, small_cfg):
    """No CoACD: the settle's 'auto' mode collides with the bowl's own parts; one hull would hold the ball up."""
    monkeypatch.setenv("TABLETOP_CACHE", str(tmp_path))
    from scene_gen.assets.collision import DecompositionCache
    from scene_gen.assets.library import procedural_asset
    from scene_gen.scenes.compose import compose_scene
    from scene_gen.scenes.settle import SettleSettings, settle
    from toolkit.contracts import MeshAsset, SceneElement

    base = compose_scene("id0", 0, small_cfg.scene).scene
    bowl = procedural_asset("bowl", np.random.default_rng(4))
    ball_mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.025)
    ball_mesh.apply_translation([0, 0, 0.025])
    ball = MeshAsset("ball", 77, ball_mesh.vertices, ball_mesh.faces, np.full((len(ball_mesh.vertices), 3), 90))
    top = base.table_top_height
    bowl_pose = trimesh.transformations.translation_matrix([0, 0, top])
    ball_pose = trimesh.transformations.translation_matrix([0.01, 0, top + bowl.extents[2] + 0.02])
    scene = replace(base, objects=(SceneElement(1, bowl, bowl_pose), SceneElement(2, ball, ball_pose)))
    cache = DecompositionCache(tmp_path / "coacd-unused")
    report = settle(scene, SettleSettings(collision="auto", max_time=4.0), cache)
    assert not (tmp_path / "coacd-unused").exists(), "auto mode ran CoACD although the bowl ships its parts"
    rim = top + bowl.extents[2]
    ball_in = report.scene.objects[1]
    assert report.at_rest and float(ball_in.world_vertices()[:, 2].min()) < rim - 0.01
    assert report.max_penetration <= 0.002
