"""Per-process memos keyed by mesh content, for the per-mesh work that every scene repeats.

The same pool, YCB and library meshes recur in scene after scene; what is derived from a mesh alone
(its convex hull, its mass properties, its BVH, its resting poses) is computed once per process.
Keys are the mesh bytes' hash plus the arguments, never object identity, so a mesh rebuilt with the
same content hits, and a different one never does. Cached arrays are made read-only: callers share them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np

T = TypeVar("T")


def mesh_key(vertices: np.ndarray, faces: np.ndarray) -> tuple[int, tuple[int, ...], tuple[int, ...], str, str]:
    """A hashable key of a mesh's content (shapes, dtypes and bytes)."""
    v, f = np.ascontiguousarray(vertices), np.ascontiguousarray(faces)
    return hash(v.tobytes() + b"|" + f.tobytes()), v.shape, f.shape, v.dtype.str, f.dtype.str


class ContentMemo:
    """A bounded least-recently-used memo: `get(key, compute)` returns the stored value or computes it."""

    def __init__(self, size: int = 512) -> None:
        self.size = int(size)
        self._store: OrderedDict[Hashable, object] = OrderedDict()

    def get(self, key: Hashable, compute: Callable[[], T]) -> T:
        if key in self._store:
            self._store.move_to_end(key)
            return self._store[key]  # type: ignore[return-value]
        value = compute()
        self._store[key] = value
        if len(self._store) > self.size:
            self._store.popitem(last=False)
        return value

    def clear(self) -> None:
        self._store.clear()

    def __len__(self) -> int:
        return len(self._store)


def read_only(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)
