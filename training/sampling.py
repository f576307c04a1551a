"""Train-time sampling for the CPU recipes: crops centred on objects, and class weights for the loss.

Why: in a generated vanilla scene at 1 cm voxels 80-90 % of the points are background (floor,
table, chairs) and a random 12k-point crop holds 84 % background on average; 13 % of such crops
hold no object point at all (docs/training.md). `ObjectCrop` centres most crops on a random object
point instead, and `class_weights` gives rare classes a larger share of the cross-entropy.

Both act on the numpy sample dicts of `loaders.torch` (`coord` float32 (N, 3) metres, `segment`
int64 training index, -1 ignore, `instance` int64, 0 background).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from loaders.torch.transforms import (
    ChromaticAugment,
    Compose,
    GridSample,
    RandomFlip,
    RandomJitter,
    RandomRotateZ,
    RandomScale,
    select,
)


class ObjectCrop:
    """At most `max_points` points: the nearest ones to a centre drawn from an object point.

    With probability `object_share` the centre is a uniformly random point of a uniformly random
    instance (instance >= 1), so small objects are centred as often as large ones; otherwise (or
    when the sample has no object) a uniformly random point of the sample. Like
    `loaders.torch.Crop`, it drops `inverse` / `origin_segment` (training only).
    """

    def __init__(self, max_points: int, object_share: float = 0.9) -> None:
        if not 0.0 <= object_share <= 1.0:
            raise ValueError(f"object_share must be in [0, 1], got {object_share}")
        self.max_points, self.object_share = int(max_points), float(object_share)

    def centre(self, data: dict, rng: np.random.Generator) -> np.ndarray:
        coord = data["coord"]
        draw_object = rng.random() < self.object_share
        inst = data.get("instance")
        if draw_object and inst is not None and len(inst) == len(coord):
            ids = np.unique(inst[inst >= 1])
            if len(ids):
                members = np.flatnonzero(inst == ids[rng.integers(len(ids))])
                return coord[members[rng.integers(len(members))]]
        return coord[rng.integers(len(coord))]

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        coord = data["coord"]
        n = len(coord)
        if n <= self.max_points:
            return data
        c = self.centre(data, rng)
        d2 = np.einsum("ij,ij->i", coord - c, coord - c)
        idx = np.sort(np.argpartition(d2, self.max_points - 1)[: self.max_points])
        out = select(data, idx)
        for k in ("inverse", "origin_segment"):
            out.pop(k, None)
        return out


def recipe_transforms(voxel_size: float, max_points: int, augment: bool, crop: str,
                      object_share: float) -> Callable:
    """The train transform of a DataConfig: [augment] -> grid sample -> crop ("random" | "object")."""
    from loaders.torch.transforms import Crop

    if crop == "object":
        cropper: Callable = ObjectCrop(max_points, object_share)
    elif crop == "random":
        cropper = Crop(max_points)
    else:
        raise ValueError(f"crop must be 'random' or 'object', got {crop!r}")
    aug: list = [RandomRotateZ(), RandomScale(), RandomFlip(), RandomJitter(), ChromaticAugment()] if augment else []
    return Compose([*aug, GridSample(voxel_size, return_inverse=False), cropper])


def label_counts(segments: Sequence[np.ndarray], num_classes: int) -> np.ndarray:
    """(C,) int64 points per training index over `segments` (each (N,) int64; -1 and out-of-range skipped)."""
    total = np.zeros(num_classes, np.int64)
    for s in segments:
        s = np.asarray(s, np.int64)
        s = s[(s >= 0) & (s < num_classes)]
        total += np.bincount(s, minlength=num_classes)
    return total


def class_weights(counts: np.ndarray, mode: str, power: float = 0.5, max_ratio: float = 50.0) -> np.ndarray:
    """(C,) float64 cross-entropy weights from per-class point counts.

    `mode`: "none" -> all 1; "inverse_freq" -> w_c proportional to f_c ** -power (f = share of the
    labelled points; power 0.5 is the inverse square root), clipped to `max_ratio` times the
    smallest weight, classes without points get the largest weight. Normalised so that the
    point-weighted mean is 1: sum_c f_c w_c = 1 (the loss keeps its scale on the training mix).
    """
    counts = np.asarray(counts, np.float64)
    c = len(counts)
    if mode == "none":
        return np.ones(c)
    if mode != "inverse_freq":
        raise ValueError(f"class weighting must be 'none' or 'inverse_freq', got {mode!r}")
    if counts.sum() <= 0:
        return np.ones(c)
    f = counts / counts.sum()
    w = np.zeros(c)
    present = f > 0
    w[present] = f[present] ** -power
    w_min = w[present].min()
    w = np.minimum(w, w_min * max_ratio)
    w[~present] = w[present].max()
    return w / float((f * w).sum())
