"""Which settings of two run records differ, for the "holds a run with other settings" refusal.

A run record (`run.json`) holds the run seed, the preset and the resolved config (nested mappings of
plain JSON values). `settings_diff(old, new)` lists the differing leaves by dotted key, in key order:

    seed: 3 -> 5
    config.sensor.width: 160 -> 212
    config.scene.sources: [{'source': 'procedural', 'weight': 1.0}] -> (absent)

`describe_diff` turns that list into the one-line refusal's middle part, at most `limit` keys named
(the rest counted), each value shortened to `width` characters.
"""

from __future__ import annotations

import json
from typing import Any

#: What identifies a run: a folder holding a run with other values of these is refused.
RUN_KEYS = ("seed", "preset", "config")

_ABSENT = object()


def _leaves(value: Any, prefix: str) -> dict[str, Any]:
    """Dotted key -> leaf value of nested mappings (lists and scalars are leaves)."""
    if isinstance(value, dict) and value:
        out: dict[str, Any] = {}
        for k in sorted(value, key=str):
            out.update(_leaves(value[k], f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: value}


def settings_diff(old: dict[str, Any], new: dict[str, Any], keys: tuple[str, ...] = RUN_KEYS,
                  defaults: dict[str, Any] | None = None) -> list[tuple[str, Any, Any]]:
    """(dotted key, old value, new value) for every leaf of `keys` that differs between two run records;
    a key present on one side only is shown as (absent) on the other. Empty when the runs agree.

    `defaults`: a record of the default settings. A setting the old record lacks (it was written before the
    setting existed) whose new value is its default is no difference: new settings default to what the
    generator did before them (e.g. `output.views` none, `grasps.enabled` false), so such a run resumes."""
    old, new = _as_json(old), _as_json(new)  # tuples read back from run.json are lists
    a = {k: v for key in keys for k, v in _leaves(old.get(key, _ABSENT), key).items()}
    b = {k: v for key in keys for k, v in _leaves(new.get(key, _ABSENT), key).items()}
    base = {k: v for key in keys for k, v in _leaves(_as_json(defaults).get(key, _ABSENT), key).items()} \
        if defaults is not None else {}
    out = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k, _ABSENT), b.get(k, _ABSENT)
        if va is _ABSENT and k in base and base[k] == vb and not any(k.startswith(o + ".") for o in a):
            continue
        if va != vb:
            out.append((k, va, vb))
    return out


def _as_json(record: dict[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps(record, sort_keys=True, default=str))


def _show(value: Any, width: int) -> str:
    text = "(absent)" if value is _ABSENT else repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def describe_diff(diff: list[tuple[str, Any, Any]], limit: int = 4, width: int = 40) -> str:
    """"seed: 3 -> 5, config.sensor.width: 160 -> 212 (and 2 more)" for the first `limit` differences."""
    shown = [f"{k}: {_show(a, width)} -> {_show(b, width)}" for k, a, b in diff[:limit]]
    more = f" (and {len(diff) - limit} more)" if len(diff) > limit else ""
    return ", ".join(shown) + more
