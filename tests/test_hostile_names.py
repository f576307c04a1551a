"""No command writes outside its output folder, whatever names its inputs carry (issue 21, acceptance 3).

Commands that build output names from input names: `convert` (tested for every target in
tests/loaders/test_reliability_loaders.py), `assets import` (tests/scene_gen/test_import_safety.py),
`segment` (one prediction per input scene, named after it) and `export --format mjcf` (mesh files named
after the scene's elements). Here: segment and export with the corpus of hostile names, through the CLI.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from loaders.names import unsafe_reason
from tests.loaders.loaders_testdata import scene_arrays
from toolkit.cli.main import main
from toolkit.io import write_npz_atomic

HOSTILE = ["..", "...", ".", "\n", "a\nb", os.fsdecode(b"\xff\xfe"), "\x1b[31mred", " ", "\u202egpj", "segment"]


def _snapshot(root: Path, skip: Path) -> set[str]:
    return {os.path.join(d, f) for d, ds, fs in os.walk(root) for f in fs + ds
            if not os.path.join(d, f).startswith(str(skip))}


def _all_inside_and_safe(out: Path) -> list[Path]:
    written = [Path(d) / f for d, _, fs in os.walk(out) for f in fs]
    real = os.path.realpath(out)
    assert written and all(os.path.realpath(w).startswith(real + os.sep) for w in written)
    for w in written:
        for part in w.relative_to(out).parts:
            assert unsafe_reason(part) is None, repr(part)
    return written


def test_segment_names_its_outputs_safely_inside_out(tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    for k, stem in enumerate(HOSTILE):
        write_npz_atomic(src / f"{stem}.npz", scene_arrays(n=400, k=2, seed=k))
    out = tmp_path / "deep" / "pred"
    out.parent.mkdir()
    before = _snapshot(tmp_path, out)
    code = main(["segment", "--model", "objects", str(src), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert _snapshot(tmp_path, out) == before  # nothing beside the output folder
    written = _all_inside_and_safe(out)
    record = json.loads((out / "segment.json").read_text())
    assert len([w for w in written if w.suffix == ".npz"]) == len(HOSTILE)  # one prediction per scene, none lost
    unsafe = [s for s in HOSTILE if unsafe_reason(s, ".npz") is not None]
    assert sorted(map(Path, record["renamed"])) == sorted(src / f"{s}.npz" for s in unsafe)
    assert all("written as" in line for line in err.strip().splitlines())  # --quiet still names the renames


@pytest.mark.parametrize("stem", ["..", "...", "a\nb", os.fsdecode(b"\xff"), "\x1b[0m"])
def test_export_mjcf_with_a_hostile_output_stem_stays_in_its_folder(small_dataset, tmp_path, capsys, stem):
    """The mesh folder is named after the XML's stem: a stem that cannot name it is refused before anything
    is written; any other lands inside the output folder."""
    out_dir = tmp_path / "x" / "out"
    out_dir.mkdir(parents=True)
    before = _snapshot(tmp_path, out_dir)
    code = main(["export", str(small_dataset / "id0"), "--out", str(out_dir / f"{stem}.xml"), "--format", "mjcf"])
    err = capsys.readouterr().err
    assert _snapshot(tmp_path, out_dir) == before
    if unsafe_reason(f"{stem}_assets") is None:
        assert code == 0, err
        files = _all_inside_and_safe(out_dir) if unsafe_reason(stem) is None else \
            [Path(d) / f for d, _, fs in os.walk(out_dir) for f in fs]
        assert any(f.suffix == ".obj" for f in files) and any(f.suffix == ".xml" for f in files)
        assert all(os.path.realpath(f).startswith(os.path.realpath(out_dir) + os.sep) for f in files)
    else:
        assert code == 2 and "mesh folder is named after its stem" in err and len(err.strip().splitlines()) == 1
        assert not any(out_dir.iterdir())
