"""Atomic, deterministic file writing.

Every file the toolkit writes goes through `atomic_path`: the data is written to a temporary
file in the same folder and renamed over the target only once complete, so a crash or a full disk
never leaves a half-written file under the final name. Writers here are byte-deterministic: the
same content gives the same bytes (no timestamps, sorted JSON keys).
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import re
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.errors import OutputError

_TMP_MARK = ".tmp-"
# ZIP's epoch: a fixed timestamp keeps .npz bytes independent of when they were written.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def ensure_writable_dir(path: str | os.PathLike[str]) -> Path:
    """Create `path` (and parents) if needed and prove it is writable; OutputError otherwise."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"output path {path} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f"{_TMP_MARK}probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"output folder {path} is not writable: {exc.strerror or exc}") from exc
    return path


#: OS errors that mean "this output location cannot take the file": read-only, full (space, inodes,
#: quota), too big, too many open files, no permission. They become a one-line OutputError.
OUTPUT_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM,
                           errno.EMFILE, errno.ENFILE, errno.EIO, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG})


def check_output_file(path: str | os.PathLike[str], suffix: str, option: str) -> Path:
    """Refuse an output file path that cannot be written, before any work; nothing is created here.

    ConfigError when its suffix is not `suffix` (".png", ".rrd", ...), OutputError when it is a folder or its
    nearest existing parent is not a writable folder. `option` ("--png") names the flag in the messages.
    """
    from toolkit.errors import ConfigError

    path = Path(path)
    if path.suffix.lower() != suffix:
        raise ConfigError(f"{option} {path}: expected a {suffix} file name")
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a folder; expected a {suffix} file path")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: cannot write under {parent} (not a writable folder)")
    return path


def output_error(path: str | os.PathLike[str], exc: OSError) -> OutputError:
    """The one-line OutputError for an OS error while writing `path` ('cannot write P: No space left on device')."""
    return OutputError(f"cannot write {path}: {exc.strerror or exc}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success rename it to `path`, on error delete it.

    The temporary is `<name>.tmp-<pid>`. The cleanup never masks the original error: if the folder
    turned read-only (or vanished) mid-write, the temporary stays and the next run's
    `remove_stale_temporaries` removes it once this process is gone. An OS error of OUTPUT_ERRNOS
    (read-only, disk or inode exhaustion, too many open files, permission) becomes one OutputError
    naming `path`.
    """
    path = Path(path)
    tmp = path.with_name(f"{path.name}{_TMP_MARK}{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):  # EROFS, EACCES, ENOENT ...: keep the first error, not the cleanup's
            tmp.unlink()
        if isinstance(exc, OSError) and exc.errno in OUTPUT_ERRNOS:
            raise output_error(path, exc) from exc
        raise


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return Path(path)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    return write_bytes_atomic(path, text.encode("utf-8"))


def json_dumps(obj: Any) -> str:
    """Canonical JSON: sorted keys, two-space indent, trailing newline, no NaN."""
    return json.dumps(obj, sort_keys=True, indent=2, allow_nan=False) + "\n"


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> Path:
    return write_text_atomic(path, json_dumps(obj))


def npz_bytes(arrays: Mapping[str, np.ndarray], compress: bool = False) -> bytes:
    """The bytes of an .npz archive holding `arrays` in the given order, with fixed timestamps.

    `np.load` reads the result like any `np.savez` file. Object arrays are refused (they would need
    pickle, which readers must never enable).
    """
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, "w", compression=method) as zf:
        for name, value in arrays.items():
            arr = np.asarray(value)
            if arr.dtype.hasobject:
                raise TypeError(f"array {name!r} has dtype object; only numeric arrays can be written")
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
            info.compress_type = method
            info.external_attr = 0o644 << 16
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def write_npz_atomic(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], compress: bool = False) -> Path:
    return write_bytes_atomic(path, npz_bytes(arrays, compress=compress))


_TMP_PID = re.compile(rf"{re.escape(_TMP_MARK)}(?:probe-)?(\d+)$")


def pid_alive(pid: int) -> bool:
    """Whether a process with this id runs on this machine (one we may not signal counts as alive)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def temporary_owner(path: str | os.PathLike[str]) -> int | None:
    """The pid in a temporary's name (`x.npz.tmp-1234` -> 1234), None if the name is not a temporary's."""
    m = _TMP_PID.search(Path(path).name)
    return int(m.group(1)) if m else None


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> int:
    """Delete temporary files left in `folder` (recursively) by crashed writers; returns the count.

    Only temporaries whose writer (the pid in the name, `*.tmp-<pid>`) is no longer alive are removed:
    a live process's in-flight file is left alone. An OS error is a one-line OutputError.
    """
    count = 0
    try:
        for p in Path(folder).rglob(f"*{_TMP_MARK}*"):
            owner = temporary_owner(p)
            if owner is None or pid_alive(owner) or not p.is_file():
                continue
            with contextlib.suppress(FileNotFoundError):  # its writer finished meanwhile
                p.unlink()
                count += 1
    except OSError as exc:
        raise OutputError(f"cannot clean temporaries in {folder}: {exc.strerror or exc}") from exc
    return count
