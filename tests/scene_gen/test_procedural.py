"""Tests for scene_gen.assets.procedural (run with PYTHONPATH=<repo root>).

The venv has no rtree/embree, so ``mesh.contains`` / ``mesh.ray`` are not
available; the tests use a small exact numpy ray caster instead.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh
from mesh_probes import inside as _inside
from mesh_probes import ray_hits as _ray_hits

from scene_gen.assets import procedural as P
from scene_gen.assets import registry as R
from scene_gen.assets import sizing

# TO-Scene mean (dx, dy, dz) sizes, written out independently of the module.
PRIORS = {
    "book": (0.206, 0.208, 0.042),
    "can": (0.075, 0.075, 0.126),
    "bowl": (0.158, 0.158, 0.063),
    "mug": (0.104, 0.106, 0.101),
    "plate": (0.230, 0.230, 0.024),
    "file_box": (0.284, 0.268, 0.274),
}
CLASSES = sorted(PRIORS)
CONTAINERS = ("bowl", "mug", "file_box")


def _samples(name: str, n: int, seed: int = 0) -> list[trimesh.Trimesh]:
    rng = np.random.default_rng(seed)
    return [P.generate_mesh(name, rng, PRIORS[name]) for _ in range(n)]


# --------------------------------------------------------------------------
# registry
# --------------------------------------------------------------------------


def test_registry_names_sorted_and_complete():
    names = P.generator_names()
    assert isinstance(names, tuple)
    assert list(names) == sorted(names)
    assert set(CLASSES) <= set(names)


def test_duplicate_registration_raises():
    with pytest.raises(ValueError):

        @P.register_generator("bowl")
        def _dup(rng, mean_size):  # pragma: no cover - never called
            raise AssertionError

    # the original generator is untouched
    m = P.generate_mesh("bowl", np.random.default_rng(0), PRIORS["bowl"])
    assert m.is_watertight


def test_register_new_generator_roundtrip():
    name = "_test_only_cube"
    if name not in R._REGISTRY:

        @P.register_generator(name)
        def _cube(rng, mean_size):
            return trimesh.creation.box(extents=mean_size)

    try:
        assert name in P.generator_names()
        m = P.generate_mesh(name, np.random.default_rng(0), (0.1, 0.2, 0.3))
        assert np.allclose(m.extents, (0.1, 0.2, 0.3))
    finally:
        R._REGISTRY.pop(name, None)
    assert name not in P.generator_names()


def test_unknown_class_keyerror_lists_known_names():
    with pytest.raises(KeyError) as exc:
        P.generate_mesh("no_such_class", np.random.default_rng(0), (0.1, 0.1, 0.1))
    msg = str(exc.value)
    assert "no_such_class" in msg
    for name in CLASSES:
        assert name in msg


@pytest.mark.parametrize("bad", [(0.1, 0.1), (0.1, -0.1, 0.1), (0.1, float("nan"), 0.1), (0.0, 0.1, 0.1)])
def test_bad_mean_size_rejected(bad):
    with pytest.raises(ValueError):
        P.generate_mesh("can", np.random.default_rng(0), bad)


# --------------------------------------------------------------------------
# per-mesh validity
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", CLASSES)
def test_mean_sorted_extents_match_prior(name):
    """Yaw-randomised sorted AABB extents (the dataset-comparable statistic) match the prior."""
    meshes = _samples(name, 200, seed=2)
    stat = sizing.yaw_randomised_sorted_extents(meshes, np.random.default_rng(11))
    prior = sizing.sorted_prior(PRIORS[name])
    rel = stat / prior - 1.0
    assert np.all(np.abs(rel) < 0.15), rel
    # real intra-class variation in every dimension
    ext = np.array([m.extents for m in meshes])
    sorted_ext = np.column_stack(
        [np.maximum(ext[:, 0], ext[:, 1]), np.minimum(ext[:, 0], ext[:, 1]), ext[:, 2]]
    )
    assert np.all(sorted_ext.std(axis=0) / prior > 0.03)


@pytest.mark.parametrize("name", CLASSES)
def test_fast_enough(name):
    # CPU time of this process: other load on the machine does not count
    rng = np.random.default_rng(5)
    P.generate_mesh(name, rng, PRIORS[name])  # warm-up
    t0 = time.process_time()
    for _ in range(20):
        P.generate_mesh(name, rng, PRIORS[name])
    assert (time.process_time() - t0) / 20 < 0.05


# --------------------------------------------------------------------------
# shape-specific properties
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", CONTAINERS)
def test_open_containers(name):
    for m in _samples(name, 8, seed=3):
        lo, hi = m.bounds
        height = hi[2] - lo[2]
        # slightly off the axis so the ray avoids fan vertices / box diagonals
        x0, y0 = 0.0123 * m.extents[0], 0.0071 * m.extents[1]
        down = _ray_hits(m, (x0, y0, hi[2] + 0.05), (0.0, 0.0, -1.0))
        assert len(down) == 2, down  # inner base top, then the underside
        z_inner = hi[2] + 0.05 - down[0]
        z_under = hi[2] + 0.05 - down[1]
        assert abs(z_under) < 0.01 * height + 1e-6
        assert 0.0 < z_inner < 0.35 * height  # the cavity goes nearly to the base
        # centre of the cavity is empty, the base is solid
        assert not _inside(m, (x0, y0, 0.5 * (z_inner + hi[2])))
        assert _inside(m, (x0, y0, 0.5 * (z_inner + z_under)))
        # a horizontal ray from the cavity crosses a thin side wall
        zc = z_inner + 0.3 * (hi[2] - z_inner)
        # (towards -x for the mug: away from its handle; +x for the file box:
        # its back wall is never slanted)
        direction = np.array([1.0 if name == "file_box" else -1.0, 0.0137, 0.0])
        direction /= np.linalg.norm(direction)
        origin = np.array([x0, y0, zc])
        side = _ray_hits(m, origin, direction)
        assert len(side) == 2, side
        wall = side[1] - side[0]
        assert 0.001 < wall < 0.02
        assert _inside(m, origin + 0.5 * (side[0] + side[1]) * direction)
        assert not _inside(m, origin + 0.5 * side[0] * direction)


def test_closed_solids_are_filled():
    for name in ("can", "book"):
        for m in _samples(name, 5, seed=4):
            c = 0.5 * (m.bounds[0] + m.bounds[1]) + 1e-4 * np.array([1.3, 0.7, 0.0])
            assert _inside(m, c)
            # volume is a large fraction of the bbox volume (solid, not a shell)
            assert m.volume > 0.6 * np.prod(m.extents)


def test_containers_are_shells():
    for name in CONTAINERS + ("plate",):
        for m in _samples(name, 5, seed=4):
            assert m.volume < 0.35 * np.prod(m.extents), name


def test_mug_has_handle():
    for m in _samples("mug", 20, seed=6):
        dx, dy, _ = m.extents
        assert dx / dy > 1.15
        # one solid with a through-hole (genus 1): Euler characteristic 0
        assert m.euler_number == 0
        # some horizontal ray coming from +x meets material beyond the cup
        # radius (the handle) before it reaches the cup wall
        r_cup = 0.5 * dy
        axis_x = m.bounds[0, 0] + r_cup  # the -x side of the bbox is the cup rim
        x_start = m.bounds[1, 0] + 0.05
        found = False
        for z in np.linspace(0.1, 0.9, 17) * m.extents[2]:
            hits = _ray_hits(m, (x_start, 0.0013, z), (-1.0, 0.0, 0.0))
            radial = x_start - hits - axis_x
            # handle entry and exit beyond the cup radius, then a gap (the
            # handle hole) before the cup wall
            if len(hits) >= 4 and radial[0] > r_cup + 0.005 and radial[1] > r_cup:
                assert not _inside(m, (axis_x + 0.5 * (radial[1] + radial[2]), 0.0013, z))
                found = True
        assert found


def test_revolved_objects_round():
    for name in ("can", "bowl", "plate"):
        for m in _samples(name, 10, seed=7):
            dx, dy, _ = m.extents
            assert abs(dx - dy) < 1e-3 * dx
            r = np.linalg.norm(m.vertices[:, :2], axis=1)
            assert r.max() <= 0.5 * dx * (1 + 1e-9)


def test_book_is_not_square():
    ratios = []
    for m in _samples("book", 40, seed=8):
        dx, dy, dz = m.extents
        ratios.append(max(dx, dy) / min(dx, dy))
        assert 0.015 - 1e-12 <= dz <= 0.07 + 1e-12
    assert np.mean(ratios) > 1.12


def test_file_box_wall_thickness():
    for m in _samples("file_box", 10, seed=9):
        lo, hi = m.bounds
        z = 0.1 * (hi[2] - lo[2])
        hits = _ray_hits(m, (0.0011, 0.0017, z), (1.0, 0.0, 0.0))
        assert len(hits) == 2
        assert 0.004 - 1e-9 <= hits[1] - hits[0] <= 0.006 + 1e-9
