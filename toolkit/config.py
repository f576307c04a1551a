"""Typed configuration: frozen dataclasses loaded from YAML with dotted command-line overrides.

A config class is a frozen dataclass whose fields are plain values (bool, int, float, str,
tuples of those or of small config dataclasses, Literal choices) or nested config dataclasses.
Constraints live in the field metadata (`check(...)`), so the same validation runs whether a value
came from a default, a file or the command line; `parsed(fn)` metadata turns a shorthand (e.g. a
command-line string) into the field's YAML form before it is checked. Unknown keys are refused with a message that names the dotted key and the
keys that exist.

    cfg = load_config(GenerateConfig, path="my.yaml", overrides=["fusion.voxel_size=0.005"])
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar

import yaml

from toolkit.errors import ConfigError

C = TypeVar("C")
Predicate = Callable[[Any], bool]


def check(predicate: Predicate, expected: str) -> dict[str, Any]:
    """Field metadata: `field(default=..., metadata=check(lambda v: v > 0, "> 0"))`."""
    return {"check": (predicate, expected)}


def parsed(fn: Callable[[Any, str], Any], **more: Any) -> dict[str, Any]:
    """Field metadata: `fn(raw_value, dotted_key)` rewrites a raw value before type coercion (it may raise
    ConfigError); combine with other metadata as `parsed(fn, **check(...))`."""
    return {"parse": fn, **more}


def positive() -> dict[str, Any]:
    return check(lambda v: v > 0, "a number > 0")


def non_negative() -> dict[str, Any]:
    return check(lambda v: v >= 0, "a number >= 0")



class _YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 floats: `1e-4` is a float (YAML 1.1, PyYAML's default, reads a
    mantissa without a dot as a string, so `optim.lr=1e-4` failed as "expected float")."""


_YamlLoader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def yaml_load(text: str) -> Any:
    """`yaml.safe_load` with YAML 1.2 floats (`1e-4`); the one YAML reader of configs and overrides."""
    return yaml.load(text, Loader=_YamlLoader)  # noqa: S506 -- a SafeLoader subclass

def in_range(lo: float, hi: float) -> dict[str, Any]:
    return check(lambda v: lo <= v <= hi, f"a number in [{lo}, {hi}]")


def ordered_pair(lo: float, hi: float) -> dict[str, Any]:
    """A (min, max) pair with lo <= min <= max <= hi."""
    return check(lambda v: lo <= v[0] <= v[1] <= hi, f"a pair [min, max] with {lo} <= min <= max <= {hi}")


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return "a list of " + str(len(args)) + " values"
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, key: str) -> Any:
    """Convert a YAML value to the field type `tp`, or raise ConfigError naming `key`."""
    origin = typing.get_origin(tp)
    bad = ConfigError(f"config: {key} = {value!r} is invalid: expected {_type_name(tp)}")
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, key)
            except ConfigError:
                pass
        raise bad
    if origin is Literal:
        if value in typing.get_args(tp):
            return value
        raise bad
    if origin is tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
            raise bad
        items = list(value)
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{key}[{i}]") for i, v in enumerate(items))
        if len(items) != len(args):
            raise bad
        return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(items, args, strict=True)))
    if dataclasses.is_dataclass(tp):
        if isinstance(value, Mapping):
            return config_from_dict(tp, value, prefix=key + ".")
        raise bad
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise bad
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise bad
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            return float(value)
        raise bad
    if tp is str:
        if isinstance(value, str):
            return value
        raise bad
    raise TypeError(f"config field {key} has unsupported type {tp!r}")


def config_from_dict(cls: type[C], data: Mapping[str, Any] | None, prefix: str = "") -> C:
    """Build config dataclass `cls` from a nested mapping; missing keys keep their defaults."""
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"config: {prefix.rstrip('.') or '<root>'} must be a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f" (did you mean {prefix}{close[0]}?)" if close else ""
            raise ConfigError(
                f"config: unknown key {prefix}{key}{hint}; known keys here: {', '.join(sorted(fields))}"
            )
    kwargs: dict[str, Any] = {}
    for name, field in fields.items():
        tp = hints[name]
        key = prefix + name
        if dataclasses.is_dataclass(tp):
            kwargs[name] = config_from_dict(tp, data.get(name), prefix=key + ".")
            continue
        if name in data:
            raw = data[name]
            if "parse" in field.metadata:
                raw = field.metadata["parse"](raw, key)
            value = _coerce(raw, tp, key)
        else:
            value = _default(field)
        if "check" in field.metadata:
            predicate, expected = field.metadata["check"]
            if not predicate(value):
                raise ConfigError(f"config: {key} = {value!r} is invalid: expected {expected}")
        kwargs[name] = value
    obj = cls(**kwargs)
    validate = getattr(obj, "validate", None)
    if callable(validate):
        validate()
    return obj


def _default(field: dataclasses.Field[Any]) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise ConfigError(f"config: required key {field.name} is missing")


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """A plain nested dict (tuples become lists) that `config_from_dict` reads back to an equal config."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        return v

    return plain(cfg)


def parse_override(text: str) -> tuple[list[str], Any]:
    """`"fusion.voxel_size=0.005"` -> (["fusion", "voxel_size"], 0.005); the value is parsed as YAML."""
    if "=" not in text:
        raise ConfigError(f"config: override {text!r} must look like KEY=VALUE (e.g. fusion.voxel_size=0.005)")
    key, raw = text.split("=", 1)
    parts = key.strip().split(".")
    if not all(parts):
        raise ConfigError(f"config: override key {key!r} is not a dotted key")
    try:
        value = yaml_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ConfigError(f"config: value of {key} is not valid YAML: {raw!r}") from exc
    return parts, value


def merge_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """A copy of nested dict `data` with each dotted override applied in order."""
    merged = _deep_copy(data)
    for text in overrides:
        parts, value = parse_override(text)
        node = merged
        for i, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"config: {'.'.join(parts[: i + 1])} is a value, not a section")
            node = child
        node[parts[-1]] = value
    return merged


def deep_merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """Nested merge: values in `update` replace those in `base`; sections merge recursively."""
    out = _deep_copy(dict(base))
    for k, v in update.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = _deep_copy(v)
    return out


def _deep_copy(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _deep_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_deep_copy(x) for x in v]
    return v


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping; ConfigError names the file otherwise."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"config: cannot read {path}: {exc.strerror or exc}") from exc
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"config: {path} is not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config: {path} must hold a mapping at the top level, got {type(data).__name__}")
    return data


def load_config(
    cls: type[C],
    path: str | Path | None = None,
    overrides: Iterable[str] = (),
    base: Mapping[str, Any] | None = None,
) -> C:
    """Defaults <- `base` (e.g. a preset) <- YAML file at `path` <- dotted `overrides`, validated."""
    data: dict[str, Any] = _deep_copy(dict(base or {}))
    where = ""
    if path is not None:
        data = deep_merge(data, read_yaml_mapping(path))
        where = f" (from {path})"
    data = merge_overrides(data, overrides)
    try:
        return config_from_dict(cls, data)
    except ConfigError as exc:
        if where and path is not None:
            raise ConfigError(f"{exc}{where}") from None
        raise
