"""Versioned save/load of contract objects as .npz files (no pickle).

A saved file holds every array of the object tree under a path-like key ("objects.2.asset.faces")
and one `__meta__` entry: UTF-8 JSON (as a uint8 array) with the schema name, version, and the tree
with `{"__array__": key}` in place of arrays. Loading rebuilds the objects through their
constructors, so a loaded object is validated exactly like a new one. Files are byte-deterministic.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
import zipfile
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from toolkit.errors import FormatError
from toolkit.io import write_npz_atomic

T = TypeVar("T")
_META = "__meta__"


def to_state(obj: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(JSON-able tree, arrays by key) of a contract object."""
    arrays: dict[str, np.ndarray] = {}

    def enc(v: Any, key: str) -> Any:
        if isinstance(v, np.ndarray):
            arrays[key] = v
            return {"__array__": key}
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: enc(getattr(v, f.name), f"{key}.{f.name}" if key else f.name) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [enc(x, f"{key}.{i}") for i, x in enumerate(v)]
        if isinstance(v, np.generic):
            return v.item()
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        raise TypeError(f"cannot encode {type(v).__name__} at {key!r}")

    tree = enc(obj, "")
    return tree, arrays


def from_state(cls: type[T], tree: Any, arrays: dict[str, np.ndarray], where: str = "") -> T:
    """Inverse of `to_state` for type `cls`, driven by the dataclass type hints."""
    return _dec(cls, tree, arrays, where or cls.__name__)


def _dec(tp: Any, v: Any, arrays: dict[str, np.ndarray], where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):  # X | None
        if v is None:
            return None
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        return _dec(options[0], v, arrays, where)
    if tp is np.ndarray:
        if not (isinstance(v, dict) and "__array__" in v and v["__array__"] in arrays):
            raise FormatError(f"{where}: expected a stored array")
        return arrays[v["__array__"]]
    if dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            raise FormatError(f"{where}: expected a {tp.__name__} record")
        hints = typing.get_type_hints(tp)
        kwargs = {}
        for f in dataclasses.fields(tp):
            if f.name not in v:
                if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING:
                    continue  # a field added in a later version: older files take its default
                raise FormatError(f"{where}: missing field {f.name!r}")
            kwargs[f.name] = _dec(hints[f.name], v[f.name], arrays, f"{where}.{f.name}")
        return tp(**kwargs)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(v, list):
            raise FormatError(f"{where}: expected a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_dec(args[0], x, arrays, f"{where}[{i}]") for i, x in enumerate(v))
        return tuple(_dec(a, x, arrays, f"{where}[{i}]") for i, (a, x) in enumerate(zip(args, v, strict=True)))
    if tp in (int, float, str, bool):
        if tp is float and isinstance(v, int):
            return float(v)
        if not isinstance(v, tp):
            raise FormatError(f"{where}: expected {tp.__name__}, got {type(v).__name__}")
        return v
    return v


def save(obj: Any, path: str | Path) -> Path:
    """Write `obj` (a contract with SCHEMA/VERSION) atomically to `path` (.npz)."""
    tree, arrays = to_state(obj)
    meta = {"schema": type(obj).SCHEMA, "version": type(obj).VERSION, "tree": tree}
    payload = {_META: np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)}
    payload.update(arrays)
    return write_npz_atomic(path, payload, compress=True)


def load(cls: type[T], path: str | Path) -> T:
    """Read a file written by `save` as an instance of `cls`; FormatError names the file and problem."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            if _META not in npz.files:
                raise FormatError(f"{path}: not a tabletop-toolkit contract file (no {_META} entry)")
            meta = json.loads(npz[_META].tobytes().decode())
            arrays = {k: npz[k] for k in npz.files if k != _META}
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FormatError(f"{path}: cannot read contract file: {exc}") from exc
    schema, version = meta.get("schema"), meta.get("version")
    if schema != getattr(cls, "SCHEMA", None):
        raise FormatError(f"{path}: holds schema {schema!r}, expected {cls.SCHEMA!r}")  # type: ignore[attr-defined]
    if not isinstance(version, int) or version > cls.VERSION:  # type: ignore[attr-defined]
        raise FormatError(f"{path}: schema version {version} is newer than this toolkit reads ({cls.VERSION})")  # type: ignore[attr-defined]
    return from_state(cls, meta["tree"], arrays, where=str(path))
