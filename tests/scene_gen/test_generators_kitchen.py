"""Tests of the kitchen generators (scene_gen/assets/generators/{containers,food,cookware,cutlery,appliances}.py).

Samples are generated once per class (200, seed 0) and shared by the tests.  The venv has no
embree, so containment / ray checks use a small exact numpy ray caster.
"""

from __future__ import annotations

import time
from functools import cache

import numpy as np
import pytest
import trimesh
from mesh_probes import inside as _inside
from mesh_probes import ray_hits as _ray_hits

from scene_gen.assets import procedural as P
from scene_gen.assets import sizing

# TO-Scene mean (dx, dy, dz) sizes, written out independently of the module.
PRIORS = {
    "bottle": (0.076, 0.076, 0.216),
    "jar": (0.133, 0.133, 0.222),
    "cake": (0.254, 0.254, 0.198),
    "candle": (0.096, 0.096, 0.278),
    "coffee_machine": (0.303, 0.286, 0.325),
    "cutting_board": (0.302, 0.317, 0.058),
    "dishes": (0.259, 0.258, 0.078),
    "fruit": (0.110, 0.107, 0.098),
    "saucepan": (0.277, 0.280, 0.188),
    "spoon": (0.131, 0.124, 0.027),
    "fork": (0.133, 0.120, 0.025),
    "knife": (0.156, 0.158, 0.020),
    "tea_pot": (0.207, 0.202, 0.165),
    "toaster": (0.282, 0.274, 0.209),
    "vase": (0.133, 0.133, 0.253),
    "vegetables": (0.188, 0.184, 0.087),
    "microwave": (0.308, 0.315, 0.199),
}
CLASSES = sorted(PRIORS)
N_STAT = 200

#: Footprints that are elongated by nature.  The sorted statistic compares the mean of
#: max(dx, dy) at random yaw with max(mean dx, mean dy) of the dataset, which for an
#: elongated object differs by construction (a 0.22 x 0.025 m knife has mean dx = mean dy =
#: 0.156 but mean max = 0.21, mean min = 0.10).  For these the like-for-like quantities are
#: tested at 15 % (yaw-averaged width, unsorted mean dx and dy, height) and the sorted one
#: at the project bar (25 %) where the shape allows it.
ELONGATED = {"knife": None, "fork": None, "spoon": None, "saucepan": 0.25}


@cache
def _samples(name: str) -> tuple[tuple[trimesh.Trimesh, ...], float]:
    rng = np.random.default_rng(0)
    t0 = time.process_time()
    meshes = tuple(P.generate_mesh(name, rng, PRIORS[name]) for _ in range(N_STAT))
    return meshes, (time.process_time() - t0) / N_STAT


def _first_hit_z_from_above(mesh: trimesh.Trimesh, x: float, y: float) -> float | None:
    top = mesh.bounds[1, 2] + 0.05
    hits = _ray_hits(mesh, (x, y, top), (0.0, 0.0, -1.0))
    return None if len(hits) == 0 else top - hits[0]


# --------------------------------------------------------------------------
# generic properties
# --------------------------------------------------------------------------


def test_all_registered():
    assert set(CLASSES) <= set(P.generator_names())


@pytest.mark.parametrize("name", CLASSES)
def test_size_statistic(name):
    meshes, _ = _samples(name)
    prior = sizing.sorted_prior(PRIORS[name])
    stat = sizing.yaw_randomised_sorted_extents(meshes, np.random.default_rng(1))
    rel = stat / prior - 1.0
    # like for like with the dataset: unsorted mean dx, dy at random yaw, and the height
    rng = np.random.default_rng(2)
    ext = np.array(
        [sizing.aabb_extents_at_yaw(np.asarray(m.vertices), rng.uniform(0, 2 * np.pi)) for m in meshes]
    )
    rel_unsorted = ext.mean(axis=0) / np.asarray(PRIORS[name]) - 1.0
    assert np.all(np.abs(rel_unsorted) < 0.15), rel_unsorted
    mean_w = np.mean([sizing.mean_yaw_width(m) for m in meshes])
    assert abs(mean_w / np.mean(PRIORS[name][:2]) - 1.0) < 0.15
    assert abs(rel[2]) < 0.15, rel
    if name not in ELONGATED:
        assert np.all(np.abs(rel) < 0.15), rel
    elif ELONGATED[name] is not None:
        assert np.all(np.abs(rel) < ELONGATED[name]), rel
    else:  # inherent: the sorted components straddle the prior
        assert rel[0] > 0.0 > rel[1]
        assert abs(0.5 * (stat[0] + stat[1]) / prior[:2].mean() - 1.0) < 0.15
    # real intra-class variation
    assert np.all(ext.std(axis=0) / np.asarray(PRIORS[name]) > 0.05)


