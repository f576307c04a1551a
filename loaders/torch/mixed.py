"""Mixing several datasets with sampling ratios and per-source label maps.

The schedule of an epoch is exact: source s gets round(ratio_s * length) items (largest-remainder
rounding, so the counts add up to `length`), shuffled by `make_rng(seed, "mix", epoch)`. Within a
source, items are drawn without replacement (successive random permutations). Item i's content
depends only on (seed, epoch, i), so a DataLoader gives the same batches for any worker count.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from torch.utils.data import Dataset

from loaders.label_maps import LoaderLabelMap, get_label_map
from loaders.torch.dataset import ToSceneTorchDataset
from toolkit.seeding import make_rng


@dataclass
class MixSource:
    """One source: a dataset, its share of the draws, and optionally its own label map."""

    dataset: ToSceneTorchDataset
    ratio: float
    label_map: str | os.PathLike[str] | LoaderLabelMap | None = None
    name: str = ""


def exact_counts(ratios: Sequence[float], length: int) -> np.ndarray:
    r = np.asarray(ratios, np.float64)
    if len(r) == 0 or (r < 0).any() or r.sum() <= 0 or not np.isfinite(r).all():
        raise ValueError(f"mixing ratios must be non-negative and sum to > 0, got {list(ratios)}")
    share = r / r.sum() * length
    counts = np.floor(share).astype(np.int64)
    rest = length - counts.sum()
    counts[np.argsort(-(share - counts), kind="stable")[:rest]] += 1
    return counts


class MixedDataset(Dataset):
    """`length` items per epoch drawn from several sources at fixed ratios; see the module docstring."""

    def __init__(self, sources: Sequence[MixSource], length: int, seed: int = 0) -> None:
        self.sources = list(sources)
        self.length = int(length)
        self.seed = int(seed)
        self.counts = exact_counts([s.ratio for s in self.sources], self.length)
        self.label_maps = [
            None if s.label_map is None else get_label_map(s.label_map, ignore_index=s.dataset.ignore_index)
            for s in self.sources
        ]
        self.set_epoch(0)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)
        rng = make_rng(self.seed, "mix", self.epoch)
        order = rng.permutation(np.repeat(np.arange(len(self.sources)), self.counts))
        items = np.zeros(self.length, np.int64)
        for s, src in enumerate(self.sources):
            where = np.flatnonzero(order == s)
            n = len(src.dataset)
            reps = -(-len(where) // n) if n else 0
            srng = make_rng(self.seed, "mix", self.epoch, "source", s)
            perm = np.concatenate([srng.permutation(n) for _ in range(reps)]) if reps else np.zeros(0, np.int64)
            items[where] = perm[: len(where)]
        self.source_of, self.item_of = order.astype(np.int64), items

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict:
        s, j = int(self.source_of[index]), int(self.item_of[index])
        sample = self.sources[s].dataset.get(j, epoch=self.epoch, label_map=self.label_maps[s],
                                             rng_key=("mix", self.seed, int(index)))
        sample["source"] = sample["index"].new_tensor(s)
        return sample
