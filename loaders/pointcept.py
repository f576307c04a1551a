"""Pointcept-style scene folders (one folder per scene, one .npy per attribute), as Pointcept reads them.

Pointcept's `DefaultDataset.get_data` lists a scene folder, `np.load`s every `<asset>.npy` whose stem is
in `VALID_ASSETS` (coord, color, normal, strength, segment, instance, pose), casts coord/color/normal to
float32 and segment/instance to int32, and fills a missing segment/instance with -1. The files here
are written in exactly those dtypes, so the casts change nothing:

    <scene>/coord.npy     float32 (N, 3) metres
    <scene>/color.npy     float32 (N, 3) 0-255 (Pointcept's NormalizeColor expects 0-255)
    <scene>/normal.npy    float32 (N, 3), if the source had normals
    <scene>/segment.npy   int32 (N,): training indices 0..C-1 of the label map, -1 = ignore
                          (default map toscene52: the 52 tabletop classes; every NYU40 id and 0 -> -1);
                          with `label_map="raw"` the raw TO-Scene ids 0..93 as they are (0 = unannotated)
    <scene>/instance.npy  int32 (N,): TO-Scene instance ids, -1 for none (TO-Scene's background 0)
    <scene>/bbox.npy      (K, 7) the TO-Scene boxes, stored dtype kept (Pointcept does not read it)
    <scene>/<key>.npy     any other extra per-point key of the source, stored dtype kept; a key that
                          is not a safe file name (`loaders.names`) or takes a name above (or one of
                          Pointcept's assets) is written as `extra_<sanitised key>.npy`
    <scene>/toscene_<key>.npy  the exact source array, written only where the file above cannot give
                          it back (raw ids under a label map, float64 coordinates finer than float32,
                          non-integral colours, instance -1 vs 0); Pointcept ignores these
    <scene>/meta.json     what is in the folder: schema and version, source name, the label map (name,
                          class names, ignore index, raw id -> index), one entry per file written
                          (dtype, shape, what it holds), and the source keys, dtypes and compression

Test-split scenes have no segment/instance/bbox (Pointcept then uses -1). Coordinates beyond float32's
range are refused (FormatError naming the folder). `meta.json` is written last, so a folder with it is
complete. Version 1 folders (raw ids in segment.npy, stored dtypes kept) still read. Reads can be
memory-mapped (`mmap=True`), which the PyTorch datasets use.
"""

from __future__ import annotations

import io
import json
import os
import stat
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from loaders.names import NameAllocator, show
from loaders.toscene.reader import FormatWarning
from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import ConfigError, FormatError
from toolkit.io import write_bytes_atomic, write_json_atomic

SCHEMA = "tabletop.pointcept_scene"
VERSION = 2
#: The assets Pointcept's DefaultDataset loads from a scene folder (`DefaultDataset.VALID_ASSETS`).
POINTCEPT_ASSETS = ("coord", "color", "normal", "strength", "segment", "instance", "pose")
#: The label map used when none is named (the TO-Scene benchmark's 52 tabletop classes).
DEFAULT_LABEL_MAP = "toscene52"
#: Label-map names `convert --to pointcept --label-map` offers ("raw" keeps the TO-Scene ids).
LABEL_MAP_CHOICES = ("toscene52", "toscene53", "toscene72", "toscene73", "raw")
SIDE_PREFIX = "toscene_"
#: TO-Scene key -> (Pointcept file stem, dtype written); bbox keeps its stored dtype.
FILES = {
    "xyz": ("coord", np.float32),
    "color": ("color", np.float32),
    "normal": ("normal", np.float32),
    "semantic_label": ("segment", np.int32),
    "instance_label": ("instance", np.int32),
    "bbox": ("bbox", None),
}
#: Version 1 folders: the stems and canonical dtypes they used.
_V1_FILES = {"xyz": "coord", "color": "color", "semantic_label": "segment", "instance_label": "instance",
             "bbox": "bbox"}
