import argparse
import subprocess
import sys
import warnings

import numpy as np
import pytest
from loaders_testdata import build_dataset, scene_arrays

from loaders.cli import register_convert
from loaders.convert import convert_dataset, convert_scene, detect_format, load_scene
from loaders.label_maps import builtin_map
from loaders.ply import read_ply, read_scene_ply, write_ply
from loaders.pointcept import read_scene_folder
from loaders.toscene import ExtraKeyWarning, read_scene
from toolkit.errors import FormatError
from toolkit.io import npz_bytes, write_npz_atomic


def _same(a: dict, b: dict):
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k]), k  # bitwise for our data: no NaN is allowed in valid files


VARIANTS = [
    dict(),
    dict(xyz_dtype=np.float64, label_dtype=np.int64, color_dtype=np.float64),
    dict(xyz_dtype=np.float16, label_dtype=np.uint8, color_dtype=np.int32),
    dict(xyz_dtype=np.float32, label_dtype=np.float32, color_dtype=np.uint8),
]


@pytest.mark.parametrize("via", ["pointcept", "ply"])
@pytest.mark.parametrize("variant", range(len(VARIANTS)))
@pytest.mark.parametrize("compress", [False, True])
def test_scene_round_trip_is_bitwise(tmp_path, via, variant, compress):
    arrays = scene_arrays(n=3000, k=4, seed=variant, **VARIANTS[variant])
    if variant == 1:  # float64 coordinates that float32 cannot hold exactly
        arrays["xyz"] = arrays["xyz"] + 1e-9
        arrays["bbox"] = scene_arrays(n=3000, k=4, seed=variant, **VARIANTS[variant])["bbox"]
        arrays["color"] = arrays["color"] * 0.5 + 0.25  # non-integral float colours survive too
        arrays["normal"] = np.random.default_rng(0).normal(size=(3000, 3)).astype(np.float32)
    src = write_npz_atomic(tmp_path / "id7.npz", arrays, compress=compress)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtraKeyWarning)  # normal is a key the project writes: no warning
        mid = convert_scene(src, tmp_path / ("id7" if via == "pointcept" else "id7.ply"), to=via)
        back = convert_scene(mid, tmp_path / "back" / "id7.npz", to="toscene")
    with np.load(back, allow_pickle=False) as z:
        _same({k: z[k] for k in z.files}, arrays)
    assert back.read_bytes() == src.read_bytes()  # even the archive bytes
    if via == "pointcept":
        stored, meta = read_scene_folder(mid)
        expected = builtin_map("toscene52").encode(arrays["semantic_label"])  # the default label map
        assert stored["segment"].dtype == np.int32 and np.array_equal(stored["segment"], expected)
        assert stored["coord"].dtype == np.float32 and stored["color"].dtype == np.float32
        assert ("toscene_xyz" in stored) == (variant == 1)  # float64 finer than float32: exact copy kept aside
        assert meta["dtypes"]["xyz"] == arrays["xyz"].dtype.str and meta["label_map"]["name"] == "toscene52"
    else:
        elements, _ = read_ply(mid)
        v = elements["vertex"]
        assert {"x", "y", "z", "red", "green", "blue", "label", "instance"} <= set(v.dtype.names)
        assert np.array_equal(v["label"], arrays["semantic_label"])


def test_test_split_scene_round_trips(tmp_path):
    a = scene_arrays(n=200)
    arrays = {"xyz": a["xyz"], "color": a["color"]}
    src = write_npz_atomic(tmp_path / "id1.npz", arrays)
    for via in ("pointcept", "ply"):
        mid = convert_scene(src, tmp_path / via / ("id1.ply" if via == "ply" else "id1"), to=via)
        back = convert_scene(mid, tmp_path / via / "back.npz", to="toscene")
        assert back.read_bytes() == src.read_bytes()


@pytest.mark.parametrize("via", ["pointcept", "ply"])
def test_dataset_round_trip_keeps_splits_and_every_array(tmp_path, via):
    made = build_dataset(tmp_path / "src", folder="TO_Vanilla", per_split=2, n=800)
    r1 = convert_dataset(tmp_path / "src", tmp_path / "mid", to=via, progress=False)
    assert r1.source_format == "toscene" and r1.scenes == 6 and r1.copied_meta_files == 4
    assert detect_format(tmp_path / "mid") == via
    r2 = convert_dataset(tmp_path / "mid", tmp_path / "back", to="toscene", progress=False)
    assert r2.scenes == 6
    for paths in made.values():
        for p in paths:
            q = tmp_path / "back" / p.relative_to(tmp_path / "src")
            assert q.read_bytes() == p.read_bytes()
            _same(dict(read_scene(q).raw), dict(read_scene(p).raw))
    for lst in (tmp_path / "src" / "meta_data").rglob("*"):
        if lst.is_file():
            assert (tmp_path / "back" / lst.relative_to(tmp_path / "src")).read_bytes() == lst.read_bytes()


