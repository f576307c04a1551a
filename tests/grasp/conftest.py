"""A few generated vanilla scenes of graspable classes, made once per test session by the real pipeline."""

from __future__ import annotations

from pathlib import Path

import pytest

#: Small images and convex collision keep it quick; the classes are ones a Franka-like hand can lift.
GRASP_SCENES = ("sensor.width=424", "sensor.height=240", "sensor.num_views=6", "physics.collision=convex",
                "scene.classes=[can,bottle,charger,phone,remote_control,eraser]", "scene.num_objects=[3,5]")


@pytest.fixture(scope="session")
def grasp_dataset(tmp_path_factory) -> Path:
    """A 3-scene vanilla dataset (seed 7) written by `generate_dataset`."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    root = tmp_path_factory.mktemp("grasp_dataset")
    cfg = resolve_generate_config("vanilla", None, GRASP_SCENES)
    generate_dataset(root, 3, seed=7, cfg=cfg, progress=False)
    return root
