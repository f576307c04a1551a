"""Synthetic TO-Scene arrays and small dataset trees for the loaders tests (built here, no real data)."""

from __future__ import annotations

import numpy as np

from loaders.toscene import bboxes_from_labels, split_line, write_split_list
from toolkit.io import write_npz_atomic
from toolkit.taxonomy import tabletop_ids


def scene_arrays(n: int = 2000, k: int = 5, seed: int = 0, xyz_dtype=np.float32, label_dtype=np.int32,
                 color_dtype=np.uint8, boxes: bool = True) -> dict[str, np.ndarray]:
    """A table (id 7) with `k` tabletop objects on it; instance 0 is background."""
    rng = np.random.default_rng(seed)
    xyz = rng.uniform([-0.6, -0.4, 0.0], [0.6, 0.4, 0.8], size=(n, 3))
    sem = np.full(n, 7, np.int64)
    sem[xyz[:, 2] < 0.05] = 2
    inst = np.zeros(n, np.int64)
    ids = rng.choice(np.array(tabletop_ids()), size=k, replace=False)
    per = n // (2 * k) if k else 0
    for j in range(k):
        sl = slice(j * per, (j + 1) * per)
        centre = rng.uniform([-0.4, -0.3, 0.75], [0.4, 0.3, 0.78])
        xyz[sl] = centre + rng.uniform(-0.05, 0.05, size=(per, 3))
        sem[sl] = ids[j]
        inst[sl] = j + 1
    color = rng.integers(0, 256, size=(n, 3))
    arrays = {
        "xyz": xyz.astype(xyz_dtype),
        "color": color.astype(color_dtype),
        "semantic_label": sem.astype(label_dtype),
        "instance_label": inst.astype(label_dtype),
    }
    if boxes:
        arrays["bbox"] = bboxes_from_labels(arrays["xyz"].astype(np.float64), sem, inst)
    return arrays


def build_dataset(root, variant: str = "vanilla", splits=("train", "val"), per_split: int = 3, n: int = 1500,
                  folder: str | None = None, test_split: bool = True, compress: bool = False):
    """A TO-Scene dataset tree with split lists in the dataset's line pattern; returns {split: [paths]}."""
    folder = folder or f"TO-{variant}"
    out = {}
    index = 0
    for split in (*splits, *(("test",) if test_split else ())):
        paths, lines = [], []
        for _ in range(per_split):
            arrays = scene_arrays(n=n, k=3, seed=index)
            if split == "test":
                arrays = {"xyz": arrays["xyz"], "color": arrays["color"]}
            p = root / folder / split / f"id{index}.npz"
            p.parent.mkdir(parents=True, exist_ok=True)
            write_npz_atomic(p, arrays, compress=compress)
            paths.append(p)
            lines.append(split_line(index, index, 0.004))
            index += 1
        write_split_list(root / "meta_data" / folder / f"{split}.txt", lines)
        out[split] = paths
    means = root / "meta_data" / "means" / f"{folder}-means.npz"
    means.parent.mkdir(parents=True, exist_ok=True)
    write_npz_atomic(means, {"arr_0": np.arange(156, dtype=np.float64).reshape(52, 3) / 100})
    return out
