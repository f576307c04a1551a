"""Label maps for loading: raw TO-Scene ids -> training indices (or ignore).

Built-in maps come from `toolkit.taxonomy`:

    toscene52  tabletop ids 41-93 (no 91) -> 0..51
    toscene53  the same plus a dead index 52 ("umbrella", never produced)
    toscene72  the 20 ScanNet classes [1,2,3,4,5,6,7,8,9,10,11,12,14,16,24,28,33,34,36,39] -> 0..19,
               tabletop ids -> 20..71
    toscene73  toscene72 plus a dead index 72

Background (NYU40) handling: in toscene52/53 every NYU40 id (1-40, table 7, floor 2, chair 5, ...)
and 0 (unannotated) become the ignore index, as the dataset's own loaders do (they write 255). In
toscene72/73 the 20 ScanNet classes are real classes and the other NYU40 ids (13, 15, 17-23, 25-27,
29-32, 35, 37, 38, 40) and 0 become ignore. `builtin_map(name, background="class")` instead maps every
annotated background id that the map leaves unmapped to one extra index named "background" (0 stays
ignore). `ignore_index` is -1 by default (the project convention); pass 255 for the dataset's own.

User remaps (`load_remap(path)`, YAML or CSV) map raw ids or class names to target indices or
"ignore":

    # remap.yaml
    name: coarse                 # optional
    num_classes: 3               # optional, default: largest target + 1
    class_names: [cup, bottle, other]   # optional, one per index
    default: ignore              # target of every raw id not listed: ignore (default) or an index
    map: {mug: 0, 57: 0, bottle: 1, vase: 2, table: ignore}

    # remap.csv (header required; `#` lines are comments)
    source,target
    mug,0
    42,1

Names match loosely (case, spaces, `_`, `-`); a name that is both a tabletop and an NYU40 class
(lamp, bag, mirror) must be written `tabletop:lamp` or `nyu40:lamp`. Every problem raises a
ConfigError naming the file and the entry.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import ConfigError
from toolkit.taxonomy import NYU40_NAMES, class_name, label_map, normalise_name, tabletop_classes

BUILTIN_MAPS = ("toscene52", "toscene53", "toscene72", "toscene73")
#: Raw ids a TO-Scene file may hold: 0, NYU40 1-40, tabletop 41-93 without 91.
RAW_ID_LIMIT = 256


@dataclass(frozen=True, eq=False)
class LoaderLabelMap:
    """Raw id -> training index, through a lookup table over raw ids 0..255.

    Attributes:
        name: the map's name.
        num_classes: size of the network output.
        class_names: one name per index.
        table: (256,) int64; table[raw] = index or `ignore_index`.
        ignore_index: the value of ignored points.
    """

    name: str
    num_classes: int
    class_names: tuple[str, ...]
    table: np.ndarray
    ignore_index: int = IGNORE_LABEL

    def __post_init__(self) -> None:
        t = np.asarray(self.table, np.int64).copy()
        assert t.shape == (RAW_ID_LIMIT,) and len(self.class_names) == self.num_classes
        t.setflags(write=False)
        object.__setattr__(self, "table", t)

    def encode(self, raw: np.ndarray) -> np.ndarray:
        """Raw ids (any integer dtype) -> int64 indices; ids outside 0..255 -> ignore."""
        raw = np.asarray(raw).astype(np.int64, copy=False)
        ok = (raw >= 0) & (raw < RAW_ID_LIMIT)
        return np.where(ok, self.table[np.where(ok, raw, 0)], self.ignore_index)

    def decode(self, index: np.ndarray) -> np.ndarray:
        """Indices -> the smallest raw id mapped to each (int64); ignore / dead indices -> 0."""
        first = np.zeros(self.num_classes + 1, np.int64)
        for raw in range(RAW_ID_LIMIT - 1, -1, -1):
            i = self.table[raw]
            if 0 <= i < self.num_classes:
                first[i] = raw
        index = np.asarray(index).astype(np.int64, copy=False)
        safe = np.where((index >= 0) & (index < self.num_classes), index, self.num_classes)
        return first[safe]

    def with_ignore_index(self, ignore_index: int) -> LoaderLabelMap:
        table = np.where(self.table == self.ignore_index, ignore_index, self.table)
        return LoaderLabelMap(self.name, self.num_classes, self.class_names, table, ignore_index)

    def ignored_ids(self) -> list[int]:
        """Valid raw ids (0..93, not 91) that this map ignores."""
        return [r for r in range(94) if r != 91 and self.table[r] == self.ignore_index]

    def describe(self) -> dict[int, str]:
        """raw id -> "index name" or "ignore", for every valid raw id."""
        out = {}
        for r in range(94):
            if r == 91:
                continue
            i = int(self.table[r])
            out[r] = "ignore" if i == self.ignore_index else f"{i} {self.class_names[i]}"
        return out


def builtin_map(name: str, ignore_index: int = IGNORE_LABEL, background: str = "ignore") -> LoaderLabelMap:
    """One of toscene52/53/72/73; `background="class"` adds one index for unmapped NYU40 ids."""
    try:
        base = label_map(name)
    except KeyError:
        raise ConfigError(f"unknown label map {name!r}; known: {', '.join(BUILTIN_MAPS)} or a .yaml/.csv file") from None
    if background not in ("ignore", "class"):
        raise ConfigError(f"label map background must be 'ignore' or 'class', got {background!r}")
    table = np.where(base.lookup == IGNORE_LABEL, ignore_index, base.lookup)
    names = tuple(base.class_names)
    n = base.num_classes
    if background == "class":
        bg = [r for r in range(1, 41) if table[r] == ignore_index]
        table[bg] = n
        names, n = names + ("background",), n + 1
    return LoaderLabelMap(name if background == "ignore" else f"{name}+background", n, names, table, ignore_index)


def _name_index() -> dict[str, list[int]]:
    index: dict[str, list[int]] = {}
    for c in tabletop_classes():
        index.setdefault(c.name, []).append(c.id)
    for i, n in NYU40_NAMES.items():
        index.setdefault(normalise_name(n), []).append(i)
    index.setdefault("unannotated", []).append(0)
    # The dataset's own misspellings.
    index.setdefault("showercurtrain", []).append(28)
    return index


def resolve_source(source: Any, where: str) -> int:
    """A raw id from an int or a (loose) class name; ConfigError naming `where` otherwise."""
    if isinstance(source, bool):
        raise ConfigError(f"{where}: {source!r} is not a raw id or a class name")
    if isinstance(source, (int, np.integer)) or (isinstance(source, str) and source.strip().lstrip("-").isdigit()):
        raw = int(source)
        if not (0 <= raw <= 93) or raw == 91:
            raise ConfigError(f"{where}: raw id {raw} is outside the taxonomy (0, NYU40 1-40, tabletop 41-93 without 91)")
        return raw
    if not isinstance(source, str):
        raise ConfigError(f"{where}: {source!r} is not a raw id or a class name")
    text = source.strip()
    prefix, _, rest = text.partition(":")
    names = _name_index()
    if rest and prefix.lower() in ("tabletop", "nyu40"):
        key = normalise_name(rest)
        pool = [i for i in names.get(key, []) if (i >= 41) == (prefix.lower() == "tabletop")]
    else:
        key = normalise_name(text)
        pool = names.get(key, [])
    if not pool:
        raise ConfigError(f"{where}: unknown class name {source!r} (tabletop or NYU40 names, or a raw id)")
    if len(pool) > 1:
        options = " or ".join(f"{'tabletop' if i >= 41 else 'nyu40'}:{key} ({i})" for i in pool)
        raise ConfigError(f"{where}: class name {source!r} is ambiguous; write {options}")
    return pool[0]


def _target(value: Any, where: str) -> int | None:
    if isinstance(value, str) and value.strip().lower() in ("ignore", "-1"):
        return None
    if value is None:
        return None
    if isinstance(value, bool):
        raise ConfigError(f"{where}: target {value!r} must be an index >= 0 or 'ignore'")
    try:
        t = int(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: target {value!r} must be an index >= 0 or 'ignore'") from None
    if t != value and not isinstance(value, str):
        raise ConfigError(f"{where}: target {value!r} must be an integer index")
    if t == -1:
        return None
    if t < 0:
        raise ConfigError(f"{where}: target {value!r} must be an index >= 0 or 'ignore'")
    return t


def remap_from_entries(
    entries: list[tuple[Any, Any, str]],
    *,
    origin: str,
    name: str | None = None,
    num_classes: int | None = None,
    class_names: list[str] | None = None,
    default: Any = "ignore",
    ignore_index: int = IGNORE_LABEL,
) -> LoaderLabelMap:
    """A map from (source, target, where) entries; every problem is a ConfigError naming `origin`."""
    targets: dict[int, int | None] = {}
    seen_at: dict[int, str] = {}
    for source, target, where in entries:
        raw = resolve_source(source, f"{origin}: {where}")
        t = _target(target, f"{origin}: {where}")
        if raw in targets and targets[raw] != t:
            raise ConfigError(
                f"{origin}: {where}: raw id {raw} ({class_name(raw)}) is mapped twice with different targets "
                f"(also at {seen_at[raw]})"
            )
        targets[raw], seen_at[raw] = t, where
    d = _target(default, f"{origin}: 'default'")
    used = [t for t in [*targets.values(), d] if t is not None]
    if not used:
        raise ConfigError(f"{origin}: maps every id to ignore (no target index)")
    n = max(used) + 1
    if num_classes is not None:
        if not isinstance(num_classes, int) or isinstance(num_classes, bool) or num_classes < n:
            raise ConfigError(f"{origin}: 'num_classes' {num_classes!r} must be an integer >= {n} (the largest target + 1)")
        n = num_classes
    if class_names is not None:
        if not isinstance(class_names, list) or len(class_names) != n or not all(isinstance(c, str) for c in class_names):
            raise ConfigError(f"{origin}: 'class_names' must be a list of {n} strings (one per index)")
        names = tuple(class_names)
    else:
        by_index: dict[int, list[str]] = {}
        for raw, t in sorted(targets.items()):
            if t is not None:
                by_index.setdefault(t, []).append(class_name(raw))
        names = tuple("+".join(by_index.get(i, [])) or ("other" if i == d else f"class{i}") for i in range(n))
    table = np.full(RAW_ID_LIMIT, ignore_index, np.int64)
    for r in range(94):
        if r != 91:
            table[r] = ignore_index if d is None else d
    for raw, t in targets.items():
        table[raw] = ignore_index if t is None else t
    return LoaderLabelMap(name or Path(origin).stem, n, names, table, ignore_index)


def load_remap(path: str | os.PathLike[str], ignore_index: int = IGNORE_LABEL) -> LoaderLabelMap:
    """A user remap from a .yaml/.yml or .csv file (format in the module docstring)."""
    path = Path(path)
    origin = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{origin}: cannot read label remap ({exc})") from None
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{origin}: not valid YAML ({str(exc).splitlines()[0]})") from None
        if not isinstance(doc, Mapping) or not isinstance(doc.get("map"), Mapping):
            raise ConfigError(f"{origin}: expected a mapping with a 'map' entry (source -> target)")
        unknown = sorted(set(doc) - {"name", "num_classes", "class_names", "default", "map"})
        if unknown:
            raise ConfigError(f"{origin}: unknown key(s) {unknown}; known: name, num_classes, class_names, default, map")
        entries = [(s, t, f"map entry {s!r}") for s, t in doc["map"].items()]
        return remap_from_entries(
            entries, origin=origin, name=doc.get("name"), num_classes=doc.get("num_classes"),
            class_names=doc.get("class_names"), default=doc.get("default", "ignore"), ignore_index=ignore_index,
        )
    if path.suffix.lower() == ".csv":
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        rows = list(csv.reader(lines))
        if not rows or [c.strip().lower() for c in rows[0]] != ["source", "target"]:
            raise ConfigError(f"{origin}: the first row must be the header 'source,target'")
        entries = []
        for number, row in enumerate(rows[1:], 2):
            if len(row) != 2:
                raise ConfigError(f"{origin}: row {number} has {len(row)} fields, expected 2 (source,target)")
            entries.append((row[0].strip(), row[1].strip(), f"row {number}"))
        return remap_from_entries(entries, origin=origin, ignore_index=ignore_index)
    raise ConfigError(f"{origin}: label remap files must end in .yaml, .yml or .csv")


def get_label_map(spec: str | os.PathLike[str] | LoaderLabelMap, ignore_index: int = IGNORE_LABEL) -> LoaderLabelMap:
    """A built-in name, a remap file path, or an existing map (re-targeted to `ignore_index`)."""
    if isinstance(spec, LoaderLabelMap):
        return spec if spec.ignore_index == ignore_index else spec.with_ignore_index(ignore_index)
    text = str(spec)
    if text in BUILTIN_MAPS or text.removesuffix("+background") in BUILTIN_MAPS:
        bg = "class" if text.endswith("+background") else "ignore"
        return builtin_map(text.removesuffix("+background"), ignore_index=ignore_index, background=bg)
    if Path(text).suffix.lower() in (".yaml", ".yml", ".csv"):
        return load_remap(text, ignore_index=ignore_index)
    raise ConfigError(f"unknown label map {text!r}; known: {', '.join(BUILTIN_MAPS)} or a .yaml/.csv remap file")
