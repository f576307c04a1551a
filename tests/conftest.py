"""Shared fixtures: one small generated dataset, made once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import generate_dataset

#: Settings of the shared dataset: small images keep the suite fast; geometry is the default.
SMALL = ("sensor.width=424", "sensor.height=240", "sensor.num_views=6", "physics.collision=convex")


@pytest.fixture(scope="session")
def small_cfg():
    return resolve_generate_config("vanilla", None, SMALL)


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory, small_cfg) -> Path:
    """A 5-scene dataset (4 train, 1 val) written by the real pipeline."""
    root = tmp_path_factory.mktemp("dataset")
    generate_dataset(root, 5, seed=11, cfg=small_cfg, progress=False)
    return root