def test_unknown_source_format_and_bad_scene_are_clear(tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("x")
    with pytest.raises(FormatError, match="cannot tell the source format"):
        convert_dataset(tmp_path / "empty", tmp_path / "out", to="ply", progress=False)
    with pytest.raises(FormatError, match="unknown target format 'obj'"):
        convert_dataset(tmp_path / "empty", tmp_path / "out", to="obj")
    bad = scene_arrays(n=100)
    bad["semantic_label"][0] = 200
    (tmp_path / "ds" / "TO-crowd" / "train").mkdir(parents=True)
    write_npz_atomic(tmp_path / "ds" / "TO-crowd" / "train" / "id0.npz", bad)
    with pytest.raises(FormatError, match=r"id0.npz.*outside the taxonomy"):
        convert_dataset(tmp_path / "ds", tmp_path / "out2", to="pointcept", progress=False)
    assert not (tmp_path / "out2" / "TO-crowd" / "train" / "id0").exists()


def test_foreign_ply_and_pointcept_read_with_derived_boxes(tmp_path):
    a = scene_arrays(n=500, k=3)
    v = np.zeros(500, [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1"),
                       ("alpha", "u1"), ("label", "<u2"), ("instance", "<i4")])
    for i, c in enumerate("xyz"):
        v[c] = a["xyz"][:, i]
    for i, c in enumerate(("red", "green", "blue")):
        v[c] = a["color"][:, i]
    v["label"], v["instance"] = a["semantic_label"], a["instance_label"]
    faces = np.zeros(2, [("vertex_indices_count", "u1"), ("vertex_indices", "<i4", (3,))])
    faces["vertex_indices_count"] = 3
    write_ply(tmp_path / "scan.ply", {"vertex": v, "face": faces})
    elements, _ = read_ply(tmp_path / "scan.ply")
    assert elements["vertex"].shape == (500,)
    arrays, _ = read_scene_ply(tmp_path / "scan.ply")
    assert np.allclose(arrays["bbox"], a["bbox"], atol=1e-6)
    scene = load_scene(tmp_path / "scan.ply")
    assert scene.arrays["semantic_label"].dtype == np.int32


def test_corrupt_ply_is_a_format_error(tmp_path):
    src = write_npz_atomic(tmp_path / "id0.npz", scene_arrays(n=300))
    ply = convert_scene(src, tmp_path / "id0.ply", to="ply")
    data = ply.read_bytes()
    (tmp_path / "cut.ply").write_bytes(data[: len(data) - 100])
    with pytest.raises(FormatError, match="truncated"):
        read_scene_ply(tmp_path / "cut.ply")
    (tmp_path / "junk.ply").write_bytes(b"not a ply")
    with pytest.raises(FormatError, match="not a PLY file"):
        read_scene_ply(tmp_path / "junk.ply")


def test_cli_convert_registers_and_runs(tmp_path, capsys):
    build_dataset(tmp_path / "src", per_split=1, n=300, test_split=False)
    parser = argparse.ArgumentParser()
    register_convert(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["convert", str(tmp_path / "src"), str(tmp_path / "out"), "--to", "ply", "--no-progress"])
    assert args.func(args) == 0
    assert "converted 2 scene(s) toscene -> ply" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "out").rglob("*.ply")) == ["id0.ply", "id1.ply"]


def test_cli_error_is_one_line_exit_2(tmp_path):
    code = (
        "import sys, argparse; from toolkit.errors import ToolkitError; from loaders.cli import register_convert\n"
        "p = argparse.ArgumentParser(); register_convert(p.add_subparsers())\n"
        f"a = p.parse_args(['convert', {str(tmp_path / 'nothing')!r}, {str(tmp_path / 'o')!r}, '--to', 'ply'])\n"
        "try:\n    a.func(a)\nexcept ToolkitError as e:\n    print(e); sys.exit(2)\n"
        "print('torch' in sys.modules)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 2 and "no such file or folder" in res.stdout and len(res.stdout.splitlines()) == 1


def test_conversion_does_not_import_torch(tmp_path):
    src = write_npz_atomic(tmp_path / "id0.npz", scene_arrays(n=100))
    code = (f"import sys; from loaders.convert import convert_scene; convert_scene({str(src)!r}, {str(tmp_path / 'o.ply')!r}, 'ply');"
            "import loaders.label_maps, loaders.cli; print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def test_npz_bytes_helper_round_trip_reference():
    a = scene_arrays(n=10)
    assert npz_bytes(a) == npz_bytes(dict(a))


def test_dataset_root_side_folders_are_not_scenes(tmp_path):
    """A generated dataset has sidecar/ (scene contracts, GLBs) beside TO-vanilla/: convert must skip it."""
    from loaders.convert import convert_dataset
    from toolkit.io import write_npz_atomic

    root = tmp_path / "ds"
    xyz = np.zeros((4, 3), np.float32)
    arrays = {"xyz": xyz, "color": np.zeros((4, 3), np.uint8), "semantic_label": np.array([7, 7, 57, 57], np.int32),
              "instance_label": np.array([0, 0, 1, 1], np.int32), "bbox": np.array([[0, 0, 0, 0, 0, 0, 57]], np.float32)}
    (root / "TO-vanilla" / "train").mkdir(parents=True)
    write_npz_atomic(root / "TO-vanilla" / "train" / "id0.npz", arrays)
    (root / "sidecar" / "TO-vanilla" / "id0").mkdir(parents=True)
    write_npz_atomic(root / "sidecar" / "TO-vanilla" / "id0" / "scene.npz", {"__meta__": np.zeros(3, np.uint8)})
    result = convert_dataset(root, tmp_path / "pc", to="pointcept", progress=False)
    assert result.scenes == 1
    assert (tmp_path / "pc" / "TO-vanilla" / "train" / "id0").is_dir() and not (tmp_path / "pc" / "sidecar").exists()


def test_cli_parser_constants_match_the_converter_and_load_no_numpy():
    import loaders.cli as cli
    from loaders import convert, pointcept

    assert cli.FORMATS == convert.FORMATS and cli.DEFAULT_LABEL_MAP == pointcept.DEFAULT_LABEL_MAP
    assert cli.LABEL_MAP_CHOICES == pointcept.LABEL_MAP_CHOICES
    code = "import sys, loaders.cli; print('numpy' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.stdout.strip() == "False", res.stderr
