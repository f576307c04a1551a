"""Checkpoints: written atomically, read back with `torch.load(weights_only=True)`.

A checkpoint is a dict of tensors and plain Python values only:

    format       "tabletop.train_checkpoint", version 1
    model        model.state_dict() (DDP's `module.` prefix removed)
    optimizer    optimizer.state_dict()
    scheduler    scheduler.state_dict() (milestones as a plain dict)
    scaler       GradScaler state (empty dict without fp16 AMP)
    epoch        last finished epoch (1-based), step: optimiser steps so far
    rng          {"torch": ByteTensor, "cuda": [ByteTensor, ...]}
    config       config_to_dict(TrainConfig), with model.num_classes resolved
    class_names  list of the label map's class names, label_map: its name
    best_miou    best validation mIoU so far (NaN if none)
    world_size   processes of the run that wrote it

`load_model(path)` rebuilds the model for inference (the instance / evaluation code uses it).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

from toolkit.errors import ConfigError, FormatError
from toolkit.io import atomic_path
from training.config import TrainConfig, train_config_from_dict

FORMAT = "tabletop.train_checkpoint"
VERSION = 1


def save_checkpoint(path: str | os.PathLike[str], state: dict[str, Any]) -> Path:
    """Write `state` (plus format/version) to `path` atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        torch.save({"format": FORMAT, "version": VERSION, **state}, tmp)
    return path


def load_checkpoint(path: str | os.PathLike[str], map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The checkpoint dict, loaded with weights_only=True; FormatError naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"{path}: no such checkpoint file")
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:
        raise FormatError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise FormatError(f"{path}: not a tabletop training checkpoint (format {FORMAT!r} expected)")
    if state.get("version") != VERSION:
        raise FormatError(f"{path}: checkpoint version {state.get('version')!r}, this code reads {VERSION}")
    return state


def unwrap(model: nn.Module) -> nn.Module:
    """The module inside a DDP wrapper (or the model itself)."""
    return model.module if hasattr(model, "module") else model


def scheduler_state(scheduler: torch.optim.lr_scheduler.LRScheduler) -> dict[str, Any]:
    state = dict(scheduler.state_dict())
    if "milestones" in state:
        state["milestones"] = {int(k): int(v) for k, v in state["milestones"].items()}
    return state


def load_scheduler_state(scheduler: torch.optim.lr_scheduler.LRScheduler, state: dict[str, Any]) -> None:
    from collections import Counter

    state = dict(state)
    if "milestones" in state:
        state["milestones"] = Counter({int(k): int(v) for k, v in state["milestones"].items()})
    scheduler.load_state_dict(state)


def rng_state() -> dict[str, Any]:
    state: dict[str, Any] = {"torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def load_model(path: str | os.PathLike[str], device: str | torch.device = "cpu") -> tuple[nn.Module, TrainConfig]:
    """(model in eval mode on `device`, its TrainConfig) from a checkpoint written by training."""
    model, cfg, _ = load_model_and_inference(path, device)
    return model, cfg


#: Keys a checkpoint's `provenance.inference` record may hold (the settings `tabletop segment` applies to
#: it unless told otherwise): `clustering`, a mapping of ClusterConfig fields to values applied after the
#: voxel-size scaling (e.g. {"boundary_scale": 4.0}); `combine`, "geometric" to combine its instances with
#: the geometric baseline's (`training.inference.consensus`) or "none".
INFERENCE_KEYS = ("clustering", "combine")


def load_model_and_inference(path: str | os.PathLike[str], device: str | torch.device = "cpu"
                             ) -> tuple[nn.Module, TrainConfig, dict[str, Any]]:
    """`load_model`'s (model, TrainConfig) and the checkpoint's inference settings (`INFERENCE_KEYS`; {} when
    it records none). ConfigError naming the file and the key for an unknown key."""
    from training.models import build_model

    state = load_checkpoint(path, map_location=device)
    cfg = train_config_from_dict(state["config"])
    model = build_model(cfg.model)
    model.load_state_dict(state["model"])
    inference = dict((state.get("provenance") or {}).get("inference") or {})
    unknown = sorted(set(inference) - set(INFERENCE_KEYS))
    if unknown:
        raise ConfigError(f"{path}: provenance.inference has unknown key(s) {', '.join(unknown)}; "
                          f"expected {', '.join(INFERENCE_KEYS)}")
    return model.to(device).eval(), cfg, inference
