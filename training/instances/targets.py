"""Ground-truth instance centres and offset targets (what the offset head learns to predict)."""

from __future__ import annotations

import numpy as np

from toolkit.errors import ContractError


def instance_centres(coord: np.ndarray, instance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ids, centres): positive instance ids ascending and the (K, 3) float64 centroid of each (metres)."""
    coord = np.asarray(coord, np.float64)
    instance = np.asarray(instance, np.int64).reshape(-1)
    if coord.shape != (len(instance), 3):
        raise ContractError(f"coord must have shape ({len(instance)}, 3), got {coord.shape}")
    fg = instance > 0
    if not fg.any():
        return np.zeros(0, np.int64), np.zeros((0, 3))
    ids, inv = np.unique(instance[fg], return_inverse=True)
    counts = np.bincount(inv, minlength=len(ids)).astype(np.float64)
    centres = np.stack([np.bincount(inv, coord[fg, a], minlength=len(ids)) for a in range(3)], axis=1)
    return ids, centres / counts[:, None]


def offset_targets(coord: np.ndarray, instance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(offset, valid): (N, 3) float32 vector from each point to its instance centroid (metres) and
    (N,) bool, True for points of a positive instance (background 0 and ignore -1 get zero, False)."""
    coord = np.asarray(coord, np.float64)
    instance = np.asarray(instance, np.int64).reshape(-1)
    ids, centres = instance_centres(coord, instance)
    offset = np.zeros((len(instance), 3), np.float64)
    valid = instance > 0
    if valid.any():
        offset[valid] = centres[np.searchsorted(ids, instance[valid])] - coord[valid]
    return offset.astype(np.float32), valid
