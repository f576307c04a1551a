"""PyTorch datasets over TO-Scene files and Pointcept folders.

`ToSceneTorchDataset(files, label_map="toscene52", transform=...)` returns dict samples in
Pointcept style: `coord` float32 (N, 3), `color` float32 (N, 3) in 0-1, `segment` int64 training
indices (ignore -1 by default), `instance` int64, optional `normal`, `grid_coord`, `inverse`,
`origin_segment`, plus `name` (str), `index` and `source` (int64 scalars).

Randomness: sample i of epoch e draws from `make_rng(seed, "sample", e, i)`, so a sample does not
depend on the worker that makes it or on the order of work: results are the same for any number of
DataLoader workers. Workers share no open file or rng state: every read opens its files itself
(Pointcept folders are memory-mapped with np.load(mmap_mode="r") and only the needed rows copied).
`set_epoch(e)` changes the augmentation stream; with persistent workers call it before the workers
start (or pass a new dataset).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from loaders.label_maps import LoaderLabelMap, get_label_map
from loaders.pointcept import is_scene_folder, read_scene_folder, toscene_labels
from loaders.toscene import TosceneDataset, read_scene, read_split_list
from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import FormatError
from toolkit.seeding import make_rng


def load_sample(path: str | os.PathLike[str], mmap: bool = True) -> dict:
    """Raw numpy sample of one scene: coord float32, color float32 0-255, segment_raw/instance int64."""
    path = Path(path)
    if is_scene_folder(path):
        stored, meta = read_scene_folder(path, mmap=mmap)
        sample = {"coord": np.array(stored["coord"], np.float32), "color": np.array(stored["color"], np.float32)}
        sem, inst = toscene_labels(stored, meta, path)  # raw ids whatever label map segment.npy uses
        if sem is not None:
            sample["segment_raw"], sample["instance"] = sem, inst
        if "normal" in stored:
            sample["normal"] = np.array(stored["normal"], np.float32)
        return sample
    if path.suffix == ".npz":
        scene = read_scene(path, bbox_check="off")
        sample = {"coord": scene.xyz.astype(np.float32, copy=True), "color": scene.color.astype(np.float32)}
        if scene.has_labels:
            sample["segment_raw"] = scene.semantic.astype(np.int64)
            sample["instance"] = scene.instance.astype(np.int64)
        if "normal" in scene.extras:
            sample["normal"] = np.array(scene.extras["normal"], np.float32)
        return sample
    raise FormatError(f"{path}: not a TO-Scene .npz or a Pointcept scene folder")


def to_tensors(sample: dict) -> dict:
    """numpy sample -> torch tensors; colour scaled to 0-1."""
    out = {}
    for k, v in sample.items():
        if isinstance(v, np.ndarray):
            if k == "color":
                v = v.astype(np.float32) / np.float32(255.0)
            out[k] = torch.from_numpy(np.ascontiguousarray(v))
        elif isinstance(v, (int, np.integer)):
            out[k] = torch.tensor(int(v), dtype=torch.int64)
        else:
            out[k] = v
    return out


class ToSceneTorchDataset(Dataset):
    """Scenes (TO-Scene .npz files or Pointcept folders) as dict samples; see the module docstring."""

    def __init__(
        self,
        files: Sequence[str | os.PathLike[str]],
        label_map: str | os.PathLike[str] | LoaderLabelMap = "toscene52",
        transform: Callable[[dict, np.random.Generator], dict] | None = None,
        seed: int = 0,
        ignore_index: int = IGNORE_LABEL,
        mmap: bool = True,
        loop: int = 1,
    ) -> None:
        self.files = [str(f) for f in files]  # plain strings: cheap to pickle into workers
        if not self.files:
            raise FormatError("the dataset has no scene files")
        self.label_map = get_label_map(label_map, ignore_index=ignore_index)
        self.ignore_index = ignore_index
        self.transform = transform
        self.seed = int(seed)
        self.mmap = mmap
        self.loop = int(loop)
        self.epoch = 0

    @classmethod
    def from_split_list(cls, path: str | os.PathLike[str], data_dir=None, **kwargs) -> ToSceneTorchDataset:
        return cls(read_split_list(path, data_dir), **kwargs)

    @classmethod
    def from_layout(cls, root: str | os.PathLike[str], variant: str, split: str, **kwargs) -> ToSceneTorchDataset:
        return cls(TosceneDataset(Path(root), variant).files(split), **kwargs)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.files) * self.loop

    def get(self, index: int, epoch: int | None = None, label_map: LoaderLabelMap | None = None,
            rng_key: tuple = (), tensors: bool = True) -> dict:
        """Sample `index` (mod the file count) with an explicit epoch, label map and rng sub-key."""
        epoch = self.epoch if epoch is None else epoch
        path = self.files[index % len(self.files)]
        data = load_sample(path, mmap=self.mmap)
        lm = self.label_map if label_map is None else label_map
        if "segment_raw" in data:
            data["segment"] = lm.encode(data.pop("segment_raw"))
        rng = make_rng(self.seed, "sample", epoch, index, *rng_key)
        if self.transform is not None:
            data = self.transform(data, rng)
        data["name"] = Path(path).name.removesuffix(".npz")
        data["index"] = int(index)
        return to_tensors(data) if tensors else data

    def __getitem__(self, index: int) -> dict:
        return self.get(int(index))
