"""Safe, bounded reading of .npz archives (no pickle, no unbounded allocation).

`read_npz_members` opens the zip itself and parses every member's .npy header before reading any
data, so a file that declares a huge shape, an object (pickled) dtype, or a size that disagrees
with the archive is refused without allocating. Data are read in chunks, so memory grows only with
bytes actually present. Every problem is reported as a string naming the member; the caller turns
them into one FormatError naming the file.
"""

from __future__ import annotations

import ast
import math
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Largest number of elements one member may declare (50 M points x 3 coordinates).
DEFAULT_MAX_ELEMENTS = 150_000_000
_MAX_HEADER = 10_000
_CHUNK = 1 << 24
_MAGIC = b"\x93NUMPY"


@dataclass
class NpzContents:
    """Arrays of an archive in member order, plus what went wrong with the members that failed."""

    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    compressed: bool = False
    non_array_members: list[str] = field(default_factory=list)


def _parse_header(f, member: str) -> tuple[tuple[int, ...], bool, np.dtype, int]:
    """(shape, fortran_order, dtype, header_length) of an .npy stream; ValueError with a reason."""
    magic = f.read(8)
    if len(magic) < 8 or magic[:6] != _MAGIC:
        raise ValueError("is not an .npy array (bad magic bytes)")
    major, minor = magic[6], magic[7]
    if (major, minor) == (1, 0):
        raw = f.read(2)
        if len(raw) < 2:
            raise ValueError("truncated .npy header")
        hlen = int.from_bytes(raw, "little")
        start = 10
    elif (major, minor) in ((2, 0), (3, 0)):
        raw = f.read(4)
        if len(raw) < 4:
            raise ValueError("truncated .npy header")
        hlen = int.from_bytes(raw, "little")
        start = 12
    else:
        raise ValueError(f"unsupported .npy format version {major}.{minor}")
    if hlen > _MAX_HEADER:
        raise ValueError(f".npy header of {hlen} bytes is larger than the {_MAX_HEADER}-byte limit")
    text_bytes = f.read(hlen)
    if len(text_bytes) < hlen:
        raise ValueError("truncated .npy header")
    try:
        text = text_bytes.decode("utf-8" if major == 3 else "latin1")
        header = ast.literal_eval(text)
    except Exception:
        raise ValueError("unreadable .npy header (not a Python literal)") from None
    if not isinstance(header, dict) or set(header) != {"descr", "fortran_order", "shape"}:
        raise ValueError("malformed .npy header (expected keys descr, fortran_order, shape)")
    shape, fortran, descr = header["shape"], header["fortran_order"], header["descr"]
    if (
        not isinstance(shape, tuple)
        or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in shape)
        or not isinstance(fortran, bool)
    ):
        raise ValueError(f"malformed .npy header (shape {shape!r}, fortran_order {fortran!r})")
    if not isinstance(descr, str):
        # Lists describe structured dtypes; such arrays are not plain numeric.
        raise ValueError(f"holds a structured dtype {descr!r}, expected a plain numeric array")
    if "O" in descr:
        raise ValueError("holds a pickled object array (dtype object); pickle is never loaded")
    try:
        dtype = np.dtype(descr)
    except Exception:
        raise ValueError(f"has an unknown dtype {descr!r}") from None
    if dtype.hasobject:
        raise ValueError("holds a pickled object array (dtype object); pickle is never loaded")
    if dtype.fields is not None or dtype.subdtype is not None or dtype.kind not in "biuf":
        raise ValueError(f"has dtype {dtype}, expected a plain numeric array (bool, int, uint or float)")
    return shape, fortran, dtype, start + hlen


def read_npz_members(path: str | os.PathLike[str], max_elements: int = DEFAULT_MAX_ELEMENTS) -> NpzContents:
    """Read every .npy member of the archive at `path`.

    Raises ValueError (with the reason) when the file is not a readable zip archive at all; problems
    with single members are collected in `NpzContents.problems` ("member 'xyz': ...").
    """
    path = Path(path)
    out = NpzContents()
    try:
        size = os.path.getsize(path)
    except OSError as exc:
        raise ValueError(f"cannot open: {exc.strerror or exc}") from None
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ValueError(f"is not a valid .npz (zip) archive: truncated or corrupt ({exc})") from None
    except Exception as exc:
        raise ValueError(f"is not a valid .npz (zip) archive: {type(exc).__name__}: {exc}") from None
    with zf:
        infos = zf.infolist()
        names = [i.filename for i in infos]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            out.problems.append(f"archive holds duplicate members {dupes}")
            return out
        for info in infos:
            name = info.filename
            if not name.endswith(".npy"):
                out.non_array_members.append(name)
                continue
            key = name[: -len(".npy")]
            where = f"member {key!r}"
            if info.compress_type != zipfile.ZIP_STORED:
                out.compressed = True
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                out.problems.append(f"{where}: unsupported zip compression method {info.compress_type}")
                continue
            if info.compress_size > size:
                out.problems.append(f"{where}: declares {info.compress_size} compressed bytes but the file has {size}")
                continue
            try:
                with zf.open(info) as f:
                    shape, fortran, dtype, hlen = _parse_header(f, key)
                    count = math.prod(shape)
                    if count > max_elements:
                        out.problems.append(
                            f"{where}: declared shape {shape} ({count} values) exceeds the limit of "
                            f"{max_elements} values; refused without reading"
                        )
                        continue
                    nbytes = count * dtype.itemsize
                    if info.file_size != hlen + nbytes:
                        out.problems.append(
                            f"{where}: declared shape {shape} {dtype} needs {nbytes} data bytes but the member "
                            f"holds {info.file_size - hlen} (truncated or corrupt)"
                        )
                        continue
                    buf = bytearray()
                    while len(buf) < nbytes:
                        chunk = f.read(min(_CHUNK, nbytes - len(buf)))
                        if not chunk:
                            break
                        buf += chunk
                    if len(buf) < nbytes:
                        out.problems.append(f"{where}: truncated data ({len(buf)} of {nbytes} bytes)")
                        continue
                    f.read(1)  # reach the end of the member so zipfile checks its CRC
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, RuntimeError,
                    NotImplementedError, OverflowError, MemoryError) as exc:
                reason = str(exc) or type(exc).__name__
                if isinstance(exc, ValueError) and not isinstance(exc, zipfile.BadZipFile):
                    out.problems.append(f"{where}: {reason}")
                else:
                    out.problems.append(f"{where}: corrupt or truncated data ({type(exc).__name__}: {reason})")
                continue
            arr = np.frombuffer(buf, dtype=dtype, count=count)
            arr = arr.reshape(shape[::-1]).T if fortran else arr.reshape(shape)
            out.arrays[key] = arr
    return out

