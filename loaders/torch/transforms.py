"""Seeded, vectorised point-cloud transforms on sample dicts (numpy arrays, Pointcept key names).

A sample holds per-point arrays `coord` float32 (N, 3), `color` float32 (N, 3) on 0-255, `segment`
int64, `instance` int64 and optionally `normal`, `grid_coord`; each transform is called as
`t(sample, rng)` with a `numpy.random.Generator` and returns the sample (new arrays, inputs are not
modified in place). No transform reads global random state and none loops over points in Python.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Keys holding one row per (sampled) point; transforms that select points index all of them.
POINT_KEYS = ("coord", "color", "normal", "segment", "instance", "grid_coord", "segment_raw")


def point_keys(data: dict) -> list[str]:
    n = len(data["coord"])
    return [k for k in POINT_KEYS if k in data and len(data[k]) == n]


def select(data: dict, idx: np.ndarray) -> dict:
    out = dict(data)
    for k in point_keys(data):
        out[k] = data[k][idx]
    return out


def grid_sample_indices(coord: np.ndarray, voxel_size: float, rng: np.random.Generator | None):
    """(kept, inverse, grid): one point per occupied voxel and every point's voxel.

    `kept[v]` is the point kept for voxel v (a uniformly random member when `rng` is given, else the
    first in input order); `inverse[i]` is the voxel of point i, so `kept[inverse[i]]` is in the
    same voxel as point i and `pred_full = pred_kept[inverse]` gives a full-resolution prediction.
    Voxels are ordered by their grid key. One argsort, no Python loop over points.
    """
    n = len(coord)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3), np.int64)
    c = np.asarray(coord, np.float64)
    grid = np.floor((c - c.min(axis=0)) / voxel_size).astype(np.int64)
    dims = grid.max(axis=0) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) >= 2.0**62:
        raise ValueError(f"grid of {dims.tolist()} voxels is too large for voxel size {voxel_size}")
    key = (grid[:, 0] * dims[1] + grid[:, 1]) * dims[2] + grid[:, 2]
    order = np.argsort(key)  # deterministic for a given input
    sorted_key = key[order]
    first = np.empty(n, bool)
    first[0] = True
    np.not_equal(sorted_key[1:], sorted_key[:-1], out=first[1:])
    starts = np.flatnonzero(first)
    if rng is not None:  # a uniformly random member of each voxel
        sizes = np.diff(np.append(starts, n))
        pick = starts + (rng.random(len(starts)) * sizes).astype(np.int64)
        kept = order[np.minimum(pick, starts + sizes - 1)]
    else:  # the first point in input order
        kept = np.minimum.reduceat(order, starts)
    inverse = np.empty(n, np.int64)
    inverse[order] = np.cumsum(first) - 1
    return kept, inverse, grid[kept]


class GridSample:
    """Keep one random point per `voxel_size` voxel (4 mm by default, as the baseline).

    Adds `grid_coord` (voxel indices of kept points) and, with `return_inverse`, `inverse` (N_full,)
    int64 mapping every original point to its kept point (for full-resolution evaluation), plus
    `origin_segment` (the full-resolution labels) when the sample has `segment`.
    """

    def __init__(self, voxel_size: float = 0.004, return_inverse: bool = True, random_point: bool = True):
        self.voxel_size = float(voxel_size)
        self.return_inverse = return_inverse
        self.random_point = random_point

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        kept, inverse, grid = grid_sample_indices(data["coord"], self.voxel_size, rng if self.random_point else None)
        out = select(data, kept)
        out["grid_coord"] = grid
        if self.return_inverse:
            out["inverse"] = inverse
            if "segment" in data:
                out["origin_segment"] = data["segment"]
        return out


class Crop:
    """At most `max_points` points: the nearest ones to a random point (or the centroid).

    Cropping invalidates `inverse` (dropped voxels have no kept point), so it is removed; use it
    only for training.
    """

    def __init__(self, max_points: int = 60_000, mode: str = "random"):
        if mode not in ("random", "center"):
            raise ValueError(f"crop mode must be 'random' or 'center', got {mode!r}")
        self.max_points, self.mode = int(max_points), mode

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        coord = data["coord"]
        n = len(coord)
        if n <= self.max_points:
            return data
        centre = coord[rng.integers(n)] if self.mode == "random" else coord.mean(axis=0)
        d2 = np.einsum("ij,ij->i", coord - centre, coord - centre)
        idx = np.sort(np.argpartition(d2, self.max_points - 1)[: self.max_points])
        out = select(data, idx)
        for k in ("inverse", "origin_segment"):
            out.pop(k, None)
        return out


class RandomRotateZ:
    """Rotate about the vertical axis through the centroid by an angle drawn from `angle` (radians)."""

    def __init__(self, angle: tuple[float, float] = (-math.pi, math.pi)):
        self.angle = angle

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        a = rng.uniform(*self.angle)
        c, s = np.float32(math.cos(a)), np.float32(math.sin(a))
        out = dict(data)
        coord = data["coord"]
        cx, cy = coord[:, :2].mean(axis=0, dtype=np.float64).astype(np.float32)
        x, y = coord[:, 0] - cx, coord[:, 1] - cy
        new = np.empty_like(coord, dtype=np.float32)
        new[:, 0] = c * x - s * y + cx
        new[:, 1] = s * x + c * y + cy
        new[:, 2] = coord[:, 2]
        out["coord"] = new
        if "normal" in data:
            nx, ny = data["normal"][:, 0], data["normal"][:, 1]
            nrm = np.array(data["normal"], np.float32)
            nrm[:, 0], nrm[:, 1] = c * nx - s * ny, s * nx + c * ny
            out["normal"] = nrm
        return out


class RandomScale:
    """Isotropic scale drawn from `scale` (0.9-1.1 as the baseline)."""

    def __init__(self, scale: tuple[float, float] = (0.9, 1.1)):
        self.scale = scale

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        out = dict(data)
        out["coord"] = (data["coord"] * np.float32(rng.uniform(*self.scale))).astype(np.float32)
        return out


class RandomFlip:
    """Mirror x and y (each with probability p) about the centroid."""

    def __init__(self, p: float = 0.5):
        self.p = p

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        flips = rng.random(2) < self.p
        out = dict(data)
        centre = data["coord"].mean(axis=0)
        coord = data["coord"].astype(np.float32, copy=True)
        normal = data["normal"].astype(np.float32, copy=True) if "normal" in data else None
        for axis in np.flatnonzero(flips):
            coord[:, axis] = 2 * centre[axis] - coord[:, axis]
            if normal is not None:
                normal[:, axis] = -normal[:, axis]
        out["coord"] = coord
        if normal is not None:
            out["normal"] = normal
        return out


class RandomJitter:
    """Add clipped Gaussian noise (metres) to every coordinate."""

    def __init__(self, sigma: float = 0.002, clip: float = 0.005):
        self.sigma, self.clip = sigma, clip

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        out = dict(data)
        noise = rng.standard_normal(data["coord"].shape, dtype=np.float32) * np.float32(self.sigma)
        np.clip(noise, -self.clip, self.clip, out=noise)
        out["coord"] = (data["coord"] + noise).astype(np.float32, copy=False)
        return out


class ChromaticAugment:
    """Pointcept's chromatic auto-contrast, translation and jitter, on colours in 0-255."""

    def __init__(self, p_contrast: float = 0.2, p_translate: float = 0.95, translate_ratio: float = 0.05,
                 p_jitter: float = 0.95, jitter_std: float = 0.05):
        self.p_contrast, self.p_translate, self.translate_ratio = p_contrast, p_translate, translate_ratio
        self.p_jitter, self.jitter_std = p_jitter, jitter_std

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        out = dict(data)
        color = np.asarray(data["color"], np.float32)
        draws = rng.random(3)
        if draws[0] < self.p_contrast and len(color):
            lo, hi = color.min(axis=0, keepdims=True), color.max(axis=0, keepdims=True)
            contrasted = (color - lo) * (255.0 / np.maximum(hi - lo, 1e-6))
            blend = np.float32(rng.random())
            color = (1 - blend) * color + blend * contrasted
        if draws[1] < self.p_translate:
            shift = (rng.random((1, 3)) - 0.5) * 255.0 * 2 * self.translate_ratio
            color = color + shift.astype(np.float32)
        if draws[2] < self.p_jitter:
            color = color + rng.standard_normal(color.shape, dtype=np.float32) * np.float32(self.jitter_std * 255.0)
        out["color"] = np.clip(color, 0.0, 255.0).astype(np.float32)
        return out


class Compose:
    def __init__(self, transforms: Sequence):
        self.transforms = list(transforms)

    def __call__(self, data: dict, rng: np.random.Generator) -> dict:
        for t in self.transforms:
            data = t(data, rng)
        return data


def train_transforms(voxel_size: float = 0.004, max_points: int = 60_000) -> Compose:
    """Augment (rotate z, scale 0.9-1.1, flip, jitter, chromatic), grid-sample at 4 mm, crop to 60k."""
    return Compose([RandomRotateZ(), RandomScale(), RandomFlip(), RandomJitter(), ChromaticAugment(),
                    GridSample(voxel_size, return_inverse=False), Crop(max_points)])


def eval_transforms(voxel_size: float = 0.004) -> Compose:
    """Grid-sample at 4 mm keeping `inverse` for full-resolution evaluation."""
    return Compose([GridSample(voxel_size, return_inverse=True)])