_STEMS = {stem: key for key, (stem, _) in FILES.items()}


@dataclass(frozen=True, eq=False)
class FolderLabels:
    """The label map a folder's segment.npy uses.

    Attributes:
        name: "raw" or the map's name (toscene52, a remap file's name, ...).
        class_names: one name per index (empty for "raw").
        ignore_index: the value of ignored points (-1; unused for "raw").
        table: (256,) int64 raw id -> index or ignore_index; None for "raw".
    """

    name: str
    class_names: tuple[str, ...] = ()
    ignore_index: int = IGNORE_LABEL
    table: np.ndarray | None = None

    @property
    def is_raw(self) -> bool:
        return self.table is None

    @property
    def num_classes(self) -> int | None:
        return None if self.is_raw else len(self.class_names)

    def encode(self, raw: np.ndarray) -> np.ndarray:
        """Raw ids (validated, 0..93) -> int32 segment values."""
        raw = np.asarray(raw).astype(np.int64)
        return (raw if self.table is None else self.table[raw]).astype(np.int32)

    def decode(self, segment: np.ndarray) -> np.ndarray:
        """Segment values -> int64 raw ids: the smallest raw id of each index, 0 for ignore (raw: as is)."""
        seg = np.asarray(segment).astype(np.int64)
        if self.table is None:
            return seg
        n = len(self.class_names)
        first = np.zeros(n + 1, np.int64)
        for raw in range(len(self.table) - 1, -1, -1):
            if 0 <= self.table[raw] < n:
                first[self.table[raw]] = raw
        return first[np.where((seg >= 0) & (seg < n), seg, n)]

    def to_json(self) -> dict[str, Any]:
        if self.table is None:
            return {"name": "raw", "meaning": "segment.npy holds raw TO-Scene semantic ids (0 = unannotated)"}
        return {
            "name": self.name,
            "num_classes": len(self.class_names),
            "class_names": list(self.class_names),
            "ignore_index": int(self.ignore_index),
            "raw_to_index": {str(r): int(i) for r, i in enumerate(self.table[:94]) if i != self.ignore_index},
        }

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> FolderLabels:
        if doc.get("name") == "raw":
            return cls("raw")
        ignore = int(doc["ignore_index"])
        table = np.full(256, ignore, np.int64)
        for r, i in dict(doc["raw_to_index"]).items():
            table[int(r)] = int(i)
        return cls(str(doc["name"]), tuple(str(c) for c in doc["class_names"]), ignore, table)


def folder_labels(spec: str | os.PathLike[str] | FolderLabels | None = None) -> FolderLabels:
    """The FolderLabels of a label-map spec: "raw", a built-in name (default toscene52) or a remap file."""
    if isinstance(spec, FolderLabels):
        return spec
    spec = DEFAULT_LABEL_MAP if spec is None else spec
    if str(spec) == "raw":
        return FolderLabels("raw")
    from loaders.label_maps import get_label_map

    try:
        lm = get_label_map(spec, ignore_index=IGNORE_LABEL)
    except ConfigError as exc:
        raise ConfigError(f"--label-map: {exc} (or 'raw' to keep the TO-Scene ids)") from None
    return FolderLabels(lm.name, tuple(lm.class_names), lm.ignore_index, np.asarray(lm.table, np.int64))


