"""Shared checks for contract fields: dtype coercion, shape patterns, finiteness, rigid poses."""

from __future__ import annotations

from typing import Any

import numpy as np

from toolkit.errors import ContractError

Shape = tuple[int | None, ...]


def as_array(owner: str, name: str, value: Any, dtype: np.dtype | type, shape: Shape, finite: bool = True) -> np.ndarray:
    """`value` as a read-only C-contiguous array of `dtype` whose shape matches `shape`.

    `shape` uses None for "any size", e.g. (None, 3) for an (N, 3) array. Integer targets refuse
    float input that is not integral; float targets refuse NaN/inf when `finite`.
    """
    arr = np.asarray(value)
    where = f"{owner}.{name}"
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ContractError(f"{where}: expected shape {want}, got {arr.shape}")
    target = np.dtype(dtype)
    if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise ContractError(f"{where}: expected numeric values, got dtype {arr.dtype}")
    if np.issubdtype(target, np.integer) and not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or not np.array_equal(arr, np.round(arr)):
            raise ContractError(f"{where}: expected integer values, got non-integral {arr.dtype}")
    if np.issubdtype(target, np.integer) and arr.size and arr.dtype != target:  # same dtype: fits by definition
        info = np.iinfo(target)
        lo, hi = arr.min(), arr.max()
        if lo < info.min or hi > info.max:
            raise ContractError(f"{where}: values {lo}..{hi} do not fit {target}")
    out = np.ascontiguousarray(arr, dtype=target)
    if finite and np.issubdtype(target, np.floating) and out.size and not np.all(np.isfinite(out)):
        raise ContractError(f"{where}: contains NaN or inf")
    if (out is arr or np.shares_memory(out, arr)) and not _frozen(arr):
        out = out.copy()  # never alias memory the caller can still write
    out.setflags(write=False)
    return out


def _frozen(arr: np.ndarray) -> bool:
    """True when neither `arr` nor any array it views is writeable (so sharing its memory is safe)."""
    a: Any = arr
    while isinstance(a, np.ndarray):
        if a.flags.writeable:
            return False
        a = a.base
    return a is None


def as_pose(owner: str, name: str, value: Any, atol: float = 1e-6) -> np.ndarray:
    """A 4x4 float64 rigid transform (orthonormal rotation, det +1, last row 0 0 0 1), read-only."""
    T = as_array(owner, name, value, np.float64, (4, 4))
    R = T[:3, :3]
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=atol):
        raise ContractError(f"{owner}.{name}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    if not np.allclose(R.T @ R, np.eye(3), atol=atol) or np.linalg.det(R) < 0:
        raise ContractError(f"{owner}.{name}: rotation part is not a proper rotation (orthonormal, det +1)")
    return T


def require(condition: bool, message: str) -> None:
    if not condition:
        raise ContractError(message)