@pytest.mark.parametrize("name", CLASSES)
def test_fast_enough(name):
    _, per_call = _samples(name)
    assert per_call < 0.05


# --------------------------------------------------------------------------
# shape-specific properties
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["jar", "vase", "saucepan"])
def test_open_containers(name):
    for m in _samples(name)[0][:10]:
        lo, hi = m.bounds
        height = hi[2] - lo[2]
        x0, y0 = 0.5 * (lo[0] + hi[0]) + 0.0031, 0.0017
        if name == "saucepan":  # the pot's axis: the handle sticks out along +x
            x0 = lo[0] + 0.5 * (hi[1] - lo[1]) + 0.0031
        down = _ray_hits(m, (x0, y0, hi[2] + 0.05), (0.0, 0.0, -1.0))
        assert len(down) == 2, down  # inner base, then the underside
        z_inner = hi[2] + 0.05 - down[0]
        z_under = hi[2] + 0.05 - down[1]
        assert abs(z_under) < 0.02 * height + 1e-6
        assert 0.0 < z_inner < 0.1 * height
        assert not _inside(m, (x0, y0, z_inner + 0.01))
        assert not _inside(m, (x0, y0, 0.5 * (z_inner + hi[2])))
        assert _inside(m, (x0, y0, 0.5 * (z_inner + z_under)))
        assert m.volume < 0.4 * np.prod(m.extents)


def test_bottle_neck_narrower_than_body():
    for m in _samples("bottle")[0][:15]:
        H = m.extents[2]

        def radius(z, m=m):
            hits = _ray_hits(m, (1.0, 0.0013, z), (-1.0, 0.0, 0.0))
            return 1.0 - hits[0]

        r_body = radius(0.3 * H)
        r_top = min(radius(f * H) for f in np.linspace(0.75, 0.97, 12))
        assert r_top < 0.62 * r_body
        assert abs(r_body - 0.5 * m.extents[0]) < 0.05 * m.extents[0]
        assert _inside(m, (0.0013, 0.0011, 0.5 * H))  # closed, solid bottle


@pytest.mark.parametrize("name", ["knife", "fork", "spoon"])
def test_cutlery_thin_and_long(name):
    for m in _samples(name)[0][:30]:
        dx, dy, dz = m.extents
        assert dz < 0.035
        assert max(dx, dy) > (3.5 if name == "spoon" else 4.0) * min(dx, dy)
        assert dx > dy  # canonical: long axis along x


def test_knife_handle_thicker_than_blade():
    for m in _samples("knife")[0][:20]:
        v = m.vertices
        lo, hi = m.bounds
        dx = hi[0] - lo[0]
        handle = v[v[:, 0] < lo[0] + 0.25 * dx, 2].max()
        blade = v[v[:, 0] > hi[0] - 0.35 * dx, 2].max()
        assert handle > 2.0 * blade


def test_fork_has_tines():
    for m in _samples("fork")[0][:20]:
        v = m.vertices
        lo, hi = m.bounds
        x = hi[0] - 0.03 * (hi[0] - lo[0])
        z = float(np.mean(v[v[:, 0] > x - 0.003, 2]))
        hits = _ray_hits(m, (x, lo[1] - 0.05, z), (0.0, 1.0, 0.0))
        assert len(hits) >= 6 and len(hits) % 2 == 0  # 3 or 4 tines


def test_spoon_bowl_is_dished():
    for m in _samples("spoon")[0][:20]:
        lo, hi = m.bounds
        dx = hi[0] - lo[0]
        z = _first_hit_z_from_above(m, lo[0] + 0.16 * dx, 0.0007)
        assert z is not None and z < 0.45 * (hi[2] - lo[2])


