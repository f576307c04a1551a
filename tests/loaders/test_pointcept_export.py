"""Issue 20 Build 2 / Done-when 2: Pointcept output reads as Pointcept's `DefaultDataset.get_data` reads it.

`_get_data` below does what `pointcept/datasets/defaults.py` DefaultDataset.get_data does (listdir of the
scene folder, `np.load` of every `<asset>.npy` in VALID_ASSETS, coord/color/normal cast to float32,
segment/instance reshaped and cast to int32, -1 filled in when missing); the checks compare with an
independent computation from the source arrays and `toolkit.taxonomy`, with no remapping of what it loads.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from loaders_testdata import build_dataset, scene_arrays

from loaders.convert import convert_dataset, convert_scene, load_scene
from loaders.pointcept import POINTCEPT_ASSETS
from toolkit.errors import ToolkitError
from toolkit.io import write_npz_atomic
from toolkit.taxonomy import class_name, tabletop_ids

VALID_ASSETS = ["coord", "color", "normal", "strength", "segment", "instance", "pose"]


def _get_data(data_path: str) -> dict:
    data_dict = {}
    for asset in os.listdir(data_path):
        if not asset.endswith(".npy") or asset[:-4] not in VALID_ASSETS:
            continue
        data_dict[asset[:-4]] = np.load(os.path.join(data_path, asset))
    stored = {k: v.dtype for k, v in data_dict.items()}
    for k in ("coord", "color", "normal"):
        if k in data_dict:
            data_dict[k] = data_dict[k].astype(np.float32)
    for k in ("segment", "instance"):
        if k in data_dict:
            data_dict[k] = data_dict[k].reshape([-1]).astype(np.int32)
        else:
            data_dict[k] = np.ones(data_dict["coord"].shape[0], dtype=np.int32) * -1
    return data_dict | {"_stored_dtypes": stored}


def _index_of(raw: np.ndarray) -> np.ndarray:
    """toscene52 by hand: tabletop ids in ascending order -> 0..51, everything else -1."""
    ids = sorted(tabletop_ids())
    lut = np.full(256, -1, np.int64)
    lut[ids] = np.arange(len(ids))
    return lut[raw.astype(np.int64)]


def test_assets_list_is_pointcepts():
    assert tuple(VALID_ASSETS) == POINTCEPT_ASSETS


@pytest.mark.parametrize("label_map", [None, "toscene52", "toscene53", "raw"])
def test_dataset_reads_as_default_dataset_without_remapping(tmp_path, label_map):
    made = build_dataset(tmp_path / "src", splits=("train", "val"), per_split=2, n=600)
    kwargs = {} if label_map is None else {"label_map": label_map}
    convert_dataset(tmp_path / "src", tmp_path / "pc", to="pointcept", progress=False, **kwargs)
    data_root = tmp_path / "pc" / "TO-vanilla"  # Pointcept: data_root/<split>/<scene>/
    for split, files in made.items():
        scenes = sorted(os.listdir(data_root / split))
        assert scenes == sorted(f.stem for f in files)  # only scene folders in a split folder (glob(split/*))
        for f in files:
            src = load_scene(f).arrays
            data = _get_data(str(data_root / split / f.stem))
            stored = data.pop("_stored_dtypes")
            # written in the dtypes get_data casts to, so its casts change nothing
            assert stored["coord"] == np.float32 and stored["color"] == np.float32
            assert np.array_equal(data["coord"], src["xyz"].astype(np.float32))
            assert data["color"].min() >= 0 and data["color"].max() <= 255
            assert np.array_equal(data["color"], src["color"].astype(np.float32))
            meta = json.loads((data_root / split / f.stem / "meta.json").read_text())
            assert set(meta["files"]) == {p[:-4] for p in os.listdir(data_root / split / f.stem) if p.endswith(".npy")}
            if split == "test":  # no labels: Pointcept fills -1 itself, and meta claims no segment
                assert "segment" not in stored and (data["segment"] == -1).all() and "segment" not in meta["files"]
                continue
            assert stored["segment"] == np.int32 and stored["instance"] == np.int32
            if label_map == "raw":
                assert np.array_equal(data["segment"], src["semantic_label"]) and meta["label_map"]["name"] == "raw"
            else:
                expected = _index_of(src["semantic_label"])
                assert np.array_equal(data["segment"], expected)
                n_classes = 53 if label_map == "toscene53" else 52
                assert data["segment"].min() >= -1 and data["segment"].max() < n_classes
                assert (data["segment"] == -1).any() and (data["segment"] >= 0).any()  # table/floor ignored
                lm = meta["label_map"]
                assert lm["name"] == (label_map or "toscene52") and lm["num_classes"] == n_classes
                assert lm["ignore_index"] == -1 and len(lm["class_names"]) == n_classes
                for raw in np.unique(src["semantic_label"][expected >= 0]):
                    idx = lm["raw_to_index"][str(int(raw))]
                    assert lm["class_names"][idx] == class_name(int(raw))
            inst = src["instance_label"].astype(np.int64)
            assert np.array_equal(data["instance"], np.where(inst > 0, inst, -1))
            holds = meta["files"]["segment"]["holds"]
            assert ("raw TO-Scene" in holds) if label_map == "raw" else ("-1 = ignore" in holds)


def test_float64_and_float_colours_stay_exact_beside_the_float32_files(tmp_path):
    a = scene_arrays(n=500, k=3, xyz_dtype=np.float64, color_dtype=np.float64)
    a["xyz"] = a["xyz"] + 1e-9
    a["color"] = a["color"] * 0.5 + 0.25
    a["normal"] = np.random.default_rng(1).normal(size=(500, 3))
    src = write_npz_atomic(tmp_path / "id3.npz", a)
    folder = convert_scene(src, tmp_path / "id3", to="pointcept")
    data = _get_data(str(folder))
    stored = data.pop("_stored_dtypes")
    assert stored["coord"] == stored["color"] == stored["normal"] == np.float32
    assert np.allclose(data["coord"], a["xyz"], atol=1e-6) and np.allclose(data["normal"], a["normal"], atol=1e-6)
    back = convert_scene(folder, tmp_path / "back.npz", to="toscene")
    assert back.read_bytes() == src.read_bytes()


def test_coordinates_beyond_float32_are_refused_and_label_map_only_for_pointcept(tmp_path):
    a = scene_arrays(n=100, k=0, xyz_dtype=np.float64)
    a["xyz"][0, 0] = 1e300
    src = write_npz_atomic(tmp_path / "id0.npz", a)
    with pytest.raises(ToolkitError, match="'xyz': coordinates up to 1e\\+300 m, beyond float32's range"):
        convert_scene(src, tmp_path / "id0", to="pointcept")
    assert not (tmp_path / "id0").exists()
    ok = write_npz_atomic(tmp_path / "id1.npz", scene_arrays(n=100))
    with pytest.raises(ToolkitError, match="--label-map applies to --to pointcept only"):
        convert_scene(ok, tmp_path / "x.ply", to="ply", label_map="toscene52")
    with pytest.raises(ToolkitError, match="unknown label map 'toscene99'"):
        convert_scene(ok, tmp_path / "id1", to="pointcept", label_map="toscene99")
    assert sorted(os.listdir(tmp_path)) == ["id0.npz", "id1.npz"]


def test_version_1_folders_still_read(tmp_path):
    """A folder as the previous writer made it: raw ids in segment.npy, instance 0 = background, stored
    dtypes kept where float32/uint8 could not hold them, meta.json version 1."""
    from loaders.pointcept import read_scene_folder, toscene_labels

    a = scene_arrays(n=300, k=3, xyz_dtype=np.float64, label_dtype=np.int64)
    a["xyz"] = a["xyz"] + 1e-9
    folder = tmp_path / "id5"
    folder.mkdir()
    files = {"coord": a["xyz"], "color": a["color"], "segment": a["semantic_label"].astype(np.int32),
             "instance": a["instance_label"].astype(np.int32), "bbox": a["bbox"]}
    for stem, arr in files.items():
        np.save(folder / f"{stem}.npy", arr)
    meta = {"format": "tabletop.pointcept_scene", "version": 1, "name": "id5", "keys": list(a),
            "dtypes": {k: v.dtype.str for k, v in a.items()}, "files": {k: v.dtype.str for k, v in files.items()},
            "compressed": False, "num_points": 300, "segment": "raw TO-Scene semantic ids"}
    (folder / "meta.json").write_text(json.dumps(meta))
    back = load_scene(folder).arrays
    assert list(back) == list(a) and all(back[k].dtype == a[k].dtype and np.array_equal(back[k], a[k]) for k in a)
    sem, inst = toscene_labels(*read_scene_folder(folder))
    assert np.array_equal(sem, a["semantic_label"]) and np.array_equal(inst, a["instance_label"])
    # re-exported, it becomes a version-2 folder with indices
    out = convert_scene(folder, tmp_path / "v2", to="pointcept")
    assert json.loads((out / "meta.json").read_text())["version"] == 2
    assert np.array_equal(np.load(out / "segment.npy"), _index_of(a["semantic_label"]))


def test_rewriting_a_folder_with_another_label_map_leaves_no_stale_file(tmp_path):
    from loaders.pointcept import read_scene_folder, toscene_labels, write_scene_folder

    a = scene_arrays(n=300, k=3)
    a["normal"] = np.tile(np.float32([0, 0, 1]), (300, 1))
    folder = write_scene_folder(tmp_path / "s", a)  # toscene52: raw ids kept aside
    assert (folder / "toscene_semantic_label.npy").is_file() and (folder / "normal.npy").is_file()
    b = scene_arrays(n=300, k=2, seed=5)  # another scene, raw ids, no normals
    write_scene_folder(folder, b, label_map="raw")
    assert not (folder / "toscene_semantic_label.npy").exists() and not (folder / "normal.npy").exists()
    back = load_scene(folder).arrays
    assert list(back) == list(b) and all(np.array_equal(back[k], b[k]) for k in b)
    sem, _ = toscene_labels(*read_scene_folder(folder))
    assert np.array_equal(sem, b["semantic_label"])
