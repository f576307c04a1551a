"""Issue 20 Build 1 / Done-when 1: `tabletop convert` is all or nothing.

Through the CLI (a subprocess, as a user runs it): a dataset of 20 TO-Scene files laid out as TO-Scene ships
them (`TO-vanilla/{train,test}/id<N>.npz`, split lists and class means under `meta_data/`) with one bad file
exits 2 naming it and leaves no destination (nor an empty or temporary folder); `--skip-invalid` converts
the other 19 and reports the one. Several bad files are all named, grouped by reason; an existing destination
is left byte for byte as it was; a writer crash mid-run leaves nothing under the destination's name.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from loaders_testdata import build_dataset, scene_arrays

import loaders.convert as convert_mod
from loaders.convert import ConvertRefused, convert_dataset
from loaders.toscene import read_split_list
from toolkit.io import write_npz_atomic

ROOT = Path(__file__).resolve().parents[2]


def _tabletop(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    code = "import sys; from toolkit.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"})


def _snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path under `folder` (relative) -> its bytes (None for folders)."""
    out: dict[str, bytes | None] = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), folder)] = None
        for f in filenames:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, folder)] = Path(p).read_bytes()
    return out


def _dataset(root: Path) -> list[Path]:
    """20 scenes as TO-Scene ships them: 10 train, 10 test (xyz + color only), split lists, class means."""
    made = build_dataset(root, splits=("train",), per_split=10, n=300)
    files = made["train"] + made["test"]
    assert len(files) == 20 and (root / "meta_data" / "TO-vanilla" / "train.txt").is_file()
    return files