def test_toaster_has_slots():
    for m in _samples("toaster")[0][:15]:
        lo, hi = m.bounds
        H = hi[2] - lo[2]
        zs = []
        for fx in np.linspace(-0.3, 0.3, 9):
            for fy in np.linspace(-0.4, 0.4, 17):
                z = _first_hit_z_from_above(m, fx * (hi[0] - lo[0]) + 0.0007, fy * (hi[1] - lo[1]) + 0.0003)
                zs.append(-1.0 if z is None else z)
        zs = np.array(zs)
        assert np.median(zs) > 0.9 * H  # mostly the top surface
        assert zs.min() < 0.5 * H and zs.min() > 0.0  # some rays go deep into a slot, onto its floor


def test_microwave_front_details():
    for m in _samples("microwave")[0][:15]:
        lo, hi = m.bounds
        front = []
        for fx in np.linspace(-0.45, 0.45, 19):
            hits = _ray_hits(
                m, (fx * (hi[0] - lo[0]) + 0.0007, lo[1] - 0.1, 0.5 * hi[2] + 0.0011), (0.0, 1.0, 0.0)
            )
            front.append(lo[1] - 0.1 + hits[0])
        front = np.array(front)
        # door panel proud of the body, control panel recessed: the front is not one plane
        assert np.ptp(front) > 0.004
        # a box: most of the volume of the bbox is filled
        assert m.volume > 0.6 * np.prod(m.extents)


def test_coffee_machine_has_cup_bay():
    for m in _samples("coffee_machine")[0][:15]:
        lo, hi = m.bounds
        H = hi[2] - lo[2]
        x, y = 0.25 * (hi[0] - lo[0]) + 0.0007, lo[1] + 0.2 * (hi[1] - lo[1])
        hits = _ray_hits(m, (x, y, hi[2] + 0.05), (0.0, 0.0, -1.0))
        assert len(hits) >= 4
        gaps = np.diff(hits)
        assert gaps[1] > 0.25 * H  # empty bay between the head and the drip tray


def test_tea_pot_spout_and_handle():
    for m in _samples("tea_pot")[0][:15]:
        dx, dy, _ = m.extents
        assert dx > 1.2 * dy  # spout and handle stick out along x
        assert m.euler_number <= 0  # the handle forms a loop (genus >= 1)


def test_saucepan_long_handle():
    for m in _samples("saucepan")[0][:15]:
        dx, dy, _ = m.extents
        assert dx > 1.4 * dy


def test_cutting_board_flat_rectangular():
    ratios = []
    for m in _samples("cutting_board")[0][:30]:
        dx, dy, dz = m.extents
        ratios.append(dx / dy)
        assert dz < 0.5 * min(dx, dy)
        assert m.volume > 0.5 * np.prod(m.extents)
    assert min(ratios) > 1.15 and np.mean(ratios) > 1.3


def test_dishes_are_layered_or_dished():
    for m in _samples("dishes")[0][:15]:
        lo, hi = m.bounds
        z = _first_hit_z_from_above(m, 0.0011, 0.0007)
        assert z is not None and z < hi[2] - 0.003  # the centre is below the rim / bowl rim
        assert m.volume < 0.75 * np.prod(m.extents)


def test_cake_and_candle_solid():
    for name in ("cake", "candle"):
        for m in _samples(name)[0][:10]:
            assert _inside(m, (0.0013, 0.0009, 0.3 * m.extents[2]))
    for m in _samples("candle")[0][:20]:
        top = m.vertices[np.argmax(m.vertices[:, 2])]
        assert np.linalg.norm(top[:2]) < 0.05 * m.extents[0]  # the wick is on the axis


@pytest.mark.parametrize("name", ["fruit", "vegetables"])
def test_produce_variety(name):
    meshes = _samples(name)[0]
    ratios = np.array([max(m.extents[:2]) / min(m.extents[:2]) for m in meshes])
    tall = np.array([m.extents[2] / min(m.extents[:2]) for m in meshes])
    assert np.mean(ratios > 2.0) > 0.08  # elongated kinds (banana / carrot, eggplant, ...)
    assert np.mean(ratios < 1.2) > 0.4  # round kinds
    assert np.mean(tall > 0.6) > 0.3  # standing round kinds
    if name == "vegetables":
        assert np.mean(tall < 0.4) > 0.05  # lying kinds (carrots, cucumbers)
    assert len({tuple(m.visual.vertex_colors[0][:3] // 40) for m in meshes}) > 4
