"""Shipped checkpoints: `tabletop segment --model NAME` with NAME one of `shipped_models()`.

Each model is `training/models_zoo/NAME.pt` (a training checkpoint slimmed to the model weights,
config and label map by `slim_checkpoint`) with its card `NAME.md` beside it (data, config, seed,
generator commit, measured scores, limits). They are package data (pyproject.toml), so an
installed toolkit finds them without any download.
"""

from __future__ import annotations

import os
from pathlib import Path

from toolkit.errors import ConfigError

ZOO = Path(__file__).resolve().parent


def shipped_models() -> list[str]:
    """Names of the checkpoints shipped in this folder (sorted)."""
    return sorted(p.stem for p in ZOO.glob("*.pt"))


def resolve_model(spec: str | os.PathLike[str]) -> Path:
    """A checkpoint path from `--model`: an existing file, or the name of a shipped model.

    ConfigError naming the spec and the shipped names when it is neither.
    """
    path = Path(spec)
    if path.is_file():
        return path
    text = str(spec)
    if os.sep not in text and "/" not in text and not text.endswith(".pt"):
        shipped = ZOO / f"{text}.pt"
        if shipped.is_file():
            return shipped
    names = ", ".join(shipped_models()) or "none"
    raise ConfigError(f"--model {text!r}: no such checkpoint file and no shipped model of that name "
                      f"(shipped: {names})")


def label_map_spec(spec: str) -> str:
    """A checkpoint's `data.label_map` made loadable from any working folder.

    Built-in names stay; a relative remap path that does not exist from here is taken relative to
    the folder holding the `training` package (so `training/configs/objects_map.yaml`, recorded by a
    run started in the repository root, resolves in a clone or an installed toolkit alike).
    """
    path = Path(spec)
    if path.suffix.lower() in (".yaml", ".yml", ".csv") and not path.is_absolute() and not path.exists():
        candidate = ZOO.parents[1] / path
        if candidate.exists():
            return str(candidate)
    return spec


def slim_checkpoint(src: str | os.PathLike[str], dst: str | os.PathLike[str], extra: dict | None = None) -> Path:
    """Write `src` (a training checkpoint) as an inference-only checkpoint `dst`: weights, config, label map,
    class names, epoch and best val mIoU (no optimiser, scheduler or rng state), plus `extra` metadata."""
    from training.checkpoint import load_checkpoint, save_checkpoint

    state = load_checkpoint(Path(src), map_location="cpu")
    keep = {k: state[k] for k in ("model", "config", "label_map", "class_names", "epoch", "step", "best_miou")
            if k in state}
    keep["model"] = {k: v.float() if v.is_floating_point() else v for k, v in keep["model"].items()}
    keep["provenance"] = dict(extra or {})
    save_checkpoint(Path(dst), keep)
    return Path(dst)
