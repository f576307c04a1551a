"""Runs at scale: resume after SIGKILL, any worker count and Ray give the same bytes; disk-full stops cleanly."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scene_gen.dataset.runner import generate_dataset

TINY = ("sensor.width=212", "sensor.height=120", "sensor.num_views=3", "physics.collision=convex",
        "output.write_gt_meshes=false")
TABLETOP = [sys.executable, "-m", "toolkit"]
#: files that record the run rather than the data: timing (seconds) and the resolved run record
RUN_LOGS = ("timing.json",)


def _tree(root: Path) -> dict[str, bytes]:
    """Every file's bytes; timing logs dropped and the manifest's seconds removed (they are wall times)."""
    out = {}
    for p in sorted(root.rglob("*")):
        if not p.is_file() or p.name in RUN_LOGS:
            continue
        rel = p.relative_to(root).as_posix()
        if rel == "manifest.jsonl":
            lines = [json.loads(ln) for ln in p.read_text().splitlines()]
            for ln in lines:
                ln.pop("seconds", None)
            out[rel] = json.dumps(lines, sort_keys=True).encode()
        else:
            out[rel] = p.read_bytes()
    return out


def _cli(out: Path, n: int, *extra: str, preexec=None) -> subprocess.Popen:
    return subprocess.Popen([*TABLETOP, "generate", "--out", str(out), "--num-scenes", str(n), "--seed", "5",
                             "--quiet", *extra, *TINY], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=preexec)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """6 scenes made in one uninterrupted run (1 worker)."""
    root = tmp_path_factory.mktemp("reference")
    proc = _cli(root, 6)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return root


def test_reference_run_has_its_records(reference):
    manifest = [json.loads(ln) for ln in (reference / "manifest.jsonl").read_text().splitlines()]
    assert [m["scene_id"] for m in manifest] == [f"id{k}" for k in range(6)]
    for m in manifest:
        assert m["status"] == "done" and set(m["seconds"]) >= {"compose", "settle", "render", "noise", "fuse", "label", "write"}
        for f in m["files"].values():
            import hashlib

            assert hashlib.sha256((reference / f["path"]).read_bytes()).hexdigest() == f["sha256"]
    card = json.loads((reference / "dataset_card.json").read_text())
    assert card["scenes"] == {"train": 5, "val": 1, "test": 0, "failed": 0}
    assert card["objects"] == sum(m["objects"] for m in manifest)
    assert sum(card["class_histogram"]["objects"].values()) == card["objects"]
    assert card["points"] == sum(m["points"] for m in manifest)
    readme = (reference / "README.md").read_text()
    assert "| class | objects | share | target share | points |" in readme and "| mesh source | objects | licences |" in readme
    assert (reference / "failures.jsonl").read_text() == ""


def test_sigkill_half_way_then_rerun_is_byte_identical(tmp_path, reference):
    """Acceptance 1 (resume)."""
    out = tmp_path / "killed"
    proc = _cli(out, 6)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list(out.glob("sidecar/TO-vanilla/*/scene.json"))) < 2:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(out.glob("sidecar/TO-vanilla/*/scene.json")))
    assert 2 <= done < 6, done  # killed half-way
    rerun = _cli(out, 6)
    _, err = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, err
    assert _tree(out) == _tree(reference)
    assert not list(out.rglob("*.tmp*"))  # no temporary left behind


def test_two_workers_and_ray_write_the_same_bytes(tmp_path, reference):
    """Acceptance 1 (worker counts and Ray with 2 workers)."""
    two = tmp_path / "two"
    generate_dataset(two, 6, seed=5, cfg=_cfg(), progress=False, workers=2)
    assert _tree(two) == _tree(reference)
    pytest.importorskip("ray", reason="Ray is the `distributed` extra")
    ray_out = tmp_path / "ray"
    summary = generate_dataset(ray_out, 6, seed=5, cfg=_cfg(), progress=False, workers=2, ray=True)
    assert summary.written == 6
    assert _tree(ray_out) == _tree(reference)


def _cfg():
    from scene_gen.dataset.config import resolve_generate_config

    return resolve_generate_config("vanilla", None, TINY)


def _limit_file_size(limit: int):
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead of a signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def test_write_failure_stops_cleanly_and_the_rerun_completes(tmp_path, reference):
    """Acceptance 5: the OS refuses a write mid-run (file-size limit: the same EFBIG/ENOSPC path as a full disk)."""
    out = tmp_path / "full"
    sizes = sorted(p.stat().st_size for p in reference.glob("TO-vanilla/*/*.npz"))
    proc = _cli(out, 6, preexec=_limit_file_size(sizes[len(sizes) // 2]))  # some clouds fit, some do not
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "run stopped" in lines[0] and "rerun" in lines[0], err
    # no corrupt file: every cloud on disk is a complete copy of the reference's
    for p in out.glob("TO-vanilla/*/*.npz"):
        assert p.read_bytes() == (reference / p.relative_to(out)).read_bytes()
    assert not list(out.rglob("*.tmp*"))
    rerun = _cli(out, 6)
    _, err = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, err
    assert _tree(out) == _tree(reference)
