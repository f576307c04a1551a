"""Every command that takes a scene accepts the same forms: DIR/idN, a sidecar folder, its scene.npz,
a saved Scene file, a generated TO-Scene cloud (scene_gen.dataset.scene_ref)."""

from __future__ import annotations

import shutil

import pytest

from scene_gen.dataset.scene_ref import resolve_scene_ref
from toolkit.cli.main import main
from toolkit.contracts import Scene, load
from toolkit.errors import ConfigError, FormatError


def _forms(root):
    side = next(root.glob("sidecar/TO-*/id0"))
    cloud = next(root.glob("TO-*/*/id0.npz"))
    return {"DIR/idN": root / "id0", "DIR/N": root / "0", "sidecar": side, "scene.npz": side / "scene.npz",
            "scene.json": side / "scene.json", "cloud": cloud}


def test_every_form_names_the_same_files(small_dataset):
    forms = _forms(small_dataset)
    side, cloud = forms["sidecar"], forms["cloud"]
    for name, ref in forms.items():
        got = resolve_scene_ref(ref)
        assert (got.scene_id, got.sidecar, got.scene, got.cloud) == ("id0", side, side / "scene.npz", cloud), name
    via_option = resolve_scene_ref(small_dataset, scene="id0")
    assert via_option.scene == side / "scene.npz" and via_option.cloud == cloud


def test_a_saved_scene_file_and_a_lone_cloud(small_dataset, tmp_path):
    forms = _forms(small_dataset)
    saved = tmp_path / "mine.npz"
    shutil.copy(forms["scene.npz"], saved)
    got = resolve_scene_ref(saved)
    assert got.scene == saved and got.sidecar is None and got.cloud is None
    lone = tmp_path / "lone.npz"
    shutil.copy(forms["cloud"], lone)
    got = resolve_scene_ref(lone)
    assert got.scene is None and got.cloud == lone
    with pytest.raises(FormatError, match="needs the scene's meshes"):
        got.require_scene("export")


def test_wrong_references_name_what_exists(small_dataset):
    with pytest.raises(FormatError, match=r"no scene id77 .*scenes there: id0, id1"):
        resolve_scene_ref(small_dataset / "id77")
    with pytest.raises(ConfigError, match=r"is a dataset folder: name one scene, e\.g\. .*id0"):
        resolve_scene_ref(small_dataset)
    with pytest.raises(FormatError, match=r"no scene id0 in .*nope \(no such folder\)"):
        resolve_scene_ref(small_dataset / "nope" / "id0")


def test_export_view_and_grasp_take_dir_slash_id(small_dataset, tmp_path, capsys):
    """The forms a user types, through the real commands (export failed on DIR/idN before)."""
    expected = load(Scene, _forms(small_dataset)["scene.npz"])
    for k, ref in enumerate((small_dataset / "id0", _forms(small_dataset)["cloud"])):
        out = tmp_path / f"s{k}.glb"
        assert main(["export", str(ref), "--out", str(out)]) == 0, capsys.readouterr().err
        assert out.stat().st_size > 1000
    import trimesh

    glb = trimesh.load(tmp_path / "s0.glb")
    assert len(glb.geometry) >= len(expected.objects)
    assert main(["view", str(small_dataset / "id0"), "--no-views", "--save", str(tmp_path / "v.rrd")]) == 0
    assert (tmp_path / "v.rrd").stat().st_size > 0
    code = main(["grasp", "plan", "--scene", str(_forms(small_dataset)["cloud"]), "--out", str(tmp_path / "p.json"),
                 "--top", "1"])
    assert code == 0 and (tmp_path / "p.json").is_file()
