"""Acceptance over the whole taxonomy: every class has a generator of the right size and validity."""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.assets.procedural import generate_mesh, generator_names
from scene_gen.assets.sizing import sorted_prior, yaw_randomised_mean_extents
from toolkit.taxonomy import tabletop_classes

SAMPLES = 200


def test_every_tabletop_class_has_a_generator():
    missing = sorted({c.name for c in tabletop_classes()} - set(generator_names()))
    assert not missing, missing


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
