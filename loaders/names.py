"""Safe names for everything the loaders write: output file/folder names and PLY property names.

An output path is built only from names that pass `unsafe_reason` (not empty, `.` or `..`, no path
separator, no control or other non-printing character, valid UTF-8, at most `MAX_NAME_BYTES` bytes
with its suffix); any other name is replaced by `sanitise(name)` (each bad character becomes `_`,
`.`/`..` become `_`/`__`), made unique in its folder with a `_2`, `_3`, ... suffix, and reported.
`check_inside(root, path)` is the last guard before a write: the resolved path must lie under the
resolved output root (which also defeats symlinks already present in the output folder).
"""

from __future__ import annotations

import os
import unicodedata
from pathlib import Path

from toolkit.errors import OutputError

#: Longest output name (UTF-8 bytes, suffix included): file systems accept 255, and the atomic
#: writers add a `.tmp-<pid>` suffix to the name while writing.
MAX_NAME_BYTES = 200


def show(text: object) -> str:
    """`text` as one printable line: control characters and non-UTF-8 bytes (surrogates) as escapes."""
    return "".join(repr(ch)[1:-1] if unicodedata.category(ch).startswith("C") else ch for ch in str(text))


def _bad_char(ch: str) -> bool:
    return ch in "/\\" or (os.altsep is not None and ch == os.altsep) or unicodedata.category(ch).startswith("C")


def unsafe_reason(name: str, suffix: str = "") -> str | None:
    """Why `name` (+ `suffix`) cannot be an output file name, or None when it can."""
    if name in ("", ".", ".."):
        return f"name {show(name)!r} is empty, '.' or '..'"
    try:
        encoded = (name + suffix).encode("utf-8")
    except UnicodeEncodeError:
        return f"name {show(name)!r} is not valid UTF-8"
    bad = [ch for ch in name if _bad_char(ch)]
    if bad:
        return f"name {show(name)!r} contains a path separator or a control character ({show(repr(bad[0]))})"
    if len(encoded) > MAX_NAME_BYTES:
        return f"name {show(name)[:40]!r}... is longer than {MAX_NAME_BYTES} bytes"
    return None


def sanitise(name: str, limit: int = MAX_NAME_BYTES) -> str:
    """A safe version of `name`: bad characters -> `_`, `.`/`..`/empty -> underscores, at most `limit` bytes."""
    if name in ("", ".", ".."):
        return "_" * max(len(name), 1)
    out = "".join("_" if _bad_char(ch) else ch for ch in name)
    while len(out.encode("utf-8")) > limit:
        out = out[:-1]
    return out or "_"


class NameAllocator:
    """Unique safe names per output folder: safe names are kept, unsafe ones renamed (and reported).

    Reserve every safe name of a folder first (`reserve`), then `allocate` the unsafe ones, so a
    renamed entry never takes the name of an entry that needed no renaming.
    """

    def __init__(self) -> None:
        self._used: dict[object, set[str]] = {}

    def reserve(self, folder: object, name: str, suffix: str = "") -> bool:
        """Claim `name + suffix` in `folder` if it is safe and free; True when claimed."""
        used = self._used.setdefault(folder, set())
        full = name + suffix
        if unsafe_reason(name, suffix) is None and full not in used:
            used.add(full)
            return True
        return False

    def allocate(self, folder: object, name: str, suffix: str = "") -> str:
        """A safe name (without `suffix`) not used in `folder`, derived from `name`; claims it."""
        used = self._used.setdefault(folder, set())
        room = MAX_NAME_BYTES - len(suffix.encode("utf-8"))
        base = sanitise(name, room)
        candidate, k = base, 1
        while candidate + suffix in used:
            k += 1
            tail = f"_{k}"
            candidate = sanitise(base, room - len(tail)) + tail
        used.add(candidate + suffix)
        return candidate


def check_inside(root: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """`path`, after checking that it resolves to a location under `root`; OutputError otherwise."""
    real_root = os.path.realpath(root)
    real = os.path.realpath(path)
    if real != real_root and not real.startswith(real_root.rstrip(os.sep) + os.sep):
        raise OutputError(f"refusing to write {show(path)}: it resolves to {show(real)}, outside the output folder "
                          f"{show(root)}")
    return Path(path)
