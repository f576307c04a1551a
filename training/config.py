"""The configuration of `tabletop train`: frozen dataclasses loaded with `toolkit.config`.

Precedence (later wins): field defaults <- `--config FILE` (YAML) <- `KEY=VALUE` overrides, e.g.

    tabletop train --config training/configs/default.yaml train.epochs=2 model.mnfs=false

Every key is checked: an unknown key or an invalid value is a ConfigError naming the dotted key.
Lengths are metres, `train.batch_size` is the GLOBAL batch (split evenly over DDP processes).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from toolkit.config import (
    check,
    config_from_dict,
    config_to_dict,
    in_range,
    load_config,
    non_negative,
    positive,
)
from toolkit.errors import ConfigError


def _all(pred, expected: str) -> dict[str, Any]:
    return check(lambda v: all(pred(x) for x in v), expected)


@dataclass(frozen=True)
class DataConfig:
    """Where scenes come from and how they are sampled.

    A source (an entry of `train` / `val`) is one of: a dataset root in the TO-Scene layout (its
    `TO-<variant>/<split>` files, through the split list when there is one), a split list `.txt`, a
    folder of `.npz` scenes or Pointcept scene folders, or one scene file/folder. Several train
    sources are mixed with `loaders.torch.MixedDataset` at `train_ratios` (default: equal shares),
    each optionally with its own label map (`train_label_maps`); every map must give the same
    number of classes.
    """

    train: tuple[str, ...] = ()
    val: tuple[str, ...] = ()
    variant: str = "vanilla"
    train_split: str = "train"
    val_split: str = "val"
    # built-in map (toscene52/53/72/73, `+background` for one background class) or a remap .yaml/.csv
    label_map: str = "toscene52"
    train_ratios: tuple[float, ...] = field(default=(), metadata=_all(lambda r: r >= 0, "ratios >= 0"))
    train_label_maps: tuple[str, ...] = ()
    # items per epoch of a mixed train set (0: the sum of the source sizes)
    epoch_length: int = field(default=0, metadata=non_negative())
    # repeat the train files this many times per epoch (single source)
    loop: int = field(default=1, metadata=in_range(1, 10_000))
    voxel_size: float = field(default=0.004, metadata=in_range(1e-4, 1.0))
    max_points: int = field(default=60_000, metadata=in_range(16, 10_000_000))
    # rotate / scale / flip / jitter / chromatic augmentation on train samples
    augment: bool = True
    num_workers: int = field(default=2, metadata=in_range(0, 64))
    # validate on at most this many val scenes (0: all)
    val_max_scenes: int = field(default=0, metadata=non_negative())
    # train crops: "random" (nearest max_points to a random point) or "object" (training.sampling.ObjectCrop:
    # centred on a random point of a random object with probability crop_object_share)
    crop: Literal["random", "object"] = "random"
    crop_object_share: float = field(default=0.9, metadata=in_range(0.0, 1.0))

    def validate(self) -> None:
        if self.train_ratios and len(self.train_ratios) != len(self.train):
            raise ConfigError(f"config: data.train_ratios has {len(self.train_ratios)} values for "
                              f"{len(self.train)} train sources")
        if self.train_label_maps and len(self.train_label_maps) != len(self.train):
            raise ConfigError(f"config: data.train_label_maps has {len(self.train_label_maps)} values for "
                              f"{len(self.train)} train sources")


@dataclass(frozen=True)
class ModelConfig:
    """Point Transformer (v1) with MNFS; one entry per stage in `widths`, `enc_depths`, ...

    Stage s > 0 starts with a grid-pooling transition-down at `grid_sizes[s-1]` (metres) from stage
    s-1. `neighbours[s]` is the k of the vector attention of stage s. MNFS runs at the first
    transition-down (see training/models/mnfs.py); `mnfs_radii` are its ball radii (metres),
    `mnfs_neighbours` the points per ball.
    """

    name: str = "point_transformer"
    # output classes; 0: taken from data.label_map when training
    num_classes: int = field(default=0, metadata=non_negative())
    # input features per point: xyz (metres) + rgb (0-1)
    in_channels: Literal[6] = 6
    widths: tuple[int, ...] = field(default=(32, 64, 128, 256, 512), metadata=_all(lambda w: w >= 1, "widths >= 1"))
    enc_depths: tuple[int, ...] = field(default=(1, 2, 3, 5, 2), metadata=_all(lambda d: d >= 0, "depths >= 0"))
    dec_depths: tuple[int, ...] = field(default=(1, 1, 1, 1, 1), metadata=_all(lambda d: d >= 0, "depths >= 0"))
    neighbours: tuple[int, ...] = field(default=(8, 16, 16, 16, 16), metadata=_all(lambda k: k >= 1, "k >= 1"))
    grid_sizes: tuple[float, ...] = field(default=(0.008, 0.016, 0.032, 0.064),
                                          metadata=_all(lambda g: g > 0, "sizes > 0"))
    share_planes: int = field(default=8, metadata=positive())
    norm: Literal["batch", "layer", "group"] = "batch"
    mnfs: bool = True
    mnfs_radii: tuple[float, ...] = field(default=(0.02, 0.04, 0.08), metadata=_all(lambda r: r > 0, "radii > 0"))
    mnfs_neighbours: tuple[int, ...] = field(default=(16, 16, 16), metadata=_all(lambda k: k >= 1, "k >= 1"))
    mnfs_channels: int = field(default=32, metadata=positive())
    # MNFS groups each radius r on the stage-0 points pooled to voxels of r / this (points per radius)
    mnfs_points_per_radius: float = field(default=4.0, metadata=in_range(1.0, 64.0))
    knn_backend: Literal["auto", "cpu", "torch"] = "auto"

    def validate(self) -> None:
        s = len(self.widths)
        for name in ("enc_depths", "dec_depths", "neighbours"):
            if len(getattr(self, name)) != s:
                raise ConfigError(f"config: model.{name} needs {s} values (one per stage of model.widths), "
                                  f"got {len(getattr(self, name))}")
        if len(self.grid_sizes) != s - 1:
            raise ConfigError(f"config: model.grid_sizes needs {s - 1} values (one per transition-down), "
                              f"got {len(self.grid_sizes)}")
        if s < 2 and self.mnfs:
            raise ConfigError("config: model.mnfs needs at least 2 stages in model.widths")
        for w in self.widths:
            if w % self.share_planes:
                raise ConfigError(f"config: model.share_planes = {self.share_planes} must divide every width "
                                  f"(model.widths = {list(self.widths)})")
        if len(self.mnfs_radii) != len(self.mnfs_neighbours) or not self.mnfs_radii:
            raise ConfigError("config: model.mnfs_radii and model.mnfs_neighbours need the same (non-zero) length")


@dataclass(frozen=True)
class LossConfig:
    """Weights of the loss parts: semantic CE (ignore -1) + offset L1 + offset direction."""

    seg_weight: float = field(default=1.0, metadata=non_negative())
    offset_weight: float = field(default=1.0, metadata=non_negative())
    direction_weight: float = field(default=1.0, metadata=non_negative())
    label_smoothing: float = field(default=0.0, metadata=in_range(0.0, 0.5))
    # per-class CE weights from the train set's label counts (training.sampling.class_weights):
    # "none" or "inverse_freq" (w_c ~ share_c ** -class_weight_power, point-weighted mean 1)
    class_weighting: Literal["none", "inverse_freq"] = "none"
    class_weight_power: float = field(default=0.5, metadata=in_range(0.0, 2.0))


@dataclass(frozen=True)
class OptimConfig:
    """SGD with momentum (the paper's) or AdamW, and a MultiStepLR schedule (milestones in epochs)."""

    name: Literal["sgd", "adamw"] = "sgd"
    lr: float = field(default=0.1, metadata=positive())
    momentum: float = field(default=0.9, metadata=in_range(0.0, 0.999))
    weight_decay: float = field(default=1e-4, metadata=non_negative())
    nesterov: bool = False
    # explicit milestones (epochs); empty: every `lr_step_every` epochs
    milestones: tuple[int, ...] = field(default=(), metadata=_all(lambda m: m >= 1, "milestones >= 1"))
    lr_step_every: int = field(default=10, metadata=positive())
    gamma: float = field(default=0.5, metadata=in_range(1e-6, 1.0))
    # clip the global gradient norm to this (0: no clipping)
    grad_clip: float = field(default=10.0, metadata=non_negative())

    def milestone_epochs(self, epochs: int) -> list[int]:
        if self.milestones:
            return sorted(self.milestones)
        return list(range(self.lr_step_every, max(epochs, 1), self.lr_step_every))


@dataclass(frozen=True)
class RunConfig:
    """The loop: epochs, global batch, seed, device, precision, validation and checkpoints."""

    epochs: int = field(default=100, metadata=in_range(1, 100_000))
    # GLOBAL batch size (samples per optimiser step over all DDP processes)
    batch_size: int = field(default=8, metadata=in_range(1, 4096))
    seed: int = 0
    device: str = "auto"
    # mixed precision on CUDA only (ignored on CPU)
    amp: bool = True
    amp_dtype: Literal["float16", "bfloat16"] = "bfloat16"
    # parameter / feature precision; float64 (slow) is for numerical checks such as DDP equivalence
    precision: Literal["float32", "float64"] = "float32"
    # optimiser steps per epoch at most (0: the whole epoch)
    max_steps_per_epoch: int = field(default=0, metadata=non_negative())
    val_every: int = field(default=1, metadata=non_negative())
    # also keep checkpoints/epoch_NNNN.pt every this many epochs (0: only last.pt and best.pt)
    save_every: int = field(default=0, metadata=non_negative())
    log_every: int = field(default=20, metadata=non_negative())
    # torch CPU threads per process (0: torch's default)
    threads: int = field(default=0, metadata=non_negative())
    out_dir: str = "runs/train"
    # start from the weights of this checkpoint (a path or a shipped model's name, e.g. objects) with a fresh
    # optimiser, schedule and epoch count: fine-tuning. Its model settings and class count must be this run's.
    # Ignored by --resume, which continues this run's own last.pt.
    init_from: str = ""


@dataclass(frozen=True)
class TrainConfig:
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    train: RunConfig = field(default_factory=RunConfig)


def load_train_config(path: str | Path | None = None, overrides: tuple[str, ...] | list[str] = ()) -> TrainConfig:
    """Defaults <- YAML `path` <- dotted `overrides`, validated (ConfigError names the key)."""
    return load_config(TrainConfig, path=path, overrides=list(overrides))


def train_config_from_dict(data: dict[str, Any]) -> TrainConfig:
    """The config stored in a checkpoint (`config_to_dict` output) back as a TrainConfig."""
    return config_from_dict(TrainConfig, data)


def with_num_classes(cfg: TrainConfig, num_classes: int) -> TrainConfig:
    """`cfg` with `model.num_classes` set (ConfigError if it was set to another value)."""
    if cfg.model.num_classes not in (0, num_classes):
        raise ConfigError(f"config: model.num_classes = {cfg.model.num_classes} but the label map "
                          f"{cfg.data.label_map!r} has {num_classes} classes")
    return dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, num_classes=num_classes))


__all__ = [
    "DataConfig",
    "LossConfig",
    "ModelConfig",
    "OptimConfig",
    "RunConfig",
    "TrainConfig",
    "config_to_dict",
    "load_train_config",
    "train_config_from_dict",
    "with_num_classes",
]