def lines_of(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _nan_scene(path: Path) -> None:
    a = scene_arrays(n=300, k=3, seed=99)
    a["xyz"][5] = np.nan
    write_npz_atomic(path, a)


def test_one_bad_file_among_20_refuses_everything_and_skip_invalid_converts_19(tmp_path):
    files = _dataset(tmp_path / "TO-Scene")
    bad = files[4]
    _nan_scene(bad)
    out = tmp_path / "out" / "pc"  # the parent does not exist either: a refused run must not leave it
    before = set(os.listdir(tmp_path))
    res = _tabletop("convert", str(tmp_path / "TO-Scene"), str(out), "--to", "pointcept", "--no-progress")
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "TO-vanilla/train/id4.npz" in res.stderr and "'xyz': contains NaN or inf" in res.stderr
    assert "1 of 20 scene file(s) invalid, nothing written" in res.stderr
    assert "--skip-invalid converts the other 19" in res.stderr
    assert set(os.listdir(tmp_path)) == before  # no destination, no parent, no temporary folder

    res = _tabletop("convert", str(tmp_path / "TO-Scene"), str(out), "--to", "pointcept", "--no-progress",
                    "--skip-invalid")
    assert res.returncode == 0, res.stderr
    scenes = sorted(p.parent.relative_to(out).as_posix() for p in out.rglob("coord.npy"))
    expected = sorted(f.relative_to(tmp_path / "TO-Scene").with_suffix("").as_posix() for f in files if f != bad)
    assert scenes == expected and len(scenes) == 19
    report = json.loads((out / "convert_report.json").read_text())
    assert report["converted"] == 19 and len(report["skipped"]) == 1
    assert report["skipped"][0]["path"] == "TO-vanilla/train/id4.npz" and "NaN" in report["skipped"][0]["reason"]
    meta_files = [f for f in (tmp_path / "TO-Scene" / "meta_data").rglob("*") if f.is_file()]
    assert report["label_map"] == "toscene52" and report["meta_data_files"] == len(meta_files) == 3
    assert "id4" in lines_of(tmp_path / "TO-Scene" / "meta_data" / "TO-vanilla" / "train.txt")[4]
    assert "converted 19 scene(s)" in res.stdout and str(out / "convert_report.json") in res.stdout
    assert "skipped TO-Scene" in res.stdout or "id4.npz" in res.stdout
    assert not [p for p in out.parent.iterdir() if ".tmp-" in p.name]
    # meta_data is copied byte for byte, except that the train list loses the skipped scene's line
    train_list = tmp_path / "TO-Scene" / "meta_data" / "TO-vanilla" / "train.txt"
    for f in (tmp_path / "TO-Scene" / "meta_data").rglob("*"):
        if f.is_file() and f != train_list:
            assert (out / f.relative_to(tmp_path / "TO-Scene")).read_bytes() == f.read_bytes()
    lines = train_list.read_text().splitlines()
    assert report["split_lines_dropped"] == [{"list": "meta_data/TO-vanilla/train.txt", "line": lines[4]}]
    copied = (out / "meta_data" / "TO-vanilla" / "train.txt").read_text().splitlines()
    assert copied == lines[:4] + lines[5:]


def test_every_bad_file_is_named_grouped_by_reason(tmp_path):
    files = _dataset(tmp_path / "ds")
    for f in (files[1], files[7]):
        _nan_scene(f)
    files[12].write_bytes(b"not a zip at all")
    res = _tabletop("convert", str(tmp_path / "ds"), str(tmp_path / "ply"), "--to", "ply", "--no-progress")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    lines = res.stderr.strip().splitlines()
    assert "3 of 20 scene file(s) invalid, nothing written" in lines[0]
    groups = [ln for ln in lines[1:] if ln.startswith("  ") and not ln.startswith("    ")]
    assert len(groups) == 2, lines  # NaN coordinates, not a zip archive
    nan_group = next(i for i, ln in enumerate(lines) if ln.startswith("  'xyz': contains NaN"))
    assert "(2 file(s))" in lines[nan_group]
    assert {lines[nan_group + 1].split(":")[0].strip(), lines[nan_group + 2].split(":")[0].strip()} == {
        "TO-vanilla/train/id1.npz", "TO-vanilla/train/id7.npz"}
    assert any("TO-vanilla/test/id12.npz" in ln and "zip" in ln for ln in lines)
    assert not (tmp_path / "ply").exists() and not list(tmp_path.glob("ply.tmp-*"))
    # the API error carries the same list
    with pytest.raises(ConvertRefused) as info:
        convert_dataset(tmp_path / "ds", tmp_path / "ply", to="ply", progress=False)
    assert sorted(i.path.name for i in info.value.invalid) == ["id1.npz", "id12.npz", "id7.npz"]
    assert all(name in str(info.value) for name in ("id1.npz", "id7.npz", "id12.npz"))


def test_existing_destination_is_left_exactly_as_it_was(tmp_path):
    files = _dataset(tmp_path / "ds")
    dst = tmp_path / "dst"
    convert_dataset(tmp_path / "ds", dst, to="pointcept", progress=False)
    (dst / "notes.txt").write_text("mine")
    before = _snapshot(dst)
    _nan_scene(files[15])
    with pytest.raises(ConvertRefused):
        convert_dataset(tmp_path / "ds", dst, to="pointcept", progress=False, label_map="raw")
    assert _snapshot(dst) == before
    assert sorted(os.listdir(tmp_path)) == ["ds", "dst"]
    # with --skip-invalid the valid scenes are rewritten in place (label map raw now), the rest kept
    result = convert_dataset(tmp_path / "ds", dst, to="pointcept", progress=False, label_map="raw",
                             skip_invalid=True)
    assert result.scenes == 19 and (dst / "notes.txt").read_text() == "mine"
    meta = json.loads((dst / "TO-vanilla" / "train" / "id0" / "meta.json").read_text())
    assert meta["label_map"]["name"] == "raw"
    old = json.loads((dst / "TO-vanilla" / "test" / "id15" / "meta.json").read_text())
    assert old["label_map"]["name"] == "toscene52"  # the skipped scene's earlier output is untouched
    assert sorted(os.listdir(tmp_path)) == ["ds", "dst"]


def test_a_writer_crash_leaves_nothing_under_the_destination_name(tmp_path, monkeypatch):
    _dataset(tmp_path / "ds")
    real = convert_mod.save_scene
    calls = []

    def crash_on_the_seventh(scene, path, fmt, label_map=None):
        calls.append(path)
        if len(calls) == 7:
            raise OSError(28, "No space left on device")
        return real(scene, path, fmt, label_map)

    monkeypatch.setattr(convert_mod, "save_scene", crash_on_the_seventh)
    with pytest.raises(OSError):
        convert_dataset(tmp_path / "ds", tmp_path / "out" / "dst", to="toscene", progress=False)
    assert len(calls) == 7 and sorted(os.listdir(tmp_path)) == ["ds"]


def test_skip_invalid_toscene_output_keeps_working_split_lists(tmp_path):
    files = _dataset(tmp_path / "ds")
    _nan_scene(files[2])
    result = convert_dataset(tmp_path / "ds", tmp_path / "copy", to="toscene", progress=False, skip_invalid=True)
    assert result.scenes == 19 and [i.path for i in result.skipped] == [files[2]]
    listed = read_split_list(tmp_path / "copy" / "meta_data" / "TO-vanilla" / "train.txt")
    assert [p.name for p in listed] == [f.name for f in files[:10] if f != files[2]]
    for f in files:
        out = tmp_path / "copy" / f.relative_to(tmp_path / "ds")
        assert out.exists() == (f != files[2]) and (f == files[2] or out.read_bytes() == f.read_bytes())


def test_all_invalid_with_skip_invalid_is_refused_and_a_single_scene_is_checked_first(tmp_path):
    root = tmp_path / "ds" / "TO-vanilla" / "train"
    root.mkdir(parents=True)
    _nan_scene(root / "id0.npz")
    _nan_scene(root / "id1.npz")
    with pytest.raises(ConvertRefused, match="2 of 2 scene file"):
        convert_dataset(tmp_path / "ds", tmp_path / "out", to="ply", progress=False, skip_invalid=True)
    res = _tabletop("convert", str(root / "id0.npz"), str(tmp_path / "one" / "x"), "--to", "pointcept")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "NaN" in res.stderr
    assert sorted(os.listdir(tmp_path)) == ["ds"]


def test_progress_policy_flags(tmp_path):
    _dataset(tmp_path / "ds")
    res = _tabletop("convert", str(tmp_path / "ds"), str(tmp_path / "a"), "--to", "ply", "--progress", "lines")
    assert res.returncode == 0 and "\r" not in res.stderr  # plain lines off a terminal, no bar frames
    assert "convert toscene -> ply: 20/20 scene (100 %), done in" in res.stderr
    res = _tabletop("convert", str(tmp_path / "ds"), str(tmp_path / "b"), "--to", "ply")
    assert res.returncode == 0 and "\r" not in res.stderr  # auto, stderr not a terminal -> lines
    res = _tabletop("convert", str(tmp_path / "ds"), str(tmp_path / "c"), "--to", "ply", "--quiet")
    assert res.returncode == 0 and res.stdout == "" and res.stderr == ""
    res = _tabletop("convert", str(tmp_path / "ds"), str(tmp_path / "d"), "--to", "ply", "--no-progress")
    assert res.returncode == 0 and res.stderr == "" and "converted 20 scene(s)" in res.stdout
    assert len(read_split_list(tmp_path / "ds" / "meta_data" / "TO-vanilla" / "train.txt")) == 10
    assert (tmp_path / "d" / "meta_data" / "TO-vanilla" / "train.txt").read_bytes() == (
        tmp_path / "ds" / "meta_data" / "TO-vanilla" / "train.txt").read_bytes()


def test_stale_staging_of_a_dead_run_is_removed_and_never_read_as_data(tmp_path):
    plain = tmp_path / "plain"  # no TO-<variant> layout: every folder below is searched for scenes
    plain.mkdir()
    for i in range(5):
        write_npz_atomic(plain / f"id{i}.npz", scene_arrays(n=200, seed=i))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = plain / f"out.tmp-{int(dead.stdout)}"  # a crashed run's staging (its process is gone)
    stale.mkdir()
    write_npz_atomic(stale / "id99.npz", scene_arrays(n=200, seed=99))
    result = convert_dataset(plain, plain / "out", to="ply", progress=False)
    assert result.scenes == 5 and sorted(p.name for p in (plain / "out").iterdir()) == [f"id{i}.ply" for i in range(5)]
    assert not stale.exists() and sorted(p.name for p in plain.iterdir()) == [f"id{i}.npz" for i in range(5)] + ["out"]
