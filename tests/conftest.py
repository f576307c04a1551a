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
def clean_dataset(tmp_path_factory) -> Path:
    """3 scenes scanned without sensor noise (noise preset `ideal`): the geometry of the pipeline alone."""
    root = tmp_path_factory.mktemp("clean_dataset")
    cfg = resolve_generate_config("vanilla", None, SMALL + ("sensor.noise.preset=ideal",))
    generate_dataset(root, 3, seed=11, cfg=cfg, progress=False)
    return root


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory, small_cfg) -> Path:
    """A 5-scene dataset (4 train, 1 val) written by the real pipeline (default D435i noise)."""
    root = tmp_path_factory.mktemp("dataset")
    generate_dataset(root, 5, seed=11, cfg=small_cfg, progress=False)
    return root
