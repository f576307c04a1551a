import io
import time
import warnings
import zipfile

import numpy as np
import pytest
from loaders_testdata import scene_arrays

from loaders.toscene import ExtraKeyWarning, FormatWarning, SceneFormatError, read_scene
from toolkit.errors import FormatError
from toolkit.io import npz_bytes, write_npz_atomic


def _write(tmp_path, arrays, name="id0.npz", compress=False):
    return write_npz_atomic(tmp_path / name, arrays, compress=compress)


@pytest.mark.parametrize("xyz_dtype", [np.float16, np.float32, np.float64])
@pytest.mark.parametrize("label_dtype", [np.uint8, np.int16, np.uint32, np.int64, np.float32, np.float64])
def test_any_numeric_dtype_reads_to_canonical(tmp_path, xyz_dtype, label_dtype):
    arrays = scene_arrays(n=400, xyz_dtype=xyz_dtype, label_dtype=label_dtype, color_dtype=np.float64)
    if xyz_dtype == np.float16:  # boxes of the rounded coordinates
        arrays = scene_arrays(n=400, xyz_dtype=xyz_dtype, label_dtype=label_dtype, color_dtype=np.float64)
    scene = read_scene(_write(tmp_path, arrays, compress=label_dtype == np.float32), bbox_tolerance=0.01)
    assert scene.xyz.dtype == np.float32 and scene.color.dtype == np.uint8
    assert scene.semantic.dtype == np.int32 and scene.instance.dtype == np.int32 and scene.bbox.dtype == np.float32
    assert np.array_equal(scene.xyz, arrays["xyz"].astype(np.float32))
    assert np.array_equal(scene.semantic, arrays["semantic_label"].astype(np.int64))
    assert scene.dtypes["xyz"] == np.dtype(xyz_dtype).str and scene.dtypes["semantic_label"] == np.dtype(label_dtype).str
    for k, v in arrays.items():  # raw keeps the stored values and dtypes exactly
        assert scene.raw[k].dtype == v.dtype and np.array_equal(scene.raw[k], v)
    assert scene.compressed == (label_dtype == np.float32)
    assert not scene.xyz.flags.writeable


def test_test_split_file_has_no_labels(tmp_path):
    a = scene_arrays(n=100)
    scene = read_scene(_write(tmp_path, {"xyz": a["xyz"], "color": a["color"]}))
    assert scene.semantic is None and scene.instance is None and scene.bbox is None and not scene.has_labels


def test_extra_key_warns_by_default_and_fails_when_strict(tmp_path):
    a = scene_arrays(n=100)
    a["curvature"] = np.zeros(100, np.float32)
    p = _write(tmp_path, a)
    with pytest.warns(ExtraKeyWarning, match="curvature"):
        scene = read_scene(p)
    assert set(scene.extras) == {"curvature"}
    with pytest.raises(FormatError, match="unexpected extra key.*curvature"):
        read_scene(p, strict=True)


def test_keys_the_project_writes_read_without_warning_and_are_checked(tmp_path):
    """Issue 20: `fuse` writes `normal`; `convert` and `view` read it without an extra-key warning, an
    unknown key beside it still warns, a malformed known key is refused, and strict still refuses it."""
    a = scene_arrays(n=100)
    a["normal"] = np.tile(np.float32([0, 0, 1]), (100, 1))
    p = _write(tmp_path, a)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = read_scene(p)
    assert np.array_equal(scene.extras["normal"], a["normal"])
    with pytest.raises(FormatError, match="unexpected extra key.*normal"):
        read_scene(p, strict=True)
    a["other"] = np.zeros(100, np.int16)
    with pytest.warns(ExtraKeyWarning, match=r"\['other'\]"):
        read_scene(_write(tmp_path, a, "id2.npz"))
    for bad, match in [(np.zeros((100, 2), np.float32), r"'normal': expected shape \(100, 3\)"),
                       (np.zeros((100, 3), np.int32), "'normal': dtype int32, expected a floating-point"),
                       (np.full((100, 3), np.nan, np.float32), "'normal': contains NaN")]:
        b = scene_arrays(n=100)
        b["normal"] = bad
        with pytest.raises(FormatError, match=match):
            read_scene(_write(tmp_path, b, "id3.npz"))


