import numpy as np
import pytest
from loaders_testdata import build_dataset, scene_arrays

from loaders.toscene import TosceneDataset, discover, read_scene, read_split_list, split_candidates
from toolkit.errors import FormatError
from toolkit.io import write_npz_atomic, write_text_atomic


def test_split_line_conventions():
    assert split_candidates("scene0309_01_id0_0.003") == ["id0.npz", "scene0309_01_id0_0.003.npz"]
    assert split_candidates("scene0644_00_07") == ["scene0644_00_07.npz"]
    assert split_candidates("id12.npz") == ["id12.npz"]


def test_both_conventions_resolve(tmp_path):
    data = tmp_path / "TO_Vanilla" / "train"
    data.mkdir(parents=True)
    a = scene_arrays(n=50, k=1)
    write_npz_atomic(data / "id0.npz", a)
    write_npz_atomic(data / "scene0001_00_id9_0.004.npz", a)
    write_npz_atomic(data / "scene0644_00_07.npz", a)
    lst = tmp_path / "meta_data" / "TO_Vanilla" / "train.txt"
    lst.parent.mkdir(parents=True)
    write_text_atomic(lst, "scene0309_01_id0_0.003\n\n# comment\nscene0001_00_id9_0.004\nscene0644_00_07\n")
    files = read_split_list(lst)
    assert [f.name for f in files] == ["id0.npz", "scene0001_00_id9_0.004.npz", "scene0644_00_07.npz"]


def test_missing_file_lists_what_was_tried(tmp_path):
    (tmp_path / "TO-crowd" / "val").mkdir(parents=True)
    lst = tmp_path / "meta_data" / "TO-crowd" / "val.txt"
    lst.parent.mkdir(parents=True)
    lst.write_text("scene0309_01_id4_0.003\n")
    with pytest.raises(FormatError) as info:
        read_split_list(lst)
    msg = str(info.value)
    assert str(lst) in msg and "line 1" in msg and "id4.npz" in msg and "scene0309_01_id4_0.003.npz" in msg


@pytest.mark.parametrize("folder, variant", [("TO_Vanilla", "vanilla"), ("TO-crowd", "crowd"),
                                             ("TO_ScanNet", "scannet"), ("TO-Real", "real")])
def test_dataset_discovery_is_case_and_dash_insensitive(tmp_path, folder, variant):
    made = build_dataset(tmp_path, folder=folder, per_split=2, n=200)
    [ds] = discover(tmp_path)
    assert ds.variant == variant and ds.splits() == ["train", "val", "test"]
    for split, paths in made.items():
        assert ds.files(split) == paths
    assert ds.means_path is not None and ds.means_path.is_file()
    assert read_scene(ds.files("test")[0]).semantic is None
    assert TosceneDataset(tmp_path, f"TO-{variant.upper()}").files("train") == made["train"]


def test_files_without_split_list_are_globbed_and_real_without_split_folders(tmp_path):
    real = tmp_path / "TO_Real"
    real.mkdir()
    for i in (2, 0, 1):
        write_npz_atomic(real / f"id{i}.npz", {"xyz": np.zeros((3, 3), np.float32), "color": np.zeros((3, 3), np.uint8)})
    ds = TosceneDataset(tmp_path, "real")
    assert ds.splits() == ["test"] and [p.name for p in ds.files("test")] == ["id0.npz", "id1.npz", "id2.npz"]
    with pytest.raises(FormatError, match="unknown TO-Scene variant"):
        TosceneDataset(tmp_path, "mega")
