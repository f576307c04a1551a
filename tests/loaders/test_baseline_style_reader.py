"""Our files read the way TO-Scene's own baseline loaders read them: np.load, cast, remap ids."""

from __future__ import annotations

import csv
import json
from importlib import resources

import numpy as np


def _baseline_remap() -> np.ndarray:
    """raw id -> 0..51 for tabletop classes, 255 for everything else (the baseline's convention)."""
    table = np.full(256, 255, np.int64)
    text = resources.files("toolkit").joinpath("data/toscene_classes.csv").read_text()
    for row in csv.DictReader(text.splitlines()):
        table[int(row["semantic_id"])] = int(row["train_index_vanilla_crowd"])
    return table


def test_baseline_style_reader_sees_the_scene_objects(small_dataset):
    remap = _baseline_remap()
    files = sorted((small_dataset / "TO-vanilla").glob("*/id*.npz"))
    assert files
    for path in files:
        data = np.load(path)  # exactly as the baseline does: no allow_pickle, then casts
        coord = data["xyz"].astype(np.float32)
        label = remap[data["semantic_label"].astype(np.int64)]
        assert coord.shape[0] == label.shape[0]
        assert set(np.unique(label)) <= set(range(52)) | {255}
        side = json.loads((small_dataset / "sidecar" / "TO-vanilla" / path.stem / "scene.json").read_text())
        inst = data["instance_label"].astype(np.int64)
        visible = {o["class_id"] for o in side["objects"] if np.count_nonzero(inst == o["instance_id"]) > 0}
        expected = {int(remap[c]) for c in visible if remap[c] != 255}
        assert set(np.unique(label[label != 255]).tolist()) == expected