def _npy_bytes(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
    return buf.getvalue()


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bitwise-equal values and dtype (NaN equal to NaN)."""
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))


def _forward(key: str, arr: np.ndarray, labels: FolderLabels, where: Path) -> np.ndarray:
    """The Pointcept array of a TO-Scene key (see the module docstring)."""
    if key == "semantic_label":
        return labels.encode(arr)
    if key == "instance_label":
        a = arr.astype(np.int64)
        return np.where(a > 0, a, -1).astype(np.int32)
    with np.errstate(over="ignore"):
        out = arr.astype(FILES[key][1]) if FILES[key][1] is not None else arr
    if out.dtype.kind == "f" and not np.all(np.isfinite(out)) and np.all(np.isfinite(arr)):
        raise FormatError(f"{show(where)}: {key!r} holds values beyond float32's range, which Pointcept's "
                          f"float32 {FILES[key][0]}.npy cannot hold")
    return out


def _inverse(key: str, stored: np.ndarray, dtype: np.dtype, labels: FolderLabels | None) -> np.ndarray:
    """The TO-Scene array (in `dtype`) that a Pointcept array gives back without a side file."""
    if key == "semantic_label" and labels is not None:
        return labels.decode(stored).astype(dtype)
    if key == "instance_label" and labels is not None:
        a = np.asarray(stored).astype(np.int64)
        return np.where(a < 0, 0, a).astype(dtype)
    return np.asarray(stored).astype(dtype)


def is_scene_folder(path: str | os.PathLike[str]) -> bool:
    return (Path(path) / "coord.npy").is_file()


def _role(key: str, labels: FolderLabels) -> str:
    if key == "semantic_label":
        return ("raw TO-Scene semantic ids" if labels.is_raw
                else f"training indices 0..{labels.num_classes - 1} of label map {labels.name}, "
                     f"{labels.ignore_index} = ignore")
    if key == "instance_label":
        return "TO-Scene instance ids, -1 = none"
    return {"xyz": "coordinates, metres", "color": "RGB 0-255", "normal": "normals",
            "bbox": "TO-Scene boxes cx, cy, cz, dx, dy, dz, class_id"}.get(key, f"extra key {key!r}")


def write_scene_folder(folder: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], *, name: str = "",
                       compressed: bool = False,
                       label_map: str | os.PathLike[str] | FolderLabels | None = None) -> Path:
    """Write one scene (TO-Scene key names, any dtypes, validated) as a Pointcept folder; meta.json last.

    `label_map`: "raw", a built-in map name or a remap file (default `DEFAULT_LABEL_MAP`); see the
    module docstring for every file. Reading the folder back (`scene_arrays_from_folder`) gives every
    source array bitwise.
    """
    folder = Path(folder)
    labels = folder_labels(label_map)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    stems = file_stems(arrays)
    renamed = {k: v for k, v in stems.items() if _mapped_key(k, arrays) is None and k != v}
    for key, stem in renamed.items():
        warnings.warn(f"{show(folder)}: extra key {show(key)!r} is not a safe, unique file name; written as {stem}.npy",
                      FormatWarning, stacklevel=2)
    outputs: dict[str, tuple[np.ndarray, str]] = {}
    for key, arr in arrays.items():
        stem = stems[key]
        if _mapped_key(key, arrays) is None or key == "bbox":
            outputs[stem] = (arr, _role(key, labels))
            continue
        out = _forward(key, arr, labels, folder)
        outputs[stem] = (out, _role(key, labels))
        if not _same(_inverse(key, out, arr.dtype, labels), arr):
            outputs[SIDE_PREFIX + key] = (arr, f"the exact source {key!r} (not recoverable from {stem}.npy)")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "meta.json").unlink(missing_ok=True)  # the folder is incomplete until meta.json is back
    for stem in (*POINTCEPT_ASSETS, *(SIDE_PREFIX + k for k in FILES)):  # a rewrite leaves no stale asset
        if stem not in outputs:
            (folder / f"{stem}.npy").unlink(missing_ok=True)
    files = {}
    for stem, (arr, role) in outputs.items():
        write_bytes_atomic(folder / f"{stem}.npy", _npy_bytes(arr))
        files[stem] = {"dtype": arr.dtype.str, "shape": list(arr.shape), "holds": role}
    meta = {
        "format": SCHEMA,
        "version": VERSION,
        "name": name or folder.name,
        "num_points": int(arrays["xyz"].shape[0]),
        "label_map": labels.to_json(),
        "files": files,
        "keys": list(arrays),
        "dtypes": {k: v.dtype.str for k, v in arrays.items()},
        "stems": {k: stems[k] for k in arrays},
        "compressed": bool(compressed),
    }
    write_json_atomic(folder / "meta.json", meta)
    return folder


def _mapped_key(key: str, arrays: Mapping[str, Any]) -> str | None:
    """The Pointcept stem of a TO-Scene key with a fixed file (normal only as (N, 3)); None for extras."""
    if key not in FILES:
        return None
    if key == "normal" and ("xyz" not in arrays or np.shape(arrays[key]) != np.shape(arrays["xyz"])):
        return None
    return FILES[key][0]


def file_stems(arrays: Mapping[str, Any]) -> dict[str, str]:
    """The .npy file stem of every key: the fixed ones for TO-Scene keys and (N, 3) normals, the key itself
    for a safe free extra key, `extra_<sanitised key>` (unique) for an extra key that is unsafe or takes a
    fixed stem, a Pointcept asset name, meta or a `toscene_` side-file name."""
    namer = NameAllocator()
    for stem in ("meta", *_STEMS, *POINTCEPT_ASSETS):
        namer.reserve(None, stem, ".npy")
    fixed = {key: _mapped_key(key, arrays) for key in arrays}
    stems = {key: stem for key, stem in fixed.items() if stem is not None}
    pending = [k for k in arrays if fixed[k] is None
               and (k.startswith(SIDE_PREFIX) or not namer.reserve(None, k, ".npy"))]
    for key in arrays:
        if fixed[key] is None:
            stems[key] = key if key not in pending else namer.allocate(None, f"extra_{key}", ".npy")
    return {k: stems[k] for k in arrays}


def read_meta(folder: Path) -> dict[str, Any] | None:
    p = folder / "meta.json"
    if not p.is_file():
        return None
    try:
        meta = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(f"{p}: unreadable meta.json ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != SCHEMA:
        raise FormatError(f"{p}: not a {SCHEMA} meta.json")
    if int(meta.get("version", 0)) > VERSION:
        raise FormatError(f"{p}: version {meta.get('version')} is newer than this reader's {VERSION}")
    return meta


def load_npy(path: Path, mmap: bool = False) -> np.ndarray:
    """One .npy file, never with pickle; FormatError naming the file otherwise."""
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise FormatError(f"{show(path)}: not a regular file (a FIFO or device is never opened)")
        return np.load(path, mmap_mode="r" if mmap else None, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise FormatError(f"{path}: unreadable .npy ({exc})") from None


def read_scene_folder(folder: str | os.PathLike[str], mmap: bool = False,
                      keys: tuple[str, ...] | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any] | None]:
    """(arrays by Pointcept stem, as stored; meta or None) of a scene folder.

    `keys` limits which stems are loaded (e.g. ("coord", "color", "segment")).
    """
    folder = Path(folder)
    if not is_scene_folder(folder):
        raise FormatError(f"{folder}: not a Pointcept scene folder (no coord.npy)")
    meta = read_meta(folder)
    stems = [p.stem for p in sorted(folder.glob("*.npy")) if ".tmp-" not in p.name]
    out = {}
    for stem in stems:
        if keys is None or stem in keys:
            out[stem] = load_npy(folder / f"{stem}.npy", mmap=mmap)
    n = out["coord"].shape[0] if "coord" in out else None
    per_point = {"coord", "color", "normal", "segment", "instance", *(SIDE_PREFIX + k for k in FILES if k != "bbox")}
    for stem, arr in out.items():
        if stem in per_point and n is not None and arr.shape[:1] != (n,):
            raise FormatError(f"{folder / (stem + '.npy')}: {arr.shape[0] if arr.ndim else 'scalar'} rows but coord has {n}")
    return out, meta


def _labels_of(meta: Mapping[str, Any] | None) -> FolderLabels | None:
    """The label map of a version-2 folder's meta; None for version 1 and foreign folders (raw ids)."""
    if meta is None or int(meta.get("version", 1)) < 2:
        return None
    return FolderLabels.from_json(meta["label_map"])


def toscene_labels(stored: Mapping[str, np.ndarray], meta: Mapping[str, Any] | None,
                   folder: str | os.PathLike[str] = "") -> tuple[np.ndarray | None, np.ndarray | None]:
    """(raw TO-Scene semantic ids, TO-Scene instance ids with 0 = background), int64, of a folder read
    by `read_scene_folder` (None, None without segment.npy); every folder version and foreign folders
    (whose segment.npy is taken as raw ids)."""
    if "segment" not in stored:
        return None, None
    n = len(stored["segment"])
    try:
        labels = _labels_of(meta)
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(f"{show(Path(folder) / 'meta.json')}: bad label_map ({exc})") from None
    if labels is None:
        sem = np.asarray(stored["segment"]).astype(np.int64)
        inst = np.asarray(stored["instance"]).astype(np.int64) if "instance" in stored else np.zeros(n, np.int64)
        return sem, inst
    written = dict(meta.get("files", {})) if meta else {}
    side_sem, side_inst = SIDE_PREFIX + "semantic_label", SIDE_PREFIX + "instance_label"
    stored = {k: v for k, v in stored.items() if not k.startswith(SIDE_PREFIX) or k in written}
    sem = (np.asarray(stored[side_sem]) if side_sem in stored
           else _inverse("semantic_label", stored["segment"], np.dtype(np.int64), labels)).astype(np.int64)
    if side_inst in stored:
        inst = np.asarray(stored[side_inst]).astype(np.int64)
    elif "instance" in stored:
        inst = _inverse("instance_label", stored["instance"], np.dtype(np.int64), labels)
    else:
        inst = np.zeros(n, np.int64)
    return sem, inst


def scene_arrays_from_folder(folder: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], bool]:
    """(TO-Scene arrays in their original dtypes and key order, compressed) of a Pointcept folder.

    Without meta.json (a foreign Pointcept folder), arrays are cast to the TO-Scene canonical dtypes
    (segment.npy taken as raw ids, instance -1 as 0), and boxes are computed from the labels.
    """
    folder = Path(folder)
    stored, meta = read_scene_folder(folder)
    if meta is None:
        out = {"xyz": stored["coord"].astype(np.float32)}
        out["color"] = (np.rint(stored["color"]).astype(np.uint8) if "color" in stored
                        else np.zeros((len(out["xyz"]), 3), np.uint8))
        if "segment" in stored:
            from loaders.toscene.writer import bboxes_from_labels

            sem = stored["segment"].astype(np.int32)
            inst = stored.get("instance", np.zeros(len(sem), np.int32)).astype(np.int32)
            inst = np.where(inst < 0, 0, inst).astype(np.int32)
            out["semantic_label"], out["instance_label"] = sem, inst
            try:
                out["bbox"] = stored["bbox"].astype(np.float32) if "bbox" in stored else bboxes_from_labels(out["xyz"], sem, inst)
            except Exception as exc:
                raise FormatError(f"{folder}: cannot derive boxes from the labels ({exc})") from None
        return out, False
    out = {}
    try:
        v2 = int(meta.get("version", 1)) >= 2
        labels = _labels_of(meta) if v2 else None
        stems = dict(meta.get("stems", {}))
        for key in meta["keys"]:
            dtype = np.dtype(meta["dtypes"][key])
            if v2:
                stem = stems[key]
                side = SIDE_PREFIX + key
                if side in stored and side in meta.get("files", {}):
                    out[key] = np.ascontiguousarray(stored[side].astype(dtype))
                    continue
            else:
                stem = stems[key] if key in stems else _V1_FILES.get(key, key)
            if stem not in stored:
                raise FormatError(f"{folder}: {stem}.npy (key {key!r} in meta.json) is missing")
            out[key] = np.ascontiguousarray(_inverse(key, stored[stem], dtype, labels))
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        raise FormatError(f"{show(folder / 'meta.json')}: bad metadata ({exc})") from None
    return out, bool(meta.get("compressed", False))
