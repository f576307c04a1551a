"""Fixtures of the loaders tests."""

from __future__ import annotations

import pytest
from loaders_testdata import build_dataset, scene_arrays


@pytest.fixture
def make_scene():
    return scene_arrays


@pytest.fixture
def make_dataset():
    return build_dataset
