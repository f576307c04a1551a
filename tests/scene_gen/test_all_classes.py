"""Acceptance over the whole taxonomy: every class has a generator of the right size and validity."""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.assets.procedural import generate_mesh, generator_names
from scene_gen.assets.sizing import sorted_prior, yaw_randomised_mean_extents
from toolkit.taxonomy import tabletop_classes

SAMPLES = 200
#: The first six classes paint no parts (one colour is chosen by the caller); all others paint theirs.
UNPAINTED = {"book", "can", "bowl", "plate", "mug", "file_box"}
#: Classes with long sub-types (bananas, carrots) that legitimately reach twice the mean box size.
ELONGATED = {"fruit", "vegetables"}
NAMES = tuple(c.name for c in tabletop_classes())
PRIOR = {c.name: c.mean_size for c in tabletop_classes()}


def test_every_tabletop_class_has_a_generator():
    missing = sorted({c.name for c in tabletop_classes()} - set(generator_names()))
    assert not missing, missing


@pytest.mark.parametrize("name", NAMES)
def test_mesh_validity(name):
    """30 samples: one watertight, outward, non-degenerate solid in the canonical frame, of sane size."""
    rng = np.random.default_rng(1)
    prior = np.array(PRIOR[name])
    for _ in range(30):
        m = generate_mesh(name, rng, PRIOR[name])
        assert np.all(np.isfinite(m.vertices))
        assert m.is_watertight and m.is_winding_consistent and m.volume > 0
        assert len(m.split(only_watertight=False)) == 1
        assert m.area_faces.min() > 0.0
        assert len(m.faces) < 5000
        lo, hi = m.bounds
        assert abs(lo[2]) < 1e-12
        assert abs(lo[0] + hi[0]) < 2e-9 and abs(lo[1] + hi[1]) < 2e-9
        if name in UNPAINTED:  # one-part shapes: every dimension near the prior
            assert np.all(m.extents < 1.6 * prior.max()) and m.extents.min() > 0.1 * prior.min()
        elif name not in ELONGATED:
            assert np.all(m.extents < 2.0 * prior.max())
        if name not in UNPAINTED:
            colors = np.asarray(m.visual.vertex_colors)
            assert colors.shape == (len(m.vertices), 4) and colors.dtype == np.uint8


@pytest.mark.parametrize("name", NAMES)
def test_deterministic_and_seed_dependent(name):
    a = generate_mesh(name, np.random.default_rng(42), PRIOR[name])
    b = generate_mesh(name, np.random.default_rng(42), PRIOR[name])
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert np.array_equal(np.asarray(a.visual.vertex_colors), np.asarray(b.visual.vertex_colors))
    c = generate_mesh(name, np.random.default_rng(43), PRIOR[name])
    assert a.vertices.shape != c.vertices.shape or not np.allclose(a.vertices, c.vertices)
    assert not np.allclose(a.extents, c.extents)
    rng = np.random.default_rng(7)
    ext = np.array([generate_mesh(name, rng, PRIOR[name]).extents for _ in range(40)])
    assert np.all(ext.std(axis=0) / ext.mean(axis=0) > 0.03), "sizes must vary in every dimension"


def test_no_global_random_state_used():
    np.random.seed(0)
    state = np.random.get_state()[1].copy()
    for name in NAMES:
        generate_mesh(name, np.random.default_rng(3), PRIOR[name])
    assert np.array_equal(np.random.get_state()[1], state)


@pytest.mark.slow
def test_sizes_and_validity_over_200_samples_per_class():
    """>= 48 of 52 classes within 25 % of the dataset's mean size; >= 95 % watertight, positive volume."""
    rows, within, valid, total = [], 0, 0, 0
    for cls in tabletop_classes():
        rng = np.random.default_rng(cls.id)
        meshes = [generate_mesh(cls.name, rng, cls.mean_size) for _ in range(SAMPLES)]
        got = yaw_randomised_mean_extents(meshes, np.random.default_rng(1))
        want = sorted_prior(cls.mean_size)
        err = got / want - 1
        ok = bool(np.all(np.abs(err) <= 0.25))
        within += ok
        for m in meshes:
            total += 1
            v = np.asarray(m.vertices)
            valid += bool(m.is_watertight and m.volume > 0 and np.all(np.isfinite(v)) and m.area_faces.min() > 0)
        rows.append(f"{cls.name:<16} {got[0]:.3f} {got[1]:.3f} {got[2]:.3f}   prior {want[0]:.3f} {want[1]:.3f} "
                    f"{want[2]:.3f}   err {err[0]:+.0%} {err[1]:+.0%} {err[2]:+.0%} {'' if ok else '  OUT'}")
    print("\nclass            mean extents (yaw-randomised AABB, sorted)    dataset prior    error")
    print("\n".join(rows))
    print(f"{within} of 52 classes within 25 %; {valid}/{total} meshes watertight with positive volume")
    assert within >= 48
    assert valid >= 0.95 * total
