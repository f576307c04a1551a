"""Issue 21, findings 4 and 8 (builds 2 and 6): imports read only what they may, and refuse or flag bad meshes.

- a manifest names only files under SRC unless allow_outside (symlinks followed);
- an OBJ's material library or texture outside the mesh's folder is refused before it is read;
- a non-UTF-8 file name is skipped with its reason and the manifest of the rest is still written;
- a size far off the class prior is warned about, `units="auto"` picks the unit from the prior;
- degenerate meshes (flat, < 4 faces), OBJ index errors and absurd coordinates are refused with the right line.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from scene_gen.assets.importing import ImportSettings, MeshRejected, import_mesh
from scene_gen.assets.user_library import import_library
from toolkit.taxonomy import tabletop_class

MUG = tabletop_class("mug")


def _mug(path: Path, scale: float = 1.0) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.cylinder(radius=0.04 * scale, height=0.1 * scale, sections=24).export(path)
    return path


def _manifest(path: Path, rows: list[tuple[str, str]]) -> Path:
    path.write_text("path,class\n" + "".join(f"{p},{c}\n" for p, c in rows))
    return path


def _lib_manifest(lib: Path) -> dict:
    return json.loads((lib / "manifest.json").read_text())


# ------------------------------------------------------------------------------------- finding 4: paths


def test_manifest_names_only_files_under_src(tmp_path):
    src = tmp_path / "src"
    _mug(src / "mug" / "inside.stl")
    outside = _mug(tmp_path / "outside" / "x.stl")
    (src / "mug" / "link.stl").symlink_to(outside)  # a symlink inside SRC that leads out of it
    manifest = _manifest(tmp_path / "m.csv", [("mug/inside.stl", "mug"), ("../outside/x.stl", "mug"),
                                              (str(outside), "mug"), ("mug/link.stl", "mug")])
    summary = import_library(src, tmp_path / "lib", manifest=manifest, collision=None, progress=False)
    assert summary.imported == 1 and summary.by_class["mug"] == 1
    assert summary.reasons() == {"outside SRC": 3}
    for _, reason in summary.skipped:
        assert "outside" in reason and "--allow-outside" in reason and "\n" not in reason
    lib = _lib_manifest(tmp_path / "lib")
    assert [a["source"] for a in lib["assets"]] == ["mug/inside.stl"] and len(lib["skipped"]) == 3

    allowed = import_library(src, tmp_path / "lib2", manifest=manifest, collision=None, progress=False,
                             allow_outside=True)
    assert allowed.imported == 4 and not allowed.skipped


def _textured_obj(folder: Path, mtl_text: str | None = None) -> Path:
    """A textured box written by trimesh (OBJ + MTL + PNG in `folder`); `mtl_text` replaces the MTL."""
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=(0.08, 0.08, 0.1))
    uv = np.random.default_rng(0).uniform(0.2, 0.8, (len(box.vertices), 2))
    box.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.new("RGB", (8, 8), (200, 40, 30)))
    obj_text, files = trimesh.exchange.obj.export_obj(box, include_texture=True, return_texture=True,
                                                      mtl_name="box.mtl")
    (folder / "box.obj").write_text(obj_text)
    for name, data in files.items():
        (folder / name).write_bytes(data)
    if mtl_text is not None:
        (folder / "box.mtl").write_text(mtl_text)
    return folder / "box.obj"


def test_an_obj_material_library_outside_its_folder_is_refused(tmp_path):
    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "passwd.mtl").write_text("newmtl m\nKd 1 0 0\n")
    obj = tmp_path / "meshes" / "mug" / "evil.obj"
    obj.parent.mkdir(parents=True)
    obj.write_text("mtllib ../../secret/passwd.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                   "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    with pytest.raises(MeshRejected, match=r"material library '../../secret/passwd.mtl' is outside the mesh's folder"):
        import_mesh(obj, MUG.id, "m")
    absolute = obj.with_name("absolute.obj")
    absolute.write_text(obj.read_text().replace("../../secret/passwd.mtl", "/etc/passwd"))
    with pytest.raises(MeshRejected, match="'/etc/passwd' is outside the mesh's folder"):
        import_mesh(absolute, MUG.id, "m")


def test_a_texture_outside_the_mesh_folder_is_refused_and_one_inside_is_kept(tmp_path):
    good = _textured_obj(tmp_path / "good")
    asset, _ = import_mesh(good, MUG.id, "m")
    assert asset.texture is not None  # a texture beside the mesh still imports
    mtl = (tmp_path / "good" / "box.mtl").read_text()
    png = next(p.name for p in (tmp_path / "good").iterdir() if p.suffix == ".png")
    (tmp_path / "elsewhere.png").write_bytes((tmp_path / "good" / png).read_bytes())
    bad = _textured_obj(tmp_path / "bad", mtl.replace(png, "../elsewhere.png"))
    with pytest.raises(MeshRejected, match=r"texture '../elsewhere.png' is outside the mesh's folder"):
        import_mesh(bad, MUG.id, "m")


def test_a_non_utf8_file_name_is_skipped_and_the_rest_is_written(tmp_path):
    src = tmp_path / "src"
    _mug(src / "mug" / "good.stl")
    bad = Path(os.fsdecode(bytes(src / "mug") + b"/caf\xe9.stl"))
    _mug(bad)
    summary = import_library(src, tmp_path / "lib", layout="folders", collision=None, progress=False)
    assert summary.imported == 1
    assert summary.reasons() == {"file name is not valid UTF-8": 1}
    assert "caf\\xe9.stl" in summary.skipped[0][1]
    table = summary.table()
    table.encode("utf-8")  # printable: no lone surrogates reach the terminal
    assert "file name is not valid UTF-8" in table
    lib = _lib_manifest(tmp_path / "lib")
    assert [a["source"] for a in lib["assets"]] == ["mug/good.stl"]
    assert lib["skipped"] == [{"source": "mug/caf\\xe9.stl", "reason": summary.skipped[0][1]}]
    assert all((tmp_path / "lib" / a["file"]).is_file() for a in lib["assets"])


def test_cli_refuses_outside_files_unless_allowed(tmp_path):
    src = tmp_path / "src"
    _mug(src / "mug" / "a.stl")
    _mug(tmp_path / "other" / "b.stl")
    manifest = _manifest(tmp_path / "m.csv", [("mug/a.stl", "mug"), ("../other/b.stl", "mug")])
    base = [sys.executable, "-m", "toolkit", "assets", "import", str(src), "--manifest", str(manifest),
            "--collision", "none", "--no-progress"]  # --quiet would hide the summary read below
    res = subprocess.run([*base, "--out", str(tmp_path / "lib")], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "imported 1, skipped 1" in res.stdout and "outside SRC" in res.stdout
    res = subprocess.run([*base, "--out", str(tmp_path / "lib2"), "--allow-outside"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert "imported 2, skipped 0" in res.stdout


# ------------------------------------------------------------------------- finding 8: units, degenerate


def test_a_millimetre_mug_read_as_metres_is_warned_and_auto_picks_mm(tmp_path):
    path = _mug(tmp_path / "mug_mm.stl", scale=1000.0)  # 80 x 80 x 100 mm, no unit in the file
    asset, report = import_mesh(path, MUG.id, "m", ImportSettings(units="m"), prior=MUG.mean_size)
    assert asset.extents.max() > 50  # what --units m gives: a 100 m mug ...
    assert len(report.warnings) == 1 and "larger than its class prior" in report.warnings[0]  # ... but not silently
    asset, report = import_mesh(path, MUG.id, "m", ImportSettings(units="auto"), prior=MUG.mean_size)
    assert report.scale == pytest.approx(0.001) and report.warnings == ()
    np.testing.assert_allclose(sorted(asset.extents), [0.08, 0.08, 0.1], atol=1e-3)
    cm = _mug(tmp_path / "mug_cm.stl", scale=100.0)
    assert import_mesh(cm, MUG.id, "m", ImportSettings(units="auto"), prior=MUG.mean_size)[1].scale == pytest.approx(0.01)
    # a right-sized mug gets no warning
    assert import_mesh(_mug(tmp_path / "ok.stl"), MUG.id, "m", prior=MUG.mean_size)[1].warnings == ()


def test_the_units_warning_reaches_the_summary_and_the_manifest(tmp_path):
    src = tmp_path / "src"
    _mug(src / "mug" / "big.stl", scale=1000.0)
    summary = import_library(src, tmp_path / "lib", layout="folders", collision=None, progress=False)
    assert summary.imported == 1 and len(summary.warnings) == 1
    assert "warnings: 1" in summary.table() and "wrong --units?" in summary.table()
    record = _lib_manifest(tmp_path / "lib")["assets"][0]
    assert record["warnings"] == summary.warnings and record["warnings"][0].startswith("mug/big.stl: ")


def _obj(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


TETRA_V = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\n"


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (TETRA_V + "f 1 3 2\nf 1 2 4\nf 0 4 3\nf 2 3 4\n", "line 7: face index 0 (OBJ vertex indices start at 1)"),
        (TETRA_V + "f 1 3 2\nf 1 2 9\nf 1 4 3\nf 2 3 4\n", "line 6: face index 9 refers to a vertex that does not exist (the file has 4)"),
        (TETRA_V + "f -4 -2 -3\nf -4 -3 -7\n", "line 6: face index -7 reaches before the first vertex (only 4 defined above it)"),
        (TETRA_V + "f 1 3 x\n", "line 5: face index 'x' is not an integer"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "only 1 face(s): fewer than 4 cannot enclose an object"),
        ("v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nv 0 0 1e300\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n", "coordinates reach 1e+300"),
    ],
)
def test_obj_problems_are_reported_with_the_right_message(tmp_path, text, fragment):
    path = _obj(tmp_path / "m.obj", text)
    with pytest.raises(MeshRejected) as info:
        import_mesh(path, MUG.id, "m", prior=MUG.mean_size)
    assert fragment in str(info.value) and str(path) in str(info.value)


def test_valid_negative_obj_indices_still_import(tmp_path):
    path = _obj(tmp_path / "neg.obj", TETRA_V + "f -4 -2 -3\nf -4 -3 -1\nf -4 -1 -2\nf -3 -2 -1\n")
    asset, report = import_mesh(path, MUG.id, "m")
    assert len(asset.faces) == 4 and report.watertight


def test_a_flat_mesh_is_not_an_object(tmp_path):
    grid = np.stack(np.meshgrid(np.linspace(0, 0.2, 6), np.linspace(0, 0.2, 6), indexing="ij"), -1).reshape(-1, 2)
    v = np.column_stack([grid, np.zeros(len(grid))])
    faces = [(i * 6 + j, i * 6 + j + 1, (i + 1) * 6 + j) for i in range(5) for j in range(5)]
    faces += [(i * 6 + j + 1, (i + 1) * 6 + j + 1, (i + 1) * 6 + j) for i in range(5) for j in range(5)]
    path = tmp_path / "sheet.stl"
    trimesh.Trimesh(v, faces, process=False).export(path)
    with pytest.raises(MeshRejected, match="flat: 0 thick against 0.2 across"):
        import_mesh(path, MUG.id, "m")
