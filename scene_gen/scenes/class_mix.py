"""Which objects a scene gets: a source by weight, a class by `scene.class_weights`, a mesh of it.

`scene.class_weights`:
    uniform    every allowed class alike
    toscene    TO-Scene's instance counts per class (`toolkit.taxonomy.toscene_instance_counts`:
               mug 6509 ... microphone 31), so the run's class mix follows the real dataset's
    a mapping  class -> weight (YAML `{mug: 3, bowl: 1}`); classes not named get weight 0

Distractors ("otherprop" meshes of a source, e.g. most YCB objects) weigh `scene.distractor_weight`
times the mean weight of that source's tabletop classes; 0 leaves them out.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from scene_gen.assets.class_match import DISTRACTOR_NAME
from scene_gen.assets.sources import AssetSource, describe_offer
from toolkit.errors import ConfigError
from toolkit.taxonomy import tabletop_class, toscene_instance_counts

CLASS_WEIGHT_PRESETS = ("uniform", "toscene")


def parse_class_weights(raw: Any, key: str) -> Any:
    """A YAML mapping {class: weight} becomes [[class, weight], ...] sorted by class (the field's stored
    form); preset names and lists pass unchanged. Unknown classes and bad weights are ConfigErrors."""
    if isinstance(raw, str):
        if raw not in CLASS_WEIGHT_PRESETS:
            raise ConfigError(f"config: {key} = {raw!r} is invalid: expected one of {', '.join(CLASS_WEIGHT_PRESETS)} "
                              "or a mapping class -> weight")
        return raw
    if isinstance(raw, Mapping):
        pairs = []
        for name, weight in raw.items():
            try:
                cls = tabletop_class(str(name)).name
            except KeyError:
                raise ConfigError(f"config: {key}: {name!r} is not a TO-Scene class") from None
            if not isinstance(weight, (int, float)) or isinstance(weight, bool) or not weight >= 0:
                raise ConfigError(f"config: {key}.{name} = {weight!r} is invalid: expected a number >= 0")
            pairs.append([cls, float(weight)])
        if not any(w > 0 for _, w in pairs):
            raise ConfigError(f"config: {key}: at least one class needs a weight > 0")
        return sorted(pairs)
    return raw


def class_weight_table(spec: str | tuple[tuple[str, float], ...]) -> dict[str, float]:
    """Weight of every tabletop class under a `scene.class_weights` value."""
    if spec == "uniform":
        return {name: 1.0 for name in toscene_instance_counts()}
    if spec == "toscene":
        return {name: float(n) for name, n in toscene_instance_counts().items()}
    table = dict.fromkeys(toscene_instance_counts(), 0.0)
    table.update({name: float(w) for name, w in spec})
    return table


@dataclass(frozen=True)
class SourceOffer:
    """One source's drawable classes with their weights (distractors included), and the source's weight."""

    source: AssetSource
    weight: float
    classes: tuple[str, ...]
    class_weights: np.ndarray  # (len(classes),) float64, > 0


def source_offers(sources: tuple[tuple[AssetSource, float], ...], allowed: tuple[str, ...],
                  weights: Mapping[str, float], distractor_weight: float) -> tuple[SourceOffer, ...]:
    """What each source can give under the allowed classes (empty = all) and the weights.

    ConfigError (one line listing what each source offers) when an allowed class is in no source,
    or when no source offers anything with a weight > 0.
    """
    offered = {c for s, _ in sources for c in s.classes()}
    missing = [c for c in allowed if c not in offered]
    if missing:
        raise ConfigError(f"config: scene.classes: {', '.join(missing)} not offered by the sources; "
                          f"they offer {describe_offer(sources)}")
    offers = []
    for source, w in sources:
        names = [c for c in source.classes() if (not allowed or c in allowed) and c != DISTRACTOR_NAME]
        ws = [weights.get(c, 0.0) for c in names]
        if DISTRACTOR_NAME in source.classes() and distractor_weight > 0 and (not allowed or DISTRACTOR_NAME in allowed):
            positive = [x for x in ws if x > 0]
            names.append(DISTRACTOR_NAME)
            ws.append(distractor_weight * (float(np.mean(positive)) if positive else 1.0))
        keep = [i for i, x in enumerate(ws) if x > 0]
        if keep:
            offers.append(SourceOffer(source, w, tuple(names[i] for i in keep), np.array([ws[i] for i in keep])))
    if not offers:
        raise ConfigError(f"config: scene.sources: no source offers a class with a weight > 0 under scene.classes and "
                          f"scene.class_weights; they offer {describe_offer(sources)}")
    return tuple(offers)


def draw_objects(rng: np.random.Generator, offers: tuple[SourceOffer, ...], count: int) -> list[tuple[SourceOffer, str]]:
    """`count` (source offer, class name) picks: a source by its weight, then a class by its weight."""
    source_p = np.array([o.weight for o in offers])
    source_p = source_p / source_p.sum()
    picks = []
    for _ in range(count):
        offer = offers[int(rng.choice(len(offers), p=source_p))] if len(offers) > 1 else offers[0]
        p = offer.class_weights / offer.class_weights.sum()
        picks.append((offer, offer.classes[int(rng.choice(len(offer.classes), p=p))]))
    return picks
