"""The TO-Scene taxonomy: 52 tabletop classes, NYU40 background ids, and the dataset's label maps.

Raw ids are what TO-Scene files store in `semantic_label`: 41-93 (without 91, the dropped
"umbrella") for tabletop classes, NYU40 ids 1-40 for everything else, 0 for unannotated.
Training indices are produced only by a `LabelMap`.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources
from types import MappingProxyType

import numpy as np

from toolkit.conventions import IGNORE_LABEL

#: NYU40 class names by id (ScanNet's background / furniture classes).
NYU40_NAMES: Mapping[int, str] = MappingProxyType(
    {
        1: "wall", 2: "floor", 3: "cabinet", 4: "bed", 5: "chair", 6: "sofa", 7: "table", 8: "door",
        9: "window", 10: "bookshelf", 11: "picture", 12: "counter", 13: "blinds", 14: "desk",
        15: "shelves", 16: "curtain", 17: "dresser", 18: "pillow", 19: "mirror", 20: "floor mat",
        21: "clothes", 22: "ceiling", 23: "books", 24: "refrigerator", 25: "television", 26: "paper",
        27: "towel", 28: "shower curtain", 29: "box", 30: "whiteboard", 31: "person",
        32: "night stand", 33: "toilet", 34: "sink", 35: "lamp", 36: "bathtub", 37: "bag",
        38: "otherstructure", 39: "otherfurniture", 40: "otherprop",
    }
)
WALL_ID = 1
FLOOR_ID = 2
CHAIR_ID = 5
TABLE_ID = 7
DESK_ID = 14
#: NYU40 "otherprop": the label of distractor objects that match no tabletop class.
OTHERPROP_ID = 40
#: The id of the tabletop class that TO-Scene dropped before release (no file contains it).
DROPPED_UMBRELLA_ID = 91
#: The 20 ScanNet classes that TO_ScanNet trains on, in training-index order 0..19.
SCANNET_TRAIN_IDS: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 14, 16, 24, 28, 33, 34, 36, 39)


@dataclass(frozen=True)
class TabletopClass:
    """One of the 52 TO-Scene tabletop classes.

    Attributes:
        id: raw semantic id (41-93, not 91).
        name: canonical name (underscores, lower case, e.g. "remote_control").
        train_index: training index in the Vanilla/Crowd 52-class map (0-51).
        mean_size: the dataset's mean axis-aligned box size (dx, dy, dz) in metres.
    """

    id: int
    name: str
    train_index: int
    mean_size: tuple[float, float, float]


def normalise_name(name: str) -> str:
    """Loose class-name key: lower case, runs of spaces/underscores/dashes become one underscore."""
    return re.sub(r"[\s_\-]+", "_", name.strip().lower())


@cache
def tabletop_classes() -> tuple[TabletopClass, ...]:
    """The 52 tabletop classes in ascending id order (read from the packaged CSV)."""
    text = resources.files("toolkit").joinpath("data/toscene_classes.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    classes = tuple(
        TabletopClass(
            id=int(r["semantic_id"]),
            name=normalise_name(r["name"]),
            train_index=int(r["train_index_vanilla_crowd"]),
            mean_size=(float(r["mean_dx_m"]), float(r["mean_dy_m"]), float(r["mean_dz_m"])),
        )
        for r in rows
    )
    assert len(classes) == 52, f"expected 52 tabletop classes in toscene_classes.csv, found {len(classes)}"
    assert [c.train_index for c in classes] == list(range(52)), "train indices must be 0..51 in id order"
    assert DROPPED_UMBRELLA_ID not in {c.id for c in classes}
    return classes


@cache
def toscene_instance_counts() -> Mapping[str, int]:
    """Object instances per tabletop class in TO-Scene (all variants), from the packaged
    `data/toscene_class_counts.csv`: the dataset's class mix, e.g. mug 6509, microphone 31."""
    text = resources.files("toolkit").joinpath("data/toscene_class_counts.csv").read_text()
    counts = {normalise_name(r["name"]): int(r["instances"]) for r in csv.DictReader(text.splitlines())}
    assert set(counts) == {c.name for c in tabletop_classes()}, "toscene_class_counts.csv must list the 52 classes"
    return MappingProxyType(counts)


@cache
def _by_name() -> Mapping[str, TabletopClass]:
    return MappingProxyType({c.name: c for c in tabletop_classes()})


@cache
def _by_id() -> Mapping[int, TabletopClass]:
    return MappingProxyType({c.id: c for c in tabletop_classes()})


