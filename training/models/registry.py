"""Registry of segmentation models: `build_model(cfg)` makes the one named by `model.name`."""

from __future__ import annotations

from collections.abc import Callable

from torch import nn

from toolkit.errors import ConfigError
from training.config import ModelConfig, TrainConfig

_MODELS: dict[str, Callable[[ModelConfig], nn.Module]] = {}


def register_model(name: str) -> Callable[[Callable[[ModelConfig], nn.Module]], Callable[[ModelConfig], nn.Module]]:
    """Decorator: `@register_model("my_net")` over a `factory(cfg: ModelConfig) -> nn.Module`."""

    def deco(factory: Callable[[ModelConfig], nn.Module]) -> Callable[[ModelConfig], nn.Module]:
        if name in _MODELS:
            raise ValueError(f"model {name!r} is registered twice")
        _MODELS[name] = factory
        return factory

    return deco


def model_names() -> list[str]:
    return sorted(_MODELS)


def build_model(cfg: ModelConfig | TrainConfig) -> nn.Module:
    """The model of `cfg.model` (or of a ModelConfig); `num_classes` must be set (>= 1)."""
    mcfg = cfg.model if isinstance(cfg, TrainConfig) else cfg
    if mcfg.name not in _MODELS:
        raise ConfigError(f"config: model.name = {mcfg.name!r} is unknown; known: {', '.join(model_names())}")
    if mcfg.num_classes < 1:
        raise ConfigError("config: model.num_classes must be >= 1 to build a model (training sets it from "
                          "data.label_map)")
    return _MODELS[mcfg.name](mcfg)


@register_model("point_transformer")
def _point_transformer(cfg: ModelConfig) -> nn.Module:
    from training.models.point_transformer import PointTransformerSeg

    return PointTransformerSeg(cfg)
