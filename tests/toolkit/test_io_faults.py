"""Issue 21, finding 5: the atomic writer under OS faults (fault injection through patched OS calls).

The folder turning read-only mid-write, disk / inode exhaustion and too many open files all end in one
OutputError naming the target; no half-written file appears under the final name; the cleanup never
masks the first error. Stale temporaries are removed only when their writer is gone.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from toolkit import io as tio
from toolkit.errors import OutputError


def _raise(code: int):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code), str(args[0]) if args else None)
    return fail


@pytest.mark.parametrize("code", [errno.EROFS, errno.ENOSPC, errno.EMFILE, errno.ENFILE, errno.EDQUOT, errno.EACCES])
def test_a_refused_open_is_one_output_error_naming_the_file(monkeypatch, tmp_path, code):
    target = tmp_path / "a.npz"
    monkeypatch.setattr(tio, "open", _raise(code), raising=False)  # the writer's open() of its temporary
    with pytest.raises(OutputError) as info:
        tio.write_npz_atomic(target, {"x": np.arange(3)})
    assert str(info.value) == f"cannot write {target}: {os.strerror(code)}"
    assert not target.exists() and not list(tmp_path.iterdir())


def test_folder_turns_read_only_mid_write(monkeypatch, tmp_path):
    """The rename fails with EROFS and the cleanup's unlink fails too (read-only): the first error wins."""
    target = tmp_path / "scene.npz"
    monkeypatch.setattr(tio.os, "replace", _raise(errno.EROFS))
    real_unlink = Path.unlink

    def read_only_unlink(self, missing_ok=False):
        if tio._TMP_MARK in self.name:
            raise PermissionError(errno.EROFS, os.strerror(errno.EROFS), str(self))
        return real_unlink(self, missing_ok)

    monkeypatch.setattr(Path, "unlink", read_only_unlink)
    with pytest.raises(OutputError, match=rf"cannot write {target}: Read-only file system"):
        tio.write_bytes_atomic(target, b"data")
    assert not target.exists()  # nothing under the final name
    monkeypatch.undo()
    # the temporary the read-only folder kept is this (live) process's: a later run leaves it until we are gone
    left = [p for p in tmp_path.iterdir()]
    assert [tio.temporary_owner(p) for p in left] == [os.getpid()]
    assert tio.remove_stale_temporaries(tmp_path) == 0 and left[0].exists()


def test_write_space_exhausted_mid_write(monkeypatch, tmp_path):
    """ENOSPC from the write itself (not the open): OutputError and no file left behind."""
    target = tmp_path / "big.txt"
    real_open = open

    class Full:
        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, data):
            self.f.write(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __getattr__(self, name):
            return getattr(self.f, name)

    monkeypatch.setattr(tio, "open", lambda *a, **k: Full(real_open(*a, **k)), raising=False)
    with pytest.raises(OutputError, match="No space left on device"):
        tio.write_text_atomic(target, "x" * 1000)
    assert not list(tmp_path.iterdir())


def test_other_errors_pass_through_unchanged(monkeypatch, tmp_path):
    monkeypatch.setattr(tio, "open", _raise(errno.ENOENT), raising=False)
    with pytest.raises(FileNotFoundError):
        tio.write_bytes_atomic(tmp_path / "x", b"")


def test_stale_temporaries_removed_only_when_their_writer_is_gone(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        sub = tmp_path / "TO-vanilla" / "train"
        sub.mkdir(parents=True)
        files = {
            "dead": sub / f"id0.npz.tmp-{dead_pid}",
            "live": sub / f"id1.npz.tmp-{live.pid}",
            "mine": tmp_path / f"run.json.tmp-{os.getpid()}",
            "probe_dead": tmp_path / f".tmp-probe-{dead_pid}",
            "not_a_temporary": tmp_path / "notes.tmp-draft",
        }
        for p in files.values():
            p.write_bytes(b"x")
        assert not tio.pid_alive(dead_pid) and tio.pid_alive(live.pid)
        assert tio.remove_stale_temporaries(tmp_path) == 2
        assert {k for k, p in files.items() if p.exists()} == {"live", "mine", "not_a_temporary"}
    finally:
        live.kill()
        live.wait()
    assert tio.remove_stale_temporaries(tmp_path) == 1  # the live writer is gone now
    assert not files["live"].exists()