def tabletop_class(key: str | int) -> TabletopClass:
    """Look a tabletop class up by raw id or (loosely matched) name; KeyError names the known ones."""
    if isinstance(key, (int, np.integer)):
        try:
            return _by_id()[int(key)]
        except KeyError:
            raise KeyError(f"{key} is not a TO-Scene tabletop id (41-93 without 91)") from None
    try:
        return _by_name()[normalise_name(key)]
    except KeyError:
        raise KeyError(f"unknown tabletop class {key!r}; known: {', '.join(sorted(_by_name()))}") from None


def tabletop_ids() -> tuple[int, ...]:
    return tuple(c.id for c in tabletop_classes())


def is_tabletop_id(raw_id: int) -> bool:
    return int(raw_id) in _by_id()


def class_name(raw_id: int) -> str:
    """Name of any raw id: tabletop, NYU40, or "unannotated" for 0."""
    raw_id = int(raw_id)
    if raw_id in _by_id():
        return _by_id()[raw_id].name
    if raw_id in NYU40_NAMES:
        return NYU40_NAMES[raw_id]
    if raw_id == 0:
        return "unannotated"
    if raw_id == DROPPED_UMBRELLA_ID:
        return "umbrella"
    raise KeyError(f"{raw_id} is not a TO-Scene raw semantic id")


@dataclass(frozen=True)
class LabelMap:
    """Maps raw semantic ids to training indices 0..num_classes-1; anything unmapped -> IGNORE_LABEL.

    Attributes:
        name: "toscene52", "toscene53", "toscene72" or "toscene73".
        num_classes: size of the network's output (53/73 include one dead class, see docs).
        raw_ids: raw id of each training index (-1 for a dead index that no file contains).
        class_names: name of each training index.
    """

    name: str
    num_classes: int
    raw_ids: tuple[int, ...]
    class_names: tuple[str, ...]

    def __post_init__(self) -> None:
        assert len(self.raw_ids) == self.num_classes == len(self.class_names)

    @property
    def lookup(self) -> np.ndarray:
        """int64 array of size 256: lookup[raw_id] = training index or IGNORE_LABEL."""
        table = np.full(256, IGNORE_LABEL, dtype=np.int64)
        for index, raw in enumerate(self.raw_ids):
            if raw >= 0:
                table[raw] = index
        return table

    def encode(self, raw: np.ndarray) -> np.ndarray:
        """Raw ids (any integer dtype, shape (N,)) -> int64 training indices; unknown -> IGNORE_LABEL."""
        raw = np.asarray(raw).astype(np.int64, copy=False)
        out = np.full(raw.shape, IGNORE_LABEL, dtype=np.int64)
        ok = (raw >= 0) & (raw < 256)
        out[ok] = self.lookup[raw[ok]]
        return out

    def decode(self, index: np.ndarray) -> np.ndarray:
        """Training indices -> raw ids (int64); IGNORE_LABEL and dead indices -> 0 (unannotated)."""
        index = np.asarray(index).astype(np.int64, copy=False)
        raw = np.array([max(r, 0) for r in self.raw_ids] + [0], dtype=np.int64)
        safe = np.where((index >= 0) & (index < self.num_classes), index, self.num_classes)
        return raw[safe]


@cache
def label_map(name: str) -> LabelMap:
    """One of the dataset's label maps.

    toscene52: Vanilla/Crowd, tabletop ids -> 0..51, all else ignored.
    toscene53: the same plus a dead index 52 (the dropped umbrella), as the baseline configs use.
    toscene72: TO_ScanNet, 20 ScanNet classes -> 0..19, tabletop ids -> 20..71.
    toscene73: toscene72 plus a dead index 72.
    """
    tabletop = tabletop_classes()
    tab_ids = tuple(c.id for c in tabletop)
    tab_names = tuple(c.name for c in tabletop)
    scannet_names = tuple(NYU40_NAMES[i] for i in SCANNET_TRAIN_IDS)
    maps = {
        "toscene52": (tab_ids, tab_names),
        "toscene53": (tab_ids + (-1,), tab_names + ("umbrella",)),
        "toscene72": (SCANNET_TRAIN_IDS + tab_ids, scannet_names + tab_names),
        "toscene73": (SCANNET_TRAIN_IDS + tab_ids + (-1,), scannet_names + tab_names + ("umbrella",)),
    }
    if name not in maps:
        raise KeyError(f"unknown label map {name!r}; known: {', '.join(maps)}")
    raw_ids, names = maps[name]
    return LabelMap(name=name, num_classes=len(raw_ids), raw_ids=raw_ids, class_names=names)
