"""Fixtures of the training tests: small synthetic tabletop scenes written as real TO-Scene files.

A scene is a table top (raw id 7, background) with a box, a cylinder and a sphere on it, each of
its own tabletop class and colour; points are sampled on the surfaces. With the label map
`toscene52+background` the table is class 52 ("background") and the objects their own classes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from loaders.toscene import bboxes_from_labels
from toolkit.io import write_npz_atomic

#: (raw class id, base colour) of the three objects.
OBJECTS = ((45, (200, 40, 40)), (57, (40, 180, 60)), (75, (50, 70, 210)))
TABLE_ID, TABLE_COLOUR, TABLE_Z = 7, (150, 110, 70), 0.75


def box_points(rng, n, centre, size):
    """(n, 3) points on the sides and top of a box of `size` (3,) standing with its bottom centre at `centre`."""
    u = rng.uniform(-0.5, 0.5, (n, 3))
    face = rng.integers(0, 5, n)  # 4 sides + top (the bottom lies on the table)
    axis = np.where(face < 2, 0, np.where(face < 4, 1, 2))
    sign = np.where(face % 2 == 0, 0.5, -0.5)
    sign[face == 4] = 0.5
    u[np.arange(n), axis] = sign
    return np.asarray(centre) + u * size + np.array([0, 0, size[2] / 2])


def _cylinder(rng, n, centre, radius, height):
    t = rng.uniform(0, 2 * np.pi, n)
    top = rng.random(n) < 0.25
    r = np.where(top, radius * np.sqrt(rng.random(n)), radius)
    z = np.where(top, height, rng.uniform(0, height, n))
    return centre + np.stack([r * np.cos(t), r * np.sin(t), z], axis=1)


def _sphere(rng, n, centre, radius):
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[:, 2] = np.abs(v[:, 2])
    return centre + radius * v + np.array([0, 0, 0.0])


def scene_arrays(seed: int, points: int = 3000) -> dict[str, np.ndarray]:
    """The five TO-Scene arrays of one synthetic scene with about `points` points."""
    rng = np.random.default_rng(seed)
    n_table = points // 2
    n_obj = (points - n_table) // 3
    table = np.column_stack([rng.uniform(-0.4, 0.4, n_table), rng.uniform(-0.25, 0.25, n_table),
                             np.full(n_table, TABLE_Z)])
    spots = rng.permutation(np.array([[-0.22, -0.08], [0.0, 0.1], [0.22, -0.05]]))
    spots = spots + rng.uniform(-0.03, 0.03, spots.shape)
    base = [np.array([x, y, TABLE_Z]) for x, y in spots]
    parts = [
        box_points(rng, n_obj, base[0], rng.uniform([0.08, 0.06, 0.06], [0.12, 0.1, 0.12])),
        _cylinder(rng, n_obj, base[1], rng.uniform(0.03, 0.05), rng.uniform(0.08, 0.14)),
        _sphere(rng, n_obj, base[2] + np.array([0, 0, 0.0]), rng.uniform(0.04, 0.06)),
    ]
    xyz = np.concatenate([table, *parts]).astype(np.float32)
    sem = np.concatenate([np.full(n_table, TABLE_ID)] + [np.full(n_obj, OBJECTS[j][0]) for j in range(3)])
    inst = np.concatenate([np.zeros(n_table)] + [np.full(n_obj, j + 1) for j in range(3)])
    colours = [TABLE_COLOUR] + [c for _, c in OBJECTS]
    counts = [n_table, n_obj, n_obj, n_obj]
    color = np.concatenate([np.tile(np.array(c, np.float64), (k, 1)) for c, k in zip(colours, counts, strict=True)])
    color = np.clip(color + rng.normal(0, 12, color.shape), 0, 255).astype(np.uint8)
    sem, inst = sem.astype(np.int32), inst.astype(np.int32)
    return {"xyz": xyz, "color": color, "semantic_label": sem, "instance_label": inst,
            "bbox": bboxes_from_labels(xyz, sem, inst)}


def write_scenes(folder: Path, seeds, points: int = 3000) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for s in seeds:
        path = folder / f"id{s}.npz"
        write_npz_atomic(path, scene_arrays(s, points))
        paths.append(path)
    return paths


@pytest.fixture
def scene_folder(tmp_path):
    """A folder of 4 synthetic TO-Scene files (3000 points each)."""
    return write_scenes(tmp_path / "scenes", range(4))[0].parent


@pytest.fixture(autouse=True)
def _threads():
    old = torch.get_num_threads()
    yield
    torch.set_num_threads(old)
