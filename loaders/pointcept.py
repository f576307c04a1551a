"""Pointcept-style scene folders (one folder per scene, one .npy per attribute).

    <scene>/coord.npy     float32 (N, 3) metres
    <scene>/color.npy     uint8 (N, 3) 0-255
    <scene>/segment.npy   int32 (N,) RAW TO-Scene semantic ids (not training indices: a label map
                          is applied at load time, so one converted dataset serves every map)
    <scene>/instance.npy  int32 (N,) instance ids (0 background)
    <scene>/normal.npy    (N, 3) if the source had normals
    <scene>/bbox.npy      (K, 7) the TO-Scene boxes, stored dtype kept
    <scene>/<key>.npy     any other extra per-point key of the source, stored dtype kept; a key that
                          is not a safe file name (`loaders.names`) or equals a file above is
                          written as `extra_<sanitised key>.npy` (`meta.json` "stems" maps it back)
    <scene>/meta.json     format, version, source name, original key order, dtypes, compression

Test-split scenes have no segment/instance/bbox. `coord` and `color` are written in their canonical
dtypes (float32, uint8) whenever the cast is exact, and otherwise keep their source dtype (e.g.
float64 coordinates with more than float32 precision); labels are always exact in int32 because the
reader validated them. `meta.json` is written last, so a folder with it is complete. Reads can be
memory-mapped (`mmap=True`), which the PyTorch datasets use.
"""

from __future__ import annotations

import io
import json
import os
import stat
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from loaders.names import NameAllocator, show
from loaders.toscene.reader import FormatWarning
from toolkit.errors import FormatError
from toolkit.io import write_bytes_atomic, write_json_atomic

SCHEMA = "tabletop.pointcept_scene"
VERSION = 1
#: TO-Scene key -> (Pointcept file stem, canonical dtype or None to keep the source dtype).
FILES = {
    "xyz": ("coord", np.float32),
    "color": ("color", np.uint8),
    "semantic_label": ("segment", np.int32),
    "instance_label": ("instance", np.int32),
    "bbox": ("bbox", None),
}
_STEMS = {stem: key for key, (stem, _) in FILES.items()}


def _npy_bytes(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
    return buf.getvalue()


def _canonical(arr: np.ndarray, dtype: Any) -> np.ndarray:
    if dtype is None or arr.dtype == dtype:
        return arr
    cast = arr.astype(dtype)
    if arr.dtype.kind == "f" and cast.dtype.kind == "f":
        exact = np.array_equal(cast.astype(arr.dtype), arr, equal_nan=True)
    else:
        exact = np.array_equal(cast.astype(arr.dtype), arr)
    return cast if exact else arr


def is_scene_folder(path: str | os.PathLike[str]) -> bool:
    return (Path(path) / "coord.npy").is_file()


def write_scene_folder(folder: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], *, name: str = "",
                       compressed: bool = False) -> Path:
    """Write one scene (TO-Scene key names, any dtypes) as a Pointcept folder; meta.json last."""
    folder = Path(folder)
    stems = file_stems(arrays)
    renamed = {k: v for k, v in stems.items() if k not in FILES and k != v}
    for key, stem in renamed.items():
        warnings.warn(f"{show(folder)}: extra key {show(key)!r} is not a safe, unique file name; written as {stem}.npy",
                      FormatWarning, stacklevel=2)
    folder.mkdir(parents=True, exist_ok=True)
    files = {}
    for key, arr in arrays.items():
        stem, dtype = stems[key], FILES.get(key, (key, None))[1]
        out = _canonical(np.asarray(arr), dtype)
        write_bytes_atomic(folder / f"{stem}.npy", _npy_bytes(out))
        files[stem] = out.dtype.str
    meta = {
        "format": SCHEMA,
        "version": VERSION,
        "name": name or folder.name,
        "keys": list(arrays),
        "dtypes": {k: np.asarray(v).dtype.str for k, v in arrays.items()},
        "files": files,
        "compressed": bool(compressed),
        "num_points": int(np.asarray(arrays["xyz"]).shape[0]),
        "segment": "raw TO-Scene semantic ids",
    }
    if renamed:
        meta["stems"] = renamed
    write_json_atomic(folder / "meta.json", meta)
    return folder


def file_stems(arrays: Mapping[str, Any]) -> dict[str, str]:
    """The .npy file stem of every key: the canonical ones for TO-Scene keys, the key itself for a safe
    extra key, `extra_<sanitised key>` (unique) for an extra key that is unsafe or taken."""
    namer = NameAllocator()
    for stem in ("meta", *_STEMS):
        namer.reserve(None, stem, ".npy")
    stems = {key: FILES[key][0] for key in arrays if key in FILES}
    pending = [k for k in arrays if k not in FILES and not namer.reserve(None, k, ".npy")]
    for key in arrays:
        if key not in FILES:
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
    for stem, arr in out.items():
        if stem != "bbox" and n is not None and arr.shape[:1] != (n,):
            raise FormatError(f"{folder / (stem + '.npy')}: {arr.shape[0] if arr.ndim else 'scalar'} rows but coord has {n}")
    return out, meta


def scene_arrays_from_folder(folder: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], bool]:
    """(TO-Scene arrays in their original dtypes and key order, compressed) of a Pointcept folder.

    Without meta.json (a foreign Pointcept folder), arrays are cast to the TO-Scene canonical dtypes,
    and boxes are computed from the labels.
    """
    folder = Path(folder)
    stored, meta = read_scene_folder(folder)
    if meta is None:
        out = {"xyz": stored["coord"].astype(np.float32)}
        out["color"] = stored["color"].astype(np.uint8) if "color" in stored else np.zeros((len(out["xyz"]), 3), np.uint8)
        if "segment" in stored:
            from loaders.toscene.writer import bboxes_from_labels

            sem = stored["segment"].astype(np.int32)
            inst = stored.get("instance", np.zeros(len(sem), np.int32)).astype(np.int32)
            out["semantic_label"], out["instance_label"] = sem, inst
            try:
                out["bbox"] = stored["bbox"].astype(np.float32) if "bbox" in stored else bboxes_from_labels(out["xyz"], sem, inst)
            except Exception as exc:
                raise FormatError(f"{folder}: cannot derive boxes from the labels ({exc})") from None
        return out, False
    out = {}
    try:
        renamed = meta.get("stems", {})
        for key in meta["keys"]:
            stem = renamed[key] if key in renamed else FILES.get(key, (key, None))[0]
            if stem not in stored:
                raise FormatError(f"{folder}: {stem}.npy (key {key!r} in meta.json) is missing")
            out[key] = np.ascontiguousarray(stored[stem].astype(np.dtype(meta["dtypes"][key])))
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        raise FormatError(f"{show(folder / 'meta.json')}: bad metadata ({exc})") from None
    return out, bool(meta.get("compressed", False))
