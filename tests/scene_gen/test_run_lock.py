"""Issue 21, finding 7 / build 5: one generate run per output folder.

The lock file names its holder (pid + host); a second run is refused with one line naming it; a stale
lock (holder gone) is taken over; the first run's output is byte-identical to a solo run's. Also
finding 5's run half: an inode / disk exhaustion while finishing the split lists stops the run with
the one-line OutputError (fault injected by a patched split-list writer).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scene_gen.dataset import run_lock
from toolkit.errors import OutputError

SMALL = ("sensor.width=160", "sensor.height=120", "sensor.num_views=3")
TABLETOP = [sys.executable, "-m", "toolkit"]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _generate(out: Path) -> subprocess.Popen:
    return subprocess.Popen([*TABLETOP, "generate", "--out", str(out), "--num-scenes", "2", "--seed", "3", "--quiet",
                             *SMALL], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def _hashes(root: Path) -> dict[str, dict[str, str]]:
    """scene id -> {file role: sha256} from the run's manifest.jsonl."""
    rows = [json.loads(ln) for ln in (root / "manifest.jsonl").read_text().splitlines()]
    return {r["scene_id"]: {k: f["sha256"] for k, f in r["files"].items()} for r in rows}


def _holder_process(root: Path) -> subprocess.Popen:
    """Another process that takes the lock of `root` and holds it until killed."""
    code = ("import sys, time; from scene_gen.dataset.run_lock import acquire; acquire(sys.argv[1]); "
            "print('locked', flush=True); time.sleep(120)")
    proc = subprocess.Popen([sys.executable, "-c", code, str(root)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    return proc


def test_a_held_lock_refuses_a_second_taker_naming_the_holder(tmp_path):
    holder = _holder_process(tmp_path)
    try:
        with pytest.raises(OutputError) as info:
            run_lock.acquire(tmp_path)
        msg = str(info.value)
        assert f"pid {holder.pid} on host {socket.gethostname()}" in msg and "\n" not in msg
        # release() of a lock this process does not hold leaves it alone
        run_lock.release(run_lock.lock_path(tmp_path))
        assert run_lock.read_holder(run_lock.lock_path(tmp_path)).pid == holder.pid
    finally:
        holder.kill()
        holder.wait()
    # the holder died without releasing (SIGKILL): its lock is stale and is taken over
    path = run_lock.acquire(tmp_path)
    assert run_lock.read_holder(path).pid == os.getpid()
    run_lock.release(path)
    assert not path.exists()


def test_a_lock_from_another_host_is_refused_and_a_dead_pid_here_is_taken_over(tmp_path):
    path = run_lock.lock_path(tmp_path)
    path.write_text(json.dumps({"pid": os.getpid(), "host": "some-other-host", "started": 0}))
    with pytest.raises(OutputError, match="on host some-other-host"):
        run_lock.acquire(tmp_path)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    path.write_text(json.dumps({"pid": int(dead.stdout), "host": socket.gethostname(), "started": 0}))
    with run_lock.run_lock(tmp_path):
        assert run_lock.read_holder(path).pid == os.getpid()
    assert not path.exists()


def test_the_lock_never_exists_without_its_holder_in_it(tmp_path):
    """Another process takes and releases the lock 300 times while this one keeps reading it: every time
    the file exists it names its holder (a lock created empty and written after made a starting run's
    rival report "a run that is starting" instead of the holder, once in CI)."""
    code = ("import sys; from scene_gen.dataset.run_lock import acquire, release\n"
            "for _ in range(300): release(acquire(sys.argv[1]))\nprint('done', flush=True)")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    path = run_lock.lock_path(tmp_path)
    seen = empty = 0
    while proc.poll() is None:
        try:
            text = path.read_text()
        except FileNotFoundError:
            continue
        seen += 1
        try:
            json.loads(text)
        except ValueError:
            empty += 1
    assert proc.returncode == 0 and proc.stdout.read().strip() == "done"
    assert empty == 0, f"{empty} of {seen} reads found the lock without its holder"
    assert not list(tmp_path.iterdir()), "no temporary file of the lock may stay behind"


def test_without_hard_links_the_lock_is_still_exclusive_and_named(tmp_path, monkeypatch):
    def no_link(src, dst):
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(run_lock.os, "link", no_link)
    path = run_lock.acquire(tmp_path)
    assert run_lock.read_holder(path).pid == os.getpid()
    with pytest.raises(OutputError, match="already locked by this process"):
        run_lock.acquire(tmp_path)
    run_lock.release(path)
    assert not list(tmp_path.iterdir())


@pytest.fixture(scope="module")
def solo(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("solo") / "ds"
    proc = _generate(root)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return root


def test_two_concurrent_generate_runs_into_one_folder(tmp_path, solo):
    """Both start together; exactly one takes the lock, the other is refused while it runs."""
    out = tmp_path / "shared"
    runs = [_generate(out), _generate(out)]
    deadline = time.monotonic() + 600
    while all(p.poll() is None for p in runs) and time.monotonic() < deadline:
        time.sleep(0.02)
    loser = next(p for p in runs if p.poll() is not None)
    winner = next(p for p in runs if p is not loser)
    _, err = loser.communicate()
    assert loser.returncode == 2, err
    assert winner.poll() is None, "the refused run must end while the holder still runs"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and f"pid {winner.pid} on host {socket.gethostname()}" in lines[0], err
    assert "Traceback" not in err
    _, err1 = winner.communicate(timeout=600)
    assert winner.returncode == 0, err1
    assert _hashes(out) == _hashes(solo)  # byte-identical to a run that had the folder to itself
    assert not run_lock.lock_path(out).exists() and not list(out.rglob("*.tmp-*"))


def test_inode_exhaustion_in_the_split_lists_stops_with_one_line(tmp_path, solo, monkeypatch):
    """finalize's split-list writer runs out of inodes (its mkdir): the run stops with the OutputError."""
    from scene_gen.dataset import runner
    from scene_gen.dataset.config import resolve_generate_config

    out = tmp_path / "resume"
    shutil.copytree(solo, out)
    meta = out / "meta_data"

    def no_inodes(path, lines):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(meta))

    monkeypatch.setattr(runner, "write_split_list", no_inodes)
    cfg = resolve_generate_config("vanilla", None, SMALL)
    with pytest.raises(OutputError) as info:
        runner.generate_dataset(out, 2, seed=3, cfg=cfg, progress=False)
    msg = str(info.value)
    assert msg.startswith(f"run stopped: cannot write {meta}: No space left on device") and "2 of 2" in msg, msg
    assert not run_lock.lock_path(out).exists()  # the lock went with the run
