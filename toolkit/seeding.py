"""Deterministic seed derivation: every random choice flows from one explicit root seed.

`derive_seed(seed, "scene", 7)` hashes the root seed and a path of keys with BLAKE2b, so a scene's
seed depends only on the run seed and the scene's index (never on which worker makes it, the order
of work, or Python's randomised `hash`).
"""

from __future__ import annotations

import hashlib

import numpy as np

_MASK_63 = (1 << 63) - 1


def derive_seed(seed: int, *keys: str | int) -> int:
    """A 63-bit seed derived from `seed` and a path of keys (strings or integers)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer, got {seed!r}")
    text = "/".join([str(int(seed))] + [f"{type(k).__name__}:{k}" for k in keys])
    digest = hashlib.blake2b(text.encode(), digest_size=8).digest()
    return int.from_bytes(digest, "little") & _MASK_63


def make_rng(seed: int, *keys: str | int) -> np.random.Generator:
    """A numpy Generator (PCG64) for the sub-stream named by `keys` under `seed`."""
    return np.random.Generator(np.random.PCG64(derive_seed(seed, *keys)))
