"""Writing TO-Scene files.

Layout written under a dataset root:
    TO-<variant>/<split>/id<N>.npz                 one scene
    meta_data/TO-<variant>/<split>.txt             split lists, one line per scene
    meta_data/means/TO-<variant>-means.npz         per-class mean box size, key arr_0, float64 (52, 3)

An .npz holds exactly `xyz` float32 (N, 3) metres z-up, `color` uint8 (N, 3) 0-255,
`semantic_label` int32 (N,) raw ids, `instance_label` int32 (N,) (0 = background), and `bbox`
float32 (K, 7) `cx, cy, cz, dx, dy, dz, class_id`, one row per tabletop instance in ascending
instance-id order. Files are uncompressed and byte-deterministic.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from toolkit.contracts import LabelledCloud
from toolkit.conventions import BACKGROUND_INSTANCE, IGNORE_LABEL, UNANNOTATED_ID
from toolkit.errors import ContractError
from toolkit.io import write_npz_atomic, write_text_atomic
from toolkit.taxonomy import is_tabletop_id, tabletop_classes

TOSCENE_KEYS = ("xyz", "color", "semantic_label", "instance_label", "bbox")


def variant_folder(variant: str) -> str:
    """"vanilla" -> "TO-vanilla" (the folder name used for data and split lists)."""
    return f"TO-{variant}"


def bboxes_from_labels(xyz: np.ndarray, semantic: np.ndarray, instance: np.ndarray) -> np.ndarray:
    """(K, 7) float32 axis-aligned boxes of every tabletop instance, ascending instance id.

    Each row is `cx, cy, cz, dx, dy, dz, class_id` over that instance's points. An instance whose
    points carry more than one semantic id is a contract violation (ContractError).
    """
    rows = []
    for iid in np.unique(instance):
        if iid <= BACKGROUND_INSTANCE:
            continue
        mask = instance == iid
        classes = np.unique(semantic[mask])
        if len(classes) != 1:
            raise ContractError(f"instance {iid} has points of several classes {classes.tolist()}")
        cls = int(classes[0])
        if not is_tabletop_id(cls):
            continue
        pts = xyz[mask].astype(np.float64)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        rows.append([*((lo + hi) / 2.0), *(hi - lo), cls])
    return np.asarray(rows, np.float32).reshape(-1, 7)


def toscene_arrays(cloud: LabelledCloud) -> dict[str, np.ndarray]:
    """The five TO-Scene arrays of a labelled cloud; in-memory IGNORE_LABEL becomes 0 on disk."""
    semantic = np.where(cloud.semantic == IGNORE_LABEL, UNANNOTATED_ID, cloud.semantic).astype(np.int32)
    instance = np.where(cloud.instance == IGNORE_LABEL, BACKGROUND_INSTANCE, cloud.instance).astype(np.int32)
    return {
        "xyz": cloud.xyz.astype(np.float32),
        "color": cloud.color.astype(np.uint8),
        "semantic_label": semantic,
        "instance_label": instance,
        "bbox": bboxes_from_labels(cloud.xyz, semantic, instance),
    }


def write_scene_file(path: str | Path, cloud: LabelledCloud) -> Path:
    """Write one scene's .npz atomically (exactly the five keys)."""
    arrays = toscene_arrays(cloud)
    assert tuple(arrays) == TOSCENE_KEYS
    return write_npz_atomic(path, arrays)


def split_line(scene_index: int, table_index: int, voxel_size: float) -> str:
    """A split-list line in the dataset's pattern `<scan>_<id>_<voxel>`, e.g. `tabletop0003_00_id7_0.004`.

    Consumers derive the file name from the third `_`-separated field (`id7` -> `id7.npz`).
    """
    return f"tabletop{table_index:04d}_00_id{scene_index}_{voxel_size:.3f}"


def write_split_list(path: str | Path, lines: Iterable[str]) -> Path:
    text = "".join(f"{line}\n" for line in lines)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(path, text)


def write_class_means(path: str | Path, sizes_by_class: Mapping[int, list[np.ndarray]]) -> Path:
    """Per-class mean box size (52, 3) float64 in training-index order, key `arr_0`.

    Classes without any box keep the dataset's own prior from the taxonomy.
    """
    means = np.zeros((52, 3), np.float64)
    for cls in tabletop_classes():
        sizes = sizes_by_class.get(cls.id, [])
        means[cls.train_index] = np.mean(sizes, axis=0) if len(sizes) else cls.mean_size
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return write_npz_atomic(path, {"arr_0": means})
