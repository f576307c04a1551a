"""PyTorch datasets, transforms, mixing and collation (the only part of loaders that imports torch)."""

from loaders.torch.collate import collate_points
from loaders.torch.dataset import ToSceneTorchDataset, load_sample, to_tensors
from loaders.torch.mixed import MixedDataset, MixSource, exact_counts
from loaders.torch.transforms import (
    ChromaticAugment,
    Compose,
    Crop,
    GridSample,
    RandomFlip,
    RandomJitter,
    RandomRotateZ,
    RandomScale,
    eval_transforms,
    grid_sample_indices,
    train_transforms,
)

__all__ = [
    "ChromaticAugment",
    "Compose",
    "Crop",
    "GridSample",
    "MixSource",
    "MixedDataset",
    "RandomFlip",
    "RandomJitter",
    "RandomRotateZ",
    "RandomScale",
    "ToSceneTorchDataset",
    "collate_points",
    "eval_transforms",
    "exact_counts",
    "grid_sample_indices",
    "load_sample",
    "to_tensors",
    "train_transforms",
]
