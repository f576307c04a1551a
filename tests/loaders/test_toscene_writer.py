import numpy as np
import pytest

from loaders.toscene import (
    TOSCENE_KEYS,
    bboxes_from_labels,
    split_line,
    toscene_arrays,
    write_class_means,
    write_scene_file,
)
from toolkit.contracts import LabelledCloud
from toolkit.errors import ContractError
from toolkit.taxonomy import tabletop_class


def _cloud():
    xyz = np.array([[0, 0, 0], [1, 1, 1], [0.1, 0.2, 0.3], [0.3, 0.1, 0.2], [2, 2, 2], [2.5, 2, 2.2], [9, 9, 9]], np.float32)
    sem = [7, 2, 57, 57, 45, 45, -1]
    inst = [0, 0, 3, 3, 1, 1, -1]
    return LabelledCloud(xyz, np.full((7, 3), 9), np.zeros((7, 3)), sem, inst)


def test_arrays_map_ignore_to_unannotated_and_boxes_are_sorted():
    arrays = toscene_arrays(_cloud())
    assert tuple(arrays) == TOSCENE_KEYS
    assert arrays["semantic_label"].tolist() == [7, 2, 57, 57, 45, 45, 0]
    assert arrays["instance_label"].tolist() == [0, 0, 3, 3, 1, 1, 0]
    box = arrays["bbox"]
    assert box[:, 6].tolist() == [45, 57]  # instance 1 first, then 3
    np.testing.assert_allclose(box[0, :6], [2.25, 2, 2.1, 0.5, 0, 0.2], atol=1e-6)
    np.testing.assert_allclose(box[1, :6], [0.2, 0.15, 0.25, 0.2, 0.1, 0.1], atol=1e-6)


def test_mixed_class_instance_is_refused():
    with pytest.raises(ContractError, match="instance 5 has points of several classes"):
        bboxes_from_labels(np.zeros((2, 3)), np.array([57, 45]), np.array([5, 5]))


def test_written_file_reads_back_exactly(tmp_path):
    path = write_scene_file(tmp_path / "id0.npz", _cloud())
    with np.load(path, allow_pickle=False) as z:
        assert z.files == list(TOSCENE_KEYS)
        ref = toscene_arrays(_cloud())
        for k in TOSCENE_KEYS:
            assert z[k].dtype == ref[k].dtype and np.array_equal(z[k], ref[k])


def test_split_line_pattern_and_means(tmp_path):
    line = split_line(7, 3, 0.004)
    assert line == "tabletop0003_00_id7_0.004" and line.split("_")[2] + ".npz" == "id7.npz"
    path = write_class_means(tmp_path / "m.npz", {57: [np.array([0.1, 0.2, 0.3]), np.array([0.3, 0.2, 0.1])]})
    with np.load(path) as z:
        means = z["arr_0"]
    assert means.shape == (52, 3) and means.dtype == np.float64
    np.testing.assert_allclose(means[tabletop_class("mug").train_index], [0.2, 0.2, 0.2])
    np.testing.assert_allclose(means[tabletop_class("can").train_index], tabletop_class("can").mean_size)
