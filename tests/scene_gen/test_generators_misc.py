"""Tests for the misc generators (scene_gen/assets/generators/{apparel,stationery,toys,decor,personal}.py).

Size statistic: over 200 samples, the yaw-randomised sorted extents
(`sizing.yaw_randomised_sorted_extents`) are compared with `sizing.sorted_prior`.
That statistic sorts each sample's box *before* averaging, while TO-Scene's
prior averages dx and dy first; for an elongated footprint (aspect a) the
sorted larger/smaller sides are unavoidably about +-(0.9a + 0.37)/(0.64(a + 1)) - 1
off (+-21 % at a = 3, +-31 % at a = 8), so comb, ruler and pencil get wider
horizontal bounds, and all classes are also checked with the unsorted yaw
statistic (mean dx and mean dy at random yaw), which is the one comparable with
the prior.  Realistic combs (3-6 mm) and pencils (7-11 mm) lying flat are much
lower than TO-Scene's mean heights (32 mm, 19 mm): their heights are checked
against realistic ranges instead.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import pytest
import trimesh
from mesh_probes import ray_hits as _ray_hits

from scene_gen.assets import procedural as P
from scene_gen.assets import sizing

PRIORS = {
    "bag": (0.199, 0.167, 0.254),
    "cap": (0.207, 0.218, 0.096),
    "chessboard": (0.389, 0.389, 0.079),
    "comb": (0.117, 0.108, 0.032),
    "doll": (0.118, 0.106, 0.237),
    "eraser": (0.056, 0.058, 0.019),
    "eye_glasses": (0.153, 0.151, 0.050),
    "globe": (0.209, 0.207, 0.266),
    "hat": (0.222, 0.212, 0.107),
    "mirror": (0.109, 0.139, 0.233),
    "notebook": (0.203, 0.203, 0.022),
    "pencil": (0.111, 0.116, 0.019),
    "plant": (0.210, 0.207, 0.319),
    "ruler": (0.151, 0.150, 0.014),
}
CLASSES = sorted(PRIORS)
# (larger side, smaller side, height) tolerance of the sorted statistic; None: height not compared
SORTED_TOL = {
    "comb": (0.25, 0.25, None),
    "ruler": (0.40, 0.40, 0.15),
    "pencil": (0.45, 0.45, None),
}
REALISTIC_HEIGHT = {"comb": (0.0029, 0.0062), "pencil": (0.0068, 0.0112)}


@functools.cache
def _samples(name: str, n: int = 200, seed: int = 0) -> tuple[trimesh.Trimesh, ...]:
    rng = np.random.default_rng(seed)
    return tuple(P.generate_mesh(name, rng, PRIORS[name]) for _ in range(n))


# --------------------------------------------------------------------------
# generic properties
# --------------------------------------------------------------------------


def test_all_registered():
    assert set(CLASSES) <= set(P.generator_names())


@pytest.mark.parametrize("name", CLASSES)
def test_size_statistic(name):
    meshes = _samples(name)
    prior = sizing.sorted_prior(PRIORS[name])
    rel = sizing.yaw_randomised_sorted_extents(meshes, np.random.default_rng(1)) / prior - 1.0
    for k, tol in enumerate(SORTED_TOL.get(name, (0.15, 0.15, 0.15))):
        if tol is not None:
            assert abs(rel[k]) < tol, (k, rel)
    # unsorted yaw statistic: mean dx and mean dy at random yaw vs the prior's dx, dy
    rng = np.random.default_rng(2)
    ext = np.array([sizing.aabb_extents_at_yaw(np.asarray(m.vertices), rng.uniform(0, 2 * np.pi)) for m in meshes])
    rel_xy = ext[:, :2].mean(axis=0) / np.array(PRIORS[name][:2]) - 1.0
    assert np.all(np.abs(rel_xy) < 0.15), rel_xy
    if name in REALISTIC_HEIGHT:
        lo, hi = REALISTIC_HEIGHT[name]
        assert np.all((ext[:, 2] > lo) & (ext[:, 2] < hi))


@pytest.mark.parametrize("name", CLASSES)
def test_fast_enough(name):
    # CPU time of this process: other load on the machine does not count
    rng = np.random.default_rng(5)
    best = np.inf
    for _ in range(5):  # best of 5 rounds: robust to other load on the machine
        t0 = time.process_time()
        for _ in range(4):
            P.generate_mesh(name, rng, PRIORS[name])
        best = min(best, (time.process_time() - t0) / 4)
    assert best < 0.05


# --------------------------------------------------------------------------
# shape-specific checks
# --------------------------------------------------------------------------


def test_bag_has_handle_loops():
    for m in _samples("bag")[:15]:
        assert m.euler_number <= 0  # at least one through-hole (the handle)
        top = m.vertices[m.vertices[:, 2] > 0.92 * m.extents[2]]
        assert np.ptp(top[:, 0]) < 0.8 * m.extents[0]  # only the handle reaches the top


def test_cap_is_hollow_with_brim():
    for m in _samples("cap")[:15]:
        dx, dy, dz = m.extents
        assert max(dx, dy) / min(dx, dy) > 1.2  # the brim sticks out
        up = _ray_hits(m, (0.0013, 0.0021, -0.01), (0.0, 0.0, 1.0))
        # under the crown's centre there is air up to the inside of the dome
        assert len(up) >= 2 and up[0] - 0.01 > 0.5 * dz


def test_chessboard_square_with_chequer():
    for m in _samples("chessboard")[:15]:
        dx, dy, _ = m.extents
        assert abs(dx - dy) < 1e-3 * dx
        c = m.visual.vertex_colors[:, :3]
        assert np.sum(np.all(c == (90, 55, 30), axis=1)) >= 32 * 4  # dark squares


def test_comb_has_many_teeth():
    for m in _samples("comb")[:15]:
        lo, hi = m.bounds
        y = lo[1] + 0.15 * (hi[1] - lo[1])  # across the teeth near their tips
        hits = _ray_hits(m, (lo[0] - 0.01, y, 0.5 * hi[2]), (1.0, 0.0, 0.0))
        assert len(hits) >= 2 * 15, len(hits)
        assert hi[2] < 0.2 * min(m.extents[:2])  # lies flat


def test_doll_is_a_standing_figure():
    for m in _samples("doll")[:15]:
        dx, dy, dz = m.extents
        assert dz > 1.15 * max(dx, dy)
        # a head at the top: material on the vertical axis near the top
        hits = _ray_hits(m, (0.0011, -1.0, 0.93 * dz), (0.0, 1.0, 0.0))
        assert len(hits) >= 2
        top = m.vertices[m.vertices[:, 2] > 0.9 * dz]
        assert np.ptp(top[:, 0]) < 0.6 * dx  # the head is narrower than arms/shoulders


def test_eraser_is_a_solid_block():
    for m in _samples("eraser")[:15]:
        assert m.volume > 0.8 * np.prod(m.extents)


def test_glasses_have_two_rim_holes():
    for m in _samples("eye_glasses")[:15]:
        assert m.euler_number <= -2  # genus >= 2: two open rims
        assert m.extents[2] < 0.6 * max(m.extents[:2])


def test_globe_sphere_is_round():
    for m in _samples("globe")[:10]:
        c = m.visual.vertex_colors[:, :3]
        on = np.all(c == (40, 90, 170), axis=1) | np.all(c == (70, 140, 60), axis=1)  # sea / land
        v = np.asarray(m.vertices)[on]
        assert len(v) > 300
        a = np.column_stack([2 * v, np.ones(len(v))])
        sol = np.linalg.lstsq(a, np.sum(v**2, axis=1), rcond=None)[0]
        centre = sol[:3]
        r = np.sqrt(sol[3] + centre @ centre)
        assert np.max(np.abs(np.linalg.norm(v - centre, axis=1) - r)) < 1e-3 * r  # round
        assert 2 * r > 0.75 * max(m.extents[:2])  # the sphere dominates the footprint
        assert 0.5 * m.extents[2] < 2 * r < m.extents[2]


def test_hat_has_wide_brim():
    for m in _samples("hat")[:15]:
        v = m.vertices
        r = np.hypot(v[:, 0], v[:, 1])
        dz = m.extents[2]
        assert r[v[:, 2] < 0.2 * dz].max() > 1.2 * r[v[:, 2] > 0.6 * dz].max()
        up = _ray_hits(m, (0.0013, 0.0021, -0.01), (0.0, 0.0, 1.0))
        assert len(up) >= 2 and up[0] - 0.01 > 0.5 * dz  # hollow crown


def test_mirror_is_upright_and_thin():
    for m in _samples("mirror")[:15]:
        dx, dy, dz = m.extents
        assert dz > 1.3 * min(dx, dy)
        hits = _ray_hits(m, (0.0011, -1.0, 0.75 * dz), (0.0, 1.0, 0.0))
        assert len(hits) >= 2 and hits[1] - hits[0] < 0.04


def test_notebook_is_a_thin_block():
    for m in _samples("notebook")[:20]:
        dx, dy, dz = m.extents
        assert dz < 0.25 * min(dx, dy)
        hits = _ray_hits(m, (0.0011, 0.0013, dz + 0.01), (0.0, 0.0, -1.0))
        assert len(hits) == 2 and hits[1] - hits[0] > 0.5 * dz


def test_pencil_is_a_sharpened_rod():
    for m in _samples("pencil")[:15]:
        dx, dy, dz = m.extents
        assert dx / dy > 12
        v = m.vertices
        tip = v[v[:, 0] < m.bounds[0, 0] + 0.0005]
        assert np.ptp(tip[:, 1]) < 0.4 * dy  # pointed at -x


def test_plant_leaves_above_pot():
    for m in _samples("plant")[:15]:
        c = m.visual.vertex_colors[:, :3]
        z = m.vertices[:, 2]
        green = np.all(c == (60, 130, 50), axis=1)
        assert green.sum() > 50 and (~green).sum() > 50
        pot_top = z[~green].max()
        assert z[green].max() > pot_top + 0.25 * m.extents[2]


def test_ruler_is_a_long_bar():
    for m in _samples("ruler")[:15]:
        dx, dy, dz = m.extents
        assert dx / dy > 4 and dz < 0.03
        hits = _ray_hits(m, (0.0011, 0.0013, dz + 0.01), (0.0, 0.0, -1.0))
        assert len(hits) == 2