def test_integer_typed_bbox_is_refused_naming_the_dtype(tmp_path):
    """Issue 21 finding 8: a bbox cast to uint8 truncates centres and extents to whole metres (every box
    degenerate) and passed with only a warning; it is refused, naming file, field and expected dtype."""
    a = scene_arrays(n=300, k=3)
    for dtype in (np.uint8, np.int32, np.int64):
        a["bbox"] = a["bbox"].astype(dtype)
        p = _write(tmp_path, a, f"id_{np.dtype(dtype).name}.npz")
        with pytest.raises(FormatError) as info:
            read_scene(p)
        msg = str(info.value)
        assert str(p) in msg and f"'bbox': dtype {np.dtype(dtype).name}, expected a floating-point dtype" in msg
    a["bbox"] = scene_arrays(n=300, k=3)["bbox"].astype(np.float64)  # float64 boxes stay fine
    assert read_scene(_write(tmp_path, a, "id_f8.npz")).bbox.dtype == np.float32
    a["bbox"] = np.zeros((0, 7), np.int64)  # no rows: nothing to misread
    a["instance_label"][:] = 0
    a["semantic_label"][:] = 7
    assert len(read_scene(_write(tmp_path, a, "id_empty.npz")).bbox) == 0


def test_degenerate_box_is_a_warning(tmp_path):
    a = scene_arrays(n=300)
    a["bbox"][1, 3:6] = 0.0
    with pytest.warns(FormatWarning, match="degenerate"):
        scene = read_scene(_write(tmp_path, a))
    assert scene.bbox.shape == a["bbox"].shape


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda a: a.pop("semantic_label"), "missing key 'semantic_label'"),
        (lambda a: a.pop("xyz"), "missing key 'xyz'"),
        (lambda a: a.__setitem__("color", a["color"][:-1]), "'color': expected shape"),
        (lambda a: a.__setitem__("xyz", a["xyz"][:, :2]), "'xyz': expected shape"),
        (lambda a: a["xyz"].__setitem__((3, 1), np.nan), "'xyz': contains NaN"),
        (lambda a: a["xyz"].__setitem__((3, 1), np.inf), "'xyz': contains NaN"),
        (lambda a: a.__setitem__("semantic_label", a["semantic_label"] + 0.5), "non-integral"),
        (lambda a: a["semantic_label"].__setitem__(0, 91), r"ids \[91\] outside the taxonomy"),
        (lambda a: a["semantic_label"].__setitem__(0, 255), "outside the taxonomy"),
        (lambda a: a.__setitem__("color", a["color"].astype(np.int32) + 300), "outside 0-255"),
        (lambda a: a.__setitem__("bbox", a["bbox"][:-1]), "rows but 5 boxed instances"),
        (lambda a: a.__setitem__("bbox", a["bbox"][::-1].copy()), "wrong order or class"),
        (lambda a: a["bbox"].__setitem__((0, 6), 42 if a["bbox"][0, 6] != 42 else 43), "wrong order or class"),
        (lambda a: a["bbox"].__setitem__((2, 0), a["bbox"][2, 0] + 0.2), "does not enclose"),
        (lambda a: a.__setitem__("bbox", a["bbox"][:, :6]), "'bbox': expected shape"),
    ],
)
def test_each_problem_has_a_clear_message(tmp_path, mutate, message):
    a = scene_arrays(n=500, label_dtype=np.float64 if "integral" in message else np.int32)
    mutate(a)
    p = _write(tmp_path, a)
    with pytest.raises(SceneFormatError, match=message) as info:
        read_scene(p)
    assert str(p) in str(info.value) and info.value.problems


def test_several_problems_are_all_reported(tmp_path):
    a = scene_arrays(n=100)
    a["xyz"][0, 0] = np.nan
    a["color"] = a["color"][:5]
    a.pop("bbox")
    with pytest.raises(SceneFormatError) as info:
        read_scene(_write(tmp_path, a))
    text = " | ".join(info.value.problems)
    assert len(info.value.problems) == 3 and "NaN" in text and "missing key 'bbox'" in text


# --------------------------------------------------------------------------- corrupted files

def _npy(arr, allow_pickle=False):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arr, allow_pickle=allow_pickle)
    return buf.getvalue()


def _zip(members):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def _huge_header(shape, dtype="<f4", payload=b"\0" * 64):
    header = {"descr": dtype, "fortran_order": False, "shape": shape}
    text = repr(header).encode("latin1")
    text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text + payload


