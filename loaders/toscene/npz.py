"""Safe, bounded reading of .npz archives (no pickle, no unbounded allocation).

`read_npz_members` opens the zip itself and parses every member's .npy header before reading any
data, so a file that declares a huge shape, an object (pickled) dtype, a size that disagrees
with the archive, a size over the `loaders.settings.ReadLimits` budget (points, total bytes, extra
keys) or a zip-bomb compression ratio is refused without allocating. Only regular files are opened
(never a FIFO or a device). Data are read in chunks, so memory grows only with bytes actually present. Every problem is reported as a string naming the member; the caller turns
them into one FormatError naming the file.
"""

from __future__ import annotations

import ast
import math
import os
import stat
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from loaders.settings import DEFAULT_LIMITS, ReadLimits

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


@dataclass(frozen=True)
class _Member:
    info: zipfile.ZipInfo
    key: str
    shape: tuple[int, ...]
    fortran: bool
    dtype: np.dtype
    header_len: int

    @property
    def count(self) -> int:
        return math.prod(self.shape)

    @property
    def nbytes(self) -> int:
        return self.count * self.dtype.itemsize


def _regular_file_size(path: Path) -> int:
    """Size in bytes of the regular file at `path` (symlinks followed); ValueError for anything else.

    A FIFO would block `open` forever and a device (`/dev/zero`) never ends, so neither is opened.
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        raise ValueError(f"cannot open: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a socket"
                if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise ValueError(f"is {kind}, expected a regular .npz file")
    return st.st_size


def read_npz_members(
    path: str | os.PathLike[str],
    max_elements: int | None = None,
    *,
    limits: ReadLimits | None = None,
    keys: tuple[str, ...] | None = None,
    core_keys: tuple[str, ...] = (),
) -> NpzContents:
    """Read the .npy members of the archive at `path` within `limits` (default `DEFAULT_LIMITS`).

    Every member's header is parsed first; then, before any data are decompressed, the declared
    sizes are checked against the limits: values per member (`max_elements`, default
    `3 * limits.max_points`), `xyz` rows (`max_points`), the total decompressed bytes, the
    compression ratio of large members, and the count and bytes of members not in `core_keys`
    (extras). `keys` (None: all) names the members to read; the others are not decompressed.

    Raises ValueError (with the reason) when the file is not a readable zip archive at all; problems
    with single members or limits are collected in `NpzContents.problems` ("member 'xyz': ...").
    """
    path = Path(path)
    limits = limits or DEFAULT_LIMITS
    if max_elements is None:
        max_elements = 3 * limits.max_points
    out = NpzContents()
    size = _regular_file_size(path)
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ValueError(f"is not a valid .npz (zip) archive: truncated or corrupt ({exc})") from None
    except Exception as exc:
        raise ValueError(f"is not a valid .npz (zip) archive: {type(exc).__name__}: {exc}") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > limits.max_members:
            out.problems.append(f"archive holds {len(infos)} members, more than the limit ReadLimits.max_members="
                                f"{limits.max_members}; refused without reading")
            return out
        names = [i.filename for i in infos]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            out.problems.append(f"archive holds duplicate members {dupes}")
            return out
        members: list[_Member] = []
        for info in infos:
            name = info.filename
            if not name.endswith(".npy"):
                out.non_array_members.append(name)
                continue
            key = name[: -len(".npy")]
            if keys is not None and key not in keys:
                continue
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
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, RuntimeError,
                    NotImplementedError, OverflowError, MemoryError) as exc:
                out.problems.append(_reason(where, exc))
                continue
            m = _Member(info, key, shape, fortran, dtype, hlen)
            if key == "xyz" and shape and shape[0] > limits.max_points:
                out.problems.append(
                    f"{where}: declares {shape[0]} points, which exceeds the limit ReadLimits.max_points="
                    f"{limits.max_points}; refused without reading"
                )
                continue
            if m.count > max_elements:
                out.problems.append(
                    f"{where}: declared shape {shape} ({m.count} values) exceeds the limit of "
                    f"{max_elements} values (3 x ReadLimits.max_points); refused without reading"
                )
                continue
            if info.file_size != hlen + m.nbytes:
                out.problems.append(
                    f"{where}: declared shape {shape} {dtype} needs {m.nbytes} data bytes but the member "
                    f"holds {info.file_size - hlen} (truncated or corrupt)"
                )
                continue
            ratio = info.file_size / max(info.compress_size, 1)
            if info.file_size >= limits.ratio_floor_bytes and ratio > limits.max_ratio:
                out.problems.append(
                    f"{where}: expands {info.compress_size} compressed bytes to {info.file_size} (ratio "
                    f"{ratio:.0f}:1, limit ReadLimits.max_ratio={limits.max_ratio:g} for members of "
                    f">= {limits.ratio_floor_bytes} bytes); refused without reading"
                )
                continue
            members.append(m)
        extra_names = [m.key for m in members if m.key not in core_keys] + out.non_array_members
        if core_keys and len(extra_names) > limits.max_extra_keys:
            out.problems.append(
                f"{len(extra_names)} extra keys (beyond {', '.join(core_keys)}), more than the limit "
                f"ReadLimits.max_extra_keys={limits.max_extra_keys}; refused without reading"
            )
        extra_bytes = sum(m.nbytes for m in members if m.key not in core_keys)
        if core_keys and extra_bytes > limits.max_extra_bytes:
            out.problems.append(
                f"extra keys declare {extra_bytes} bytes, more than the limit ReadLimits.max_extra_bytes="
                f"{limits.max_extra_bytes}; refused without reading"
            )
        total = sum(m.nbytes for m in members)
        if total > limits.max_total_bytes:
            out.problems.append(
                f"members declare {total} decompressed bytes in total, more than the limit "
                f"ReadLimits.max_total_bytes={limits.max_total_bytes}; refused without reading"
            )
        if out.problems:
            return out
        for m in members:
            where = f"member {m.key!r}"
            try:
                buf = _read_data(zf, m)
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, RuntimeError,
                    NotImplementedError, OverflowError, MemoryError) as exc:
                out.problems.append(_reason(where, exc))
                continue
            if len(buf) < m.nbytes:
                out.problems.append(f"{where}: truncated data ({len(buf)} of {m.nbytes} bytes)")
                continue
            arr = np.frombuffer(buf, dtype=m.dtype, count=m.count)
            arr = arr.reshape(m.shape[::-1]).T if m.fortran else arr.reshape(m.shape)
            out.arrays[m.key] = arr
    return out


def _reason(where: str, exc: BaseException) -> str:
    reason = str(exc) or type(exc).__name__
    if isinstance(exc, ValueError) and not isinstance(exc, zipfile.BadZipFile):
        return f"{where}: {reason}"
    return f"{where}: corrupt or truncated data ({type(exc).__name__}: {reason})"


def _read_data(zf: zipfile.ZipFile, m: _Member) -> bytearray:
    """The data bytes of member `m` (at most its declared size), read in chunks; the CRC is checked."""
    with zf.open(m.info) as f:
        f.read(m.header_len)
        buf = bytearray()
        while len(buf) < m.nbytes:
            chunk = f.read(min(_CHUNK, m.nbytes - len(buf)))
            if not chunk:
                break
            buf += chunk
        if len(buf) == m.nbytes:
            f.read(1)  # reach the end of the member so zipfile checks its CRC
    return buf
