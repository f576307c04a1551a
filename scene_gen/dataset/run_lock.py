"""One run per output folder: a lock file that names its holder.

`generate` holds `<out>/.tabletop-run.lock` for the whole run. The file holds JSON {"pid", "host",
"started"} of the holder and appears with its content already in it: the holder writes a private
temporary file and hard-links it to the lock name, which is atomic and fails if the name exists (so
of two runs starting together exactly one gets it, and the other always reads who). On a file system
without hard links the lock is created with O_EXCL and then written.

A second run into the same folder is refused with one line naming the holder. A lock whose
holder is gone (same host, pid no longer alive) is stale and is taken over; a lock held on another
host cannot be checked from here and is refused with its host named (remove the file by hand if that
run is really gone). The lock is removed when the run ends, however it ends (short of SIGKILL, which
leaves a stale lock that the next run takes over).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from toolkit.errors import OutputError
from toolkit.io import pid_alive

LOCK_NAME = ".tabletop-run.lock"


@dataclass(frozen=True)
class LockHolder:
    """Who holds a run lock: process id, host name, start time (Unix seconds, UTC)."""

    pid: int
    host: str
    started: float

    def describe(self) -> str:
        when = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(self.started)) if self.started else "unknown time"
        return f"pid {self.pid} on host {self.host} (since {when})"


def lock_path(root: str | os.PathLike[str]) -> Path:
    return Path(root) / LOCK_NAME


def read_holder(path: Path) -> LockHolder | None:
    """The holder a lock file names; None if the file is gone or unreadable (a writer died mid-create)."""
    try:
        data = json.loads(path.read_text())
        return LockHolder(int(data["pid"]), str(data["host"]), float(data.get("started", 0.0)))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _is_stale(holder: LockHolder | None, path: Path) -> bool:
    if holder is None:  # unreadable: stale once old enough that its creator cannot still be writing it
        try:
            return time.time() - path.stat().st_mtime > 10.0
        except FileNotFoundError:
            return True
    return holder.host == socket.gethostname() and not pid_alive(holder.pid)


def _create_with_content(path: Path, text: str) -> None:
    """Make `path` hold `text`, atomically and exclusively; FileExistsError if it exists."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{time.monotonic_ns()}.tmp")
    try:
        with open(tmp, "x") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        try:
            os.link(tmp, path)  # atomic and exclusive: the lock never exists without its holder in it
            return
        except OSError as exc:  # no hard links here: exclusive create, then write (EEXIST goes up)
            if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EMLINK, errno.EXDEV):
                raise
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
        except OSError:
            with contextlib.suppress(OSError):
                os.unlink(path)
            raise
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def acquire(root: str | os.PathLike[str]) -> Path:
    """Create the lock file of `root` for this process; OutputError naming the holder if another run has it."""
    path = lock_path(root)
    me = {"pid": os.getpid(), "host": socket.gethostname(), "started": round(time.time(), 3)}
    for _ in range(5):
        try:
            _create_with_content(path, json.dumps(me, sort_keys=True) + "\n")
        except FileExistsError:
            holder = read_holder(path)
            if holder is not None and holder.pid == os.getpid() and holder.host == me["host"]:
                raise OutputError(f"{root} is already locked by this process ({path})") from None
            if not _is_stale(holder, path):
                who = holder.describe() if holder is not None else "a run that is starting"
                raise OutputError(f"{root} is in use by another generate run: {who}; wait for it to finish, or "
                                  f"remove {path} if that run is gone") from None
            with contextlib.suppress(FileNotFoundError):  # stale: take it over (another taker may be faster)
                os.unlink(path)
            continue
        except OSError as exc:
            raise OutputError(f"cannot create the run lock {path}: {exc.strerror or exc}") from exc
        return path
    raise OutputError(f"cannot take the run lock {path}: other runs keep creating it")


def release(path: Path) -> None:
    """Remove the lock if this process still holds it (never another run's lock)."""
    holder = read_holder(path)
    if holder is not None and holder.pid == os.getpid() and holder.host == socket.gethostname():
        with contextlib.suppress(OSError):
            os.unlink(path)


@contextlib.contextmanager
def run_lock(root: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the run lock of `root` (which must exist) for the duration of the block."""
    path = acquire(root)
    try:
        yield path
    finally:
        release(path)
