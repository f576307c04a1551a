"""Issue 20 Build 3: scene PLY files carry `uchar red/green/blue` and `int label/instance` (what ScanNet-style
readers expect), restore bitwise, and the reader still reads files with double colours (written before)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from loaders_testdata import scene_arrays

from loaders.convert import convert_scene, load_scene
from loaders.ply import read_ply, read_scene_ply, write_ply, write_scene_ply
from toolkit.io import write_npz_atomic


def _header(path) -> list[str]:
    data = path.read_bytes()
    return data[: data.index(b"end_header\n")].decode("ascii").splitlines()


@pytest.mark.parametrize("color_dtype", [np.uint8, np.int32, np.float32, np.float64])
@pytest.mark.parametrize("label_dtype", [np.uint8, np.int16, np.int64, np.float32])
def test_header_has_uchar_colours_and_int_labels_and_round_trips(tmp_path, color_dtype, label_dtype):
    a = scene_arrays(n=400, k=3, color_dtype=color_dtype, label_dtype=label_dtype)
    src = write_npz_atomic(tmp_path / "id1.npz", a)
    ply = convert_scene(src, tmp_path / "id1.ply", to="ply")
    head = _header(ply)
    for c in ("red", "green", "blue"):
        assert f"property uchar {c}" in head
    assert "property int label" in head and "property int instance" in head
    assert not any(line.startswith("property double red") for line in head)
    assert not any(line.startswith("property") and "toscene_" in line for line in head)  # integral colours
    v = read_ply(ply)[0]["vertex"]
    assert v["red"].dtype == np.uint8 and np.array_equal(v["red"], a["color"][:, 0].astype(np.uint8))
    assert v["label"].dtype == np.int32 and np.array_equal(v["label"], a["semantic_label"].astype(np.int32))
    back = convert_scene(ply, tmp_path / "back.npz", to="toscene")
    assert back.read_bytes() == src.read_bytes()


def test_non_integral_float_colours_keep_their_exact_values(tmp_path):
    a = scene_arrays(n=300, k=2, color_dtype=np.float64)
    a["color"] = a["color"] * 0.5 + 0.25
    src = write_npz_atomic(tmp_path / "id2.npz", a)
    ply = convert_scene(src, tmp_path / "id2.ply", to="ply")
    head = _header(ply)
    assert "property uchar red" in head and "property double toscene_red" in head
    v = read_ply(ply)[0]["vertex"]
    assert np.array_equal(v["green"], np.rint(a["color"][:, 1]).astype(np.uint8))  # what other tools show
    assert convert_scene(ply, tmp_path / "back.npz", to="toscene").read_bytes() == src.read_bytes()


def test_old_double_colour_files_still_read(tmp_path):
    """A scene PLY as this writer made it before (double red/green/blue, label/instance in the source dtype)."""
    a = scene_arrays(n=200, k=2, color_dtype=np.float64, label_dtype=np.int64)
    v = np.zeros(200, [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "<f8"), ("green", "<f8"), ("blue", "<f8"),
                       ("label", "<i4"), ("instance", "<i4")])
    for i, c in enumerate("xyz"):
        v[c] = a["xyz"][:, i]
    for i, c in enumerate(("red", "green", "blue")):
        v[c] = a["color"][:, i]
    v["label"], v["instance"] = a["semantic_label"], a["instance_label"]
    names = ("cx", "cy", "cz", "dx", "dy", "dz", "class_id")
    b = np.zeros(len(a["bbox"]), [(n, "<f4") for n in names])
    for i, n in enumerate(names):
        b[n] = a["bbox"][:, i]
    meta = {"keys": list(a), "dtypes": {k: x.dtype.str for k, x in a.items()}, "shapes": {"bbox": list(a["bbox"].shape)},
            "compressed": False}
    old = write_ply(tmp_path / "old.ply", {"vertex": v, "bbox": b}, comments=("toscene " + json.dumps(meta),))
    assert "property double red" in _header(old)
    arrays, _ = read_scene_ply(old)
    for k in a:
        assert arrays[k].dtype == a[k].dtype and np.array_equal(arrays[k], a[k]), k
    assert load_scene(old).arrays["color"].dtype == np.float64


def test_test_split_scene_has_uchar_colours_and_no_labels(tmp_path):
    a = scene_arrays(n=100)
    ply = write_scene_ply(tmp_path / "t.ply", {"xyz": a["xyz"], "color": a["color"]})
    head = _header(ply)
    assert "property uchar red" in head and not any("label" in line for line in head)