def _corrupt(kind, rng, good_stored, good_deflated):
    a = scene_arrays(n=int(rng.integers(20, 200)), k=2, seed=int(rng.integers(1 << 30)))
    if kind == "truncated":
        data = good_stored if rng.random() < 0.5 else good_deflated
        return data[: int(rng.integers(0, len(data)))], ("zip", "truncated", "corrupt")
    if kind == "flipped":  # one flipped byte inside the member data: CRC or header catch it
        data = bytearray(good_stored)
        pos = int(rng.integers(100, len(data) - 400))
        data[pos] ^= 0xFF
        return bytes(data), None  # may still be valid if the flip hits padding
    if kind == "wrong_keys":
        k = list(a)
        a[f"junk{rng.integers(100)}"] = a.pop(k[int(rng.integers(len(k)))])
        return npz_bytes(a), ("missing key",)
    if kind == "wrong_shape":
        key = ["xyz", "color", "semantic_label", "instance_label", "bbox"][int(rng.integers(5))]
        a[key] = np.ascontiguousarray(a[key].reshape(-1)[: a[key].size - 1 - int(rng.integers(3))])
        return npz_bytes(a), ("shape", "rows")
    if kind == "nan":
        key = ["xyz", "bbox", "semantic_label"][int(rng.integers(3))]
        a[key] = a[key].astype(np.float32)
        a[key].reshape(-1)[int(rng.integers(a[key].size))] = [np.nan, np.inf, -np.inf][int(rng.integers(3))]
        return npz_bytes(a), ("NaN",)
    if kind == "pickled":
        members = {f"{k}.npy": _npy(v) for k, v in a.items()}
        key = ["xyz", "color", "bbox"][int(rng.integers(3))]
        members[f"{key}.npy"] = _npy(np.array([{"x": 1}, "os.system"], dtype=object), allow_pickle=True)
        return _zip(members), ("object",)
    if kind == "huge":
        members = {f"{k}.npy": _npy(v) for k, v in a.items()}
        shape = (int(rng.integers(10**8, 10**12)), 3)
        members["xyz.npy"] = _huge_header(shape)
        return _zip(members), ("exceeds the limit",)
    if kind == "bad_header":
        members = {f"{k}.npy": _npy(v) for k, v in a.items()}
        members["color.npy"] = [b"garbage", _huge_header((5, 3), "<c8"), _huge_header((-1, 3)),
                                _huge_header((4, 3), "[('a', '<f4')]"), _huge_header((3, 3), "<f4", b"\0")][
            int(rng.integers(5))]
        return _zip(members), ("color",)
    return rng.bytes(int(rng.integers(0, 3000))), ("zip",)  # random bytes


def test_a_thousand_corrupted_files_give_only_format_errors(tmp_path):
    rng = np.random.default_rng(1234)
    good = scene_arrays(n=300, k=3)
    good_stored, good_deflated = npz_bytes(good), npz_bytes(good, compress=True)
    kinds = ["truncated", "flipped", "wrong_keys", "wrong_shape", "nan", "pickled", "huge", "bad_header", "random"]
    start = time.perf_counter()
    counts = dict.fromkeys(kinds, 0)
    for i in range(1000):
        kind = kinds[i % len(kinds)]
        data, expect = _corrupt(kind, rng, good_stored, good_deflated)
        path = tmp_path / f"bad{i}.npz"
        path.write_bytes(data)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                read_scene(path)
            except FormatError as exc:
                msg = str(exc)
                assert str(path) in msg, msg
                if expect is not None:
                    assert any(e in msg for e in expect), (kind, msg)
                counts[kind] += 1
            else:
                assert expect is None, f"{kind}: corrupted file {i} was accepted"
        assert time.perf_counter() - t0 < 2.0, f"{kind} read took too long"
    assert time.perf_counter() - start < 60
    assert counts["flipped"] > 50  # CRC / header checks catch almost every flipped byte
    assert all(counts[k] >= 111 for k in kinds if k != "flipped"), counts


def test_huge_declared_shape_is_refused_without_allocating(tmp_path):
    members = {f"{k}.npy": _npy(v) for k, v in scene_arrays(n=50).items()}
    members["xyz.npy"] = _huge_header((2**40, 3), "<f8")
    p = tmp_path / "huge.npz"
    p.write_bytes(_zip(members))
    with pytest.raises(FormatError, match=r"xyz.*exceeds the limit"):
        read_scene(p)
    members["xyz.npy"] = _huge_header((1000, 3))  # within limit, but the member is too short
    p.write_bytes(_zip(members))
    with pytest.raises(FormatError, match=r"xyz.*truncated or corrupt"):
        read_scene(p)
