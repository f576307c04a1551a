"""Resource limits of the loaders (how much a single input file may make us allocate).

`ReadLimits` bounds what `loaders.toscene.read_scene` (and through it `tabletop convert`) accepts
before any array data are decompressed: every member's declared shape and size come from its .npy
header and zip entry, and a file over a limit is refused with one line naming the file, the member
and the limit (`ReadLimits.<field>=<value>`), so a caller knows which setting to raise.

The defaults hold every released TO-Scene scene (< 1 M points) with a wide margin and keep one
conversion well under 2 GB of memory for inputs of a few MB that claim or expand to far more.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ReadLimits:
    """Limits checked from archive metadata before reading data.

    Attributes:
        max_points: largest number of points (xyz rows); any member may hold at most
            `3 * max_points` values.
        max_total_bytes: largest sum of the decompressed data bytes of the members read (bytes).
        max_ratio: largest decompressed/compressed size ratio of a member whose decompressed size
            is at least `ratio_floor_bytes` (deflate reaches ~1030:1 on constant data; real point
            clouds compress < 10:1).
        ratio_floor_bytes: members smaller than this (bytes) are not ratio-checked.
        max_extra_keys: largest number of members beyond the TO-Scene keys (and non-.npy members).
        max_extra_bytes: largest sum of the decompressed data bytes of the extra keys (bytes).
        max_members: largest number of members in one archive.
    """

    max_points: int = 50_000_000
    max_total_bytes: int = 4 * 1024**3
    max_ratio: float = 100.0
    ratio_floor_bytes: int = 32 * 1024**2
    max_extra_keys: int = 32
    max_extra_bytes: int = 1024**3
    max_members: int = 64

    def __post_init__(self) -> None:
        for name in ("max_points", "max_total_bytes", "ratio_floor_bytes", "max_extra_keys", "max_extra_bytes",
                     "max_members"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"ReadLimits.{name} must be a non-negative integer, got {value!r}")
        if not self.max_ratio > 0:
            raise ValueError(f"ReadLimits.max_ratio must be > 0, got {self.max_ratio!r}")


#: The limits used when a caller passes none.
DEFAULT_LIMITS = ReadLimits()
