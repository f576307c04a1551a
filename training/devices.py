"""Torch device selection shared by training and inference."""

from __future__ import annotations

import torch

from toolkit.errors import ConfigError


def resolve_device(spec: str, what: str = "--device", local_rank: int = 0) -> torch.device:
    """"auto" (CUDA if available, this process's local rank), "cpu", "cuda" or "cuda:N".

    what: how the setting is named in errors ("train.device", "--device").
    """
    if spec == "auto":
        return torch.device(f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu")
    try:
        dev = torch.device(spec)
    except RuntimeError:
        raise ConfigError(f"config: {what} = {spec!r} is not a device (auto, cpu, cuda, cuda:N)") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"config: {what} = {spec!r} but CUDA is not available")
    if dev.type == "cuda" and dev.index is None:
        dev = torch.device(f"cuda:{local_rank}")
    return dev
