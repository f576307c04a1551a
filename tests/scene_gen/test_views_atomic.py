"""Per-view outputs are atomic (issue 18, Done-when 4): a run killed while a view folder is being written
leaves nothing that resume trusts, and the rerun gives the bytes of an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.views import frames as frames_module
from scene_gen.views.writer import scene_views, write_scene_views

TINY = ("sensor.width=212", "sensor.height=120", "sensor.num_views=3", "physics.collision=convex",
        "output.write_gt_meshes=false", "output.views=[frames,bop,coco]")


def _cli(out: Path, n: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "toolkit", "generate", "--out", str(out), "--num-scenes", str(n),
                             "--seed", "3", "--quiet", *TINY], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _tree(root: Path) -> dict[str, bytes]:
    out = {}
    for p in sorted(root.rglob("*")):
        if not p.is_file() or p.name == "timing.json":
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


def test_killed_while_writing_views_then_rerun_is_byte_identical(tmp_path):
    ref = tmp_path / "ref"
    proc = _cli(ref, 3)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    out = tmp_path / "killed"
    proc = _cli(out, 3)
    deadline = time.monotonic() + 300
    caught = []
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            caught = [p for p in (out / "views").rglob("*.tmp-*") if p.is_dir()] if (out / "views").exists() else []
        except FileNotFoundError:  # a folder was renamed into place while the scan walked it: look again
            caught = []
        if caught and len(list(out.glob("sidecar/TO-vanilla/*/scene.json"))) >= 1:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    if not caught:
        pytest.fail("the run finished before a view folder was caught half-written")
    # the scene whose folder was half-written is not finished: resume will write it again
    scene_id = caught[0].name.split(".tmp-")[0]
    scene_id = scene_id if scene_id.startswith("id") else f"id{int(scene_id)}"
    assert not (out / "sidecar" / "TO-vanilla" / scene_id / "scene.json").exists()
    rerun = _cli(out, 3)
    _, err = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, err
    assert _tree(out) == _tree(ref)
    assert not list(out.rglob("*.tmp-*"))


def test_a_failed_write_leaves_no_view_folder(tmp_path, monkeypatch):
    """An error half-way through a frames folder: no final folder; the next write of the scene succeeds."""
    from scene_gen import api

    cfg = resolve_generate_config("vanilla", None, (*TINY[:4], "output.views=[frames]"))
    top = api.table(size=(0.8, 0.6), height=0.7)
    scene = api.compose(top, [api.Placed(api.asset("mug", seed=1, cfg=cfg))], seed=2, cfg=cfg, room=False, lights=False)
    scan = api.scan(scene, cfg, seed=2, keep_views=True)
    sv = scene_views(scene, scan.views, scan.clean_views, scan.cloud, cfg)
    calls = {"n": 0}
    real = frames_module.fast_png

    def failing(a):
        calls["n"] += 1
        if calls["n"] == 4:
            raise OSError(28, "No space left on device")
        return real(a)

    monkeypatch.setattr(frames_module, "fast_png", failing)
    side = tmp_path / "side"
    side.mkdir()
    with pytest.raises(OSError):
        write_scene_views(sv, scene, 0, "train", tmp_path, "TO-vanilla", side)
    final = tmp_path / "views" / "TO-vanilla" / "frames" / "train" / scene.scene_id
    assert not final.exists()
    monkeypatch.setattr(frames_module, "fast_png", real)
    files = write_scene_views(sv, scene, 0, "train", tmp_path, "TO-vanilla", side)
    assert final.is_dir() and not list(final.parent.glob("*.tmp-*"))
    assert all((tmp_path / rel).is_file() for rel in files.values())
