"""A torch dataset of generated scenes with their grasp labels (issue 19), and its collate.

`GraspSceneDataset(root, split=None)` finds every scene of a `tabletop generate` dataset root that has a
`sidecar/TO-<variant>/id<N>/grasps.npz` (written with `grasps.enabled=true`) and yields one dict per scene:

    coord          (N, 3) float32   the fused TO-Scene cloud, world metres (z up)
    color          (N, 3) float32   RGB in 0-1
    segment        (N,)   int64     training ids of the label map (ignore_index where unlabelled)
    instance       (N,)   int64     instance ids (0 background, -1 unlabelled)
    grasp_pose     (G, 4, 4) float32  T_world_from_grasp (TCP between the pads, +z approach, +x closing)
    grasp_width    (G,)   float32   object width between the pads at planning (m; the opening for fallback grasps)
    grasp_label    (G,)   float32   1.0 lifted in the MuJoCo trial, 0.0 not
    grasp_reason   (G,)   int64     index into `reason_names` (grasps.npz)
    grasp_instance (G,)   int64     the object the grasp was meant for (an `instance` id)
    contact_index  (C,)   int64     cloud points between the open pads, all grasps concatenated
    contact_offset (G+1,) int64     grasp k's points: contact_index[contact_offset[k]:contact_offset[k+1]]
    name (str), index (int64 scalar)

The points are not resampled or augmented: grasp poses and contact indices refer to the stored cloud.

`collate_grasps(batch)` concatenates a batch of such samples: points as `collate_points` does (`offset` (B,)
cumulative point counts), grasps concatenated with `grasp_batch` (sum G,) the sample each belongs to and
`grasp_offset` (B,) cumulative grasp counts; `contact_index` is shifted into the batched `coord` (by each
sample's first point) and `contact_offset` (sum G + 1,) runs over all grasps of the batch.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from loaders.grasps_npz import GRASPS_FORMAT, read_grasps_npz  # noqa: F401 - GRASPS_FORMAT re-exported
from loaders.label_maps import LoaderLabelMap, get_label_map
from loaders.toscene import read_scene
from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import FormatError

POINT_KEYS = ("coord", "color", "segment", "instance")
GRASP_KEYS = ("grasp_pose", "grasp_width", "grasp_label", "grasp_reason", "grasp_instance")


def grasp_scenes(root: str | os.PathLike[str], split: str | None = None) -> list[tuple[Path, Path]]:
    """(cloud, grasps.npz) of every scene with grasp labels under a dataset root (in scene index order),
    only those of `split` when given. FormatError naming the root when there are none."""
    root = Path(root)
    out = []
    for side in root.glob("sidecar/TO-*/id*"):
        npz, record = side / "grasps.npz", side / "scene.json"
        if not (npz.is_file() and record.is_file()):
            continue
        try:
            rec = json.loads(record.read_text())
        except (OSError, ValueError) as exc:
            raise FormatError(f"{record}: unreadable scene description ({exc})") from exc
        if split is not None and rec.get("split") != split:
            continue
        cloud = rec.get("files", {}).get("cloud")
        if not cloud:
            raise FormatError(f"{record}: field 'files.cloud' missing (the scene's TO-Scene cloud)")
        out.append((int(rec.get("index", side.name[2:])), root / cloud, npz))
    if not out:
        raise FormatError(f"{root}: no scenes with grasp labels{f' in split {split}' if split else ''} "
                          "(expected sidecar/TO-<variant>/id<N>/grasps.npz; generate with grasps.enabled=true)")
    return [(c, g) for _, c, g in sorted(out)]


def read_grasp_arrays(path: str | os.PathLike[str], points: int | None = None) -> dict[str, np.ndarray]:
    """The arrays of a grasps.npz, checked (`loaders.grasps_npz.read_grasps_npz`); FormatError naming the file
    and the field that is wrong. `points`: the cloud's point count (contact indices must index it)."""
    return read_grasps_npz(path, points)


class GraspSceneDataset(Dataset):
    """Scenes with their grasps as dict samples (see the module docstring)."""

    def __init__(self, root: str | os.PathLike[str], split: str | None = None,
                 label_map: str | os.PathLike[str] | LoaderLabelMap = "toscene52", ignore_index: int = IGNORE_LABEL):
        self.scenes = [(str(c), str(g)) for c, g in grasp_scenes(root, split)]  # plain strings: cheap to pickle
        self.label_map = get_label_map(label_map, ignore_index=ignore_index)

    def __len__(self) -> int:
        return len(self.scenes)

    def __getitem__(self, index: int) -> dict:
        cloud_path, grasp_path = self.scenes[int(index)]
        s = read_scene(cloud_path, bbox_check="off")
        if not s.has_labels:
            raise FormatError(f"{cloud_path}: has no labels (a test-split file)")
        a = read_grasp_arrays(grasp_path, len(s.xyz))
        t = torch.from_numpy
        return {
            "coord": t(np.ascontiguousarray(s.xyz, np.float32)),
            "color": t(np.asarray(s.color, np.float32) / np.float32(255.0)),
            "segment": t(self.label_map.encode(np.asarray(s.semantic).astype(np.int64))),
            "instance": t(np.asarray(s.instance).astype(np.int64)),
            "grasp_pose": t(np.ascontiguousarray(a["pose"], np.float32)),
            "grasp_width": t(a["width"].astype(np.float32)),
            "grasp_label": t(a["success"].astype(np.float32)),
            "grasp_reason": t(a["reason"].astype(np.int64)),
            "grasp_instance": t(a["instance"].astype(np.int64)),
            "contact_index": t(a["contact_indices"].astype(np.int64)),
            "contact_offset": t(a["contact_offsets"].astype(np.int64)),
            "name": Path(cloud_path).name.removesuffix(".npz"),
            "index": torch.tensor(int(index), dtype=torch.int64),
        }


def collate_grasps(batch: list[dict]) -> dict:
    """A batch of `GraspSceneDataset` samples as one dict (see the module docstring)."""
    if not batch:
        raise ValueError("cannot collate an empty batch")
    counts = torch.tensor([len(b["coord"]) for b in batch], dtype=torch.int64)
    offset = torch.cumsum(counts, 0)
    starts = offset - counts
    grasps = torch.tensor([len(b["grasp_pose"]) for b in batch], dtype=torch.int64)
    out: dict = {"offset": offset, "grasp_offset": torch.cumsum(grasps, 0),
                 "grasp_batch": torch.repeat_interleave(torch.arange(len(batch)), grasps)}
    for k in POINT_KEYS + GRASP_KEYS:
        out[k] = torch.cat([b[k] for b in batch], 0)
    out["contact_index"] = torch.cat([b["contact_index"] + s for b, s in zip(batch, starts, strict=True)], 0)
    shifts = torch.cumsum(torch.tensor([0] + [len(b["contact_index"]) for b in batch[:-1]]), 0)
    out["contact_offset"] = torch.cat([torch.zeros(1, dtype=torch.int64)]
                                      + [b["contact_offset"][1:] + s for b, s in zip(batch, shifts, strict=True)], 0)
    out["index"] = torch.stack([b["index"] for b in batch])
    out["name"] = [b["name"] for b in batch]
    return out


__all__ = ["GraspSceneDataset", "collate_grasps", "grasp_scenes", "read_grasp_arrays"]
