"""Issue 21 (loaders half): inputs that used to crash `convert`, write outside DST or blow up memory.

Finding 1: a source that is neither a regular file nor a folder; Finding 2: extra keys that are not
safe PLY property names; Finding 3: scene names that escape DST; Finding 6: small compressed files
that expand without bound.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import tracemalloc
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from loaders_testdata import scene_arrays

from loaders.convert import NameWarning, convert_dataset, load_scene, plan_outputs, target_path
from loaders.names import NameAllocator, check_inside, unsafe_reason
from loaders.ply import BUILTIN_COLUMNS, PlyNameWarning, read_ply, read_scene_ply, write_ply, write_scene_ply
from loaders.pointcept import read_scene_folder, scene_arrays_from_folder, write_scene_folder
from loaders.settings import ReadLimits
from loaders.toscene import read_scene
from loaders.toscene.npz import read_npz_members
from toolkit.errors import FormatError, OutputError, ToolkitError
from toolkit.io import npz_bytes, write_npz_atomic

ROOT = Path(__file__).resolve().parents[2]


def _tabletop(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    code = "import sys; from toolkit.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"})


def _same(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k]), k


# ------------------------------------------------------------------ Finding 1: not a file or folder

@pytest.mark.parametrize("kind", ["dev_zero_symlink", "fifo", "fifo_with_from"])
def test_convert_of_a_device_or_fifo_is_one_line_exit_2(tmp_path, kind):
    src = tmp_path / ("zero.npz" if kind == "dev_zero_symlink" else "pipe")
    if kind == "dev_zero_symlink":
        src.symlink_to("/dev/zero")
    else:
        os.mkfifo(src)
    extra = ["--from", "toscene"] if kind == "fifo_with_from" else []
    res = _tabletop("convert", str(src), str(tmp_path / "out"), "--to", "ply", *extra, timeout=60)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert str(src) in lines[0] and "not a regular file or folder" in lines[0]
    assert ("a device" if kind == "dev_zero_symlink" else "a FIFO") in lines[0]
    assert not (tmp_path / "out").exists()


def test_fifo_scene_inside_a_dataset_is_refused_without_hanging(tmp_path):
    root = tmp_path / "ds" / "TO-vanilla" / "train"
    root.mkdir(parents=True)
    write_npz_atomic(root / "id0.npz", scene_arrays(n=100))
    os.mkfifo(root / "id1.npz")  # opening it would block forever
    res = _tabletop("convert", str(tmp_path / "ds"), str(tmp_path / "out"), "--to", "pointcept", "--no-progress",
                    timeout=60)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "id1.npz" in res.stderr and "a FIFO" in res.stderr
    with pytest.raises(FormatError, match="FIFO"):
        read_scene(root / "id1.npz")
    with pytest.raises(FormatError, match="not a regular file"):
        read_ply(root / "id1.npz")


# ------------------------------------------------------------------ Finding 2: PLY property names

HOSTILE_KEYS = [*BUILTIN_COLUMNS, "", " ", "a b", "a\tb", "a\nb", "a\rb", "\x00", "\x7f", "end_header", "comment",
                "property", "é", "日本語", "\u202e", "extra_label", "extra_x", "a" * 64, "b" * 65, "c" * 300, "-",
                "x_count", "../evil", "normal"]


@pytest.mark.parametrize("key", HOSTILE_KEYS, ids=[repr(k)[:20] for k in HOSTILE_KEYS])
def test_hostile_extra_key_writes_a_ply_that_reads_back(tmp_path, key):
    a = scene_arrays(n=300, k=3)
    a[key] = np.arange(300, dtype=np.int16) - 7
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = write_scene_ply(tmp_path / "s.ply", a)
    renamed = [w for w in caught if issubclass(w.category, PlyNameWarning)]
    keeps = key not in BUILTIN_COLUMNS and re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}", key) is not None
    assert bool(renamed) != keeps, [str(w.message) for w in caught]
    elements, _ = read_ply(p)  # the project's own reader parses it
    names = elements["vertex"].dtype.names
    assert len(set(names)) == len(names) and all(n.isascii() and n and " " not in n for n in names)
    back, _ = read_scene_ply(p)
    _same(back, a)


def test_all_hostile_keys_at_once_and_collisions_get_unique_names(tmp_path):
    a = scene_arrays(n=200, k=2)
    for j, key in enumerate(HOSTILE_KEYS):
        a[key] = np.full(200, j, np.float32)
    a["normal"] = np.ones((200, 3), np.float32)  # the (N, 3) normal keeps nx ny nz
    a["pair"] = np.arange(400, dtype=np.int64).reshape(200, 2) + (1 << 40)  # 2 columns, beyond 32 bits
    with pytest.warns(PlyNameWarning):
        p = write_scene_ply(tmp_path / "all.ply", a)
    elements, comments = read_ply(p)
    v = elements["vertex"]
    assert {"nx", "ny", "nz", "label", "instance", "extra_label", "extra_label_2"} <= set(v.dtype.names)
    assert np.all(v["label"] == a["semantic_label"]) and np.all(v["extra_label"] == a["extra_label"])
    back, _ = read_scene_ply(p)
    _same(back, a)


def test_ply_header_that_no_reader_could_read_is_refused(tmp_path):
    a = scene_arrays(n=20, k=1)
    for j in range(2000):
        a[f"key_with_a_long_name_{j:05d}_padding_padding"] = np.zeros(20, np.uint8)
    with pytest.raises(FormatError, match=r"PLY header would be \d+ bytes"):
        write_scene_ply(tmp_path / "big.ply", a)
    assert not list(tmp_path.iterdir())  # nothing written
    with pytest.raises(FormatError, match="not one ASCII token"):
        write_ply(tmp_path / "x.ply", {"vertex": np.zeros(2, [("a b", "<f4")])})
    with pytest.raises(FormatError, match="one ASCII line"):
        write_ply(tmp_path / "x.ply", {"vertex": np.zeros(2, [("a", "<f4")])}, comments=("a\nend_header",))


@pytest.mark.parametrize("key", ["coord", "segment", "meta", "", "..", "a/b", "a\nb", "bbox", "é"])
def test_hostile_extra_key_round_trips_through_pointcept(tmp_path, key):
    a = scene_arrays(n=150, k=2)
    if key == "bbox":
        a = {"xyz": a["xyz"], "color": a["color"], "segment": np.arange(150, dtype=np.int32)}
        key = "segment"
    a[key] = np.arange(150, dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        folder = write_scene_folder(tmp_path / "scene", a)
        back, _ = scene_arrays_from_folder(folder)
    assert sorted(p.parent for p in folder.rglob("*")) == [folder] * len(list(folder.rglob("*")))
    _same(back, a)
    stored, _ = read_scene_folder(folder)
    assert np.array_equal(stored["coord"], a["xyz"])  # an extra 'coord' never replaces the coordinates


# ------------------------------------------------------------------ Finding 3: names that escape DST

HOSTILE_STEMS = ["..", "...", ".", "\n", "a\nb", os.fsdecode(b"\xff\xfe"), "\x1b[31mred", " ", "a_b", "\u202egpj"]


def _snapshot(root: Path, skip: Path) -> set[str]:
    return {os.path.join(d, f) for d, ds, fs in os.walk(root) for f in fs + ds
            if not os.path.join(d, f).startswith(str(skip))}


@pytest.mark.parametrize("to", ["pointcept", "ply", "toscene"])
def test_hostile_scene_and_folder_names_never_write_outside_dst(tmp_path, to):
    src = tmp_path / "src"
    train = src / "TO-vanilla" / "train"
    odd_dir = src / "TO-vanilla" / os.fsdecode(b"bad\xffsplit\n")
    for folder in (train, odd_dir):
        folder.mkdir(parents=True)
    arrays = {}
    for j, stem in enumerate(HOSTILE_STEMS):
        arrays[stem] = scene_arrays(n=80 + j, k=1, seed=j)
        write_npz_atomic(train / f"{stem}.npz", arrays[stem])
    write_npz_atomic(odd_dir / "...npz", arrays[".."])
    (src / "meta_data").mkdir()
    (src / "meta_data" / "..txt").write_text("x")  # a meta file named '..' + '.txt' stays a plain file
    fmt_src = src
    if to == "toscene":  # Pointcept folders with hostile names as the source
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            convert_dataset(src, tmp_path / "pc", to="pointcept", progress=False)
        fmt_src = tmp_path / "pc"
        folders = sorted((fmt_src / "TO-vanilla" / "train").iterdir())
        for folder, name in zip(folders, ["\n", "a\tb", os.fsdecode(b"\xfe"), "\x1b[0m"], strict=False):
            folder.rename(folder.with_name(name))  # hostile Pointcept folder names
    dst = tmp_path / "deep" / "er" / "dst"
    dst.parent.mkdir(parents=True)
    before = _snapshot(tmp_path, dst)
    with pytest.warns(NameWarning):
        result = convert_dataset(fmt_src, dst, to=to, progress=False)
    assert _snapshot(tmp_path, dst) == before  # nothing written beside DST
    real_dst = os.path.realpath(dst)
    written = [os.path.join(d, f) for d, _, fs in os.walk(dst) for f in fs]
    assert written and all(os.path.realpath(w).startswith(real_dst + os.sep) for w in written)
    for w in written:  # every output name is printable UTF-8 without separators or control characters
        for part in Path(w).relative_to(dst).parts:
            assert unsafe_reason(part) is None, part
    assert result.scenes == len(HOSTILE_STEMS) + 1 and result.renamed
    # every scene came through, unchanged
    back = {}
    for w in written:
        if to == "toscene" and w.endswith(".npz"):
            back[w] = read_scene(w).raw
        elif to == "ply" and w.endswith(".ply"):
            back[w], _ = read_scene_ply(w)
        elif to == "pointcept" and w.endswith("meta.json"):
            back[w], _ = scene_arrays_from_folder(Path(w).parent)
    assert len(back) == len(HOSTILE_STEMS) + 1
    by_n = {len(v["xyz"]): v for v in back.values()}  # the scenes differ in size
    for a in arrays.values():
        _same(by_n[len(a["xyz"])], a)


def test_output_name_helpers_refuse_or_rename_every_hostile_name(tmp_path):
    for name in ["..", ".", "", "a/b", "/abs/path", "\n", os.fsdecode(b"\xff"), "x" * 300, "a\\b"]:
        assert unsafe_reason(name) is not None, name
        with pytest.raises(FormatError):
            target_path(tmp_path, name, "ply")
    assert unsafe_reason("...") is None and unsafe_reason("id0") is None and unsafe_reason("é") is None
    namer = NameAllocator()
    assert namer.reserve("f", "a_b")
    got = {namer.allocate("f", n) for n in ["a/b", "a\nb", "a\tb"]}
    assert got == {"a_b_2", "a_b_3", "a_b_4"}
    items = [(tmp_path / "s" / "x.npz", name, ".npz") for name in ["..", "/abs", "a/b", "\n", ".", "...."]]
    out, renamed = plan_outputs(tmp_path / "s", tmp_path / "d", items)
    assert all(os.path.realpath(p).startswith(str(tmp_path / "d") + os.sep) for p in out.values())
    assert len(renamed) == 5  # "...." is a safe name
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "link").symlink_to(tmp_path)
    with pytest.raises(OutputError, match="outside the output folder"):
        check_inside(tmp_path / "d", tmp_path / "d" / "link" / "x.npz")


def test_symlink_inside_dst_cannot_redirect_a_write(tmp_path):
    src = tmp_path / "src" / "TO-vanilla" / "train"
    src.mkdir(parents=True)
    write_npz_atomic(src / "id0.npz", scene_arrays(n=60, k=1))
    (tmp_path / "outside").mkdir()
    (tmp_path / "dst").mkdir()
    (tmp_path / "dst" / "TO-vanilla").symlink_to(tmp_path / "outside")
    with pytest.raises(OutputError, match="outside the output folder"):
        convert_dataset(tmp_path / "src", tmp_path / "dst", to="ply", progress=False)
    assert not list((tmp_path / "outside").rglob("*"))


def test_cli_prints_hostile_destination_and_renames_on_one_line(tmp_path):
    src = tmp_path / "src" / "TO-vanilla" / "train"
    src.mkdir(parents=True)
    write_npz_atomic(src / "...npz", scene_arrays(n=60, k=1))
    dst = tmp_path / os.fsdecode(b"out\xff")
    res = _tabletop("convert", str(tmp_path / "src"), os.fsencode(dst).decode("utf-8", "surrogateescape"),
                    "--to", "pointcept", "--no-progress")
    assert res.returncode == 0, res.stderr
    assert "1 unsafe name(s) renamed" in res.stdout and len(res.stdout.strip().splitlines()) == 1
    assert (dst / "TO-vanilla" / "train" / "__" / "meta.json").is_file()
    assert not (tmp_path / "src" / "TO-vanilla" / "coord.npy").exists()


# ------------------------------------------------------------------ Finding 6: unbounded expansion

def _bomb(path: Path, key: str, shape: tuple[int, ...], others: dict, level: int = 6) -> Path:
    """An .npz whose member `key` is np.zeros(shape, float64), deflated while streaming (low memory)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=level) as zf:
        for k, v in others.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, v)
            zf.writestr(f"{k}.npy", buf.getvalue())
        with zf.open(f"{key}.npy", "w", force_zip64=True) as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})
            zero, left = bytes(8 << 20), int(np.prod(shape)) * 8
            while left:
                f.write(zero[: min(left, len(zero))])
                left -= min(left, len(zero))
    return path


def _peak_of(fn) -> int:
    tracemalloc.start()
    try:
        fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize("key", ["xyz", "semantic_label", "normal"])
def test_compressed_zeros_are_refused_before_expanding(tmp_path, key):
    a = scene_arrays(n=100, k=1)
    others = {k: v for k, v in a.items() if k != key}
    shape = (5_000_000, 3) if key != "semantic_label" else (15_000_000,)
    p = _bomb(tmp_path / "bomb.npz", key, shape, others)
    assert p.stat().st_size < 400_000  # ~120 MB of data in a few hundred KB

    def read():
        with pytest.raises(FormatError) as info:
            read_scene(p)
        msg = str(info.value)
        assert str(p) in msg and f"member {key!r}" in msg and "ReadLimits.max_ratio=100" in msg, msg
        assert "\n" not in msg

    assert _peak_of(read) < 8 * 2**20  # never decompressed


def test_budget_limits_are_settings_and_name_member_and_limit(tmp_path):
    a = scene_arrays(n=2000, k=3)
    p = write_npz_atomic(tmp_path / "id0.npz", a)
    assert read_scene(p).num_points == 2000  # the defaults accept it
    with pytest.raises(FormatError, match=r"ReadLimits.max_total_bytes=10000"):
        read_scene(p, limits=ReadLimits(max_total_bytes=10_000))
    with pytest.raises(FormatError, match=r"member 'xyz': declares 2000 points.*ReadLimits.max_points=1000"):
        read_scene(p, limits=ReadLimits(max_points=1000))
    with pytest.raises(FormatError, match=r"member 'xyz': expands .*ReadLimits.max_ratio=1"):
        read_scene(write_npz_atomic(tmp_path / "c.npz", a, compress=True),
                   limits=ReadLimits(max_ratio=1.0, ratio_floor_bytes=0))
    many = dict(a)
    for j in range(40):
        many[f"k{j}"] = np.zeros(2000, np.uint8)
    with pytest.raises(FormatError, match=r"40 extra keys.*ReadLimits.max_extra_keys=32"):
        read_scene(write_npz_atomic(tmp_path / "many.npz", many))
    big = dict(a, weights=np.zeros((2000, 16), np.float64))
    with pytest.raises(FormatError, match=r"extra keys declare 256000 bytes.*ReadLimits.max_extra_bytes=1000"):
        read_scene(write_npz_atomic(tmp_path / "big.npz", big), limits=ReadLimits(max_extra_bytes=1000))
    with pytest.raises(ValueError, match="max_ratio"):
        ReadLimits(max_ratio=0)


def test_two_thousand_full_length_extra_keys_are_refused_without_reading(tmp_path):
    n = 20_000
    a = scene_arrays(n=n, k=2)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for k, v in a.items():
            zf.writestr(f"{k}.npy", npz_member(v))
        zero_member = npz_member(np.zeros(n, np.int64))
        for j in range(2000):
            zf.writestr(f"extra{j}.npy", zero_member)
    p = tmp_path / "keys.npz"
    p.write_bytes(buf.getvalue())

    def read():
        with pytest.raises(FormatError, match=r"2005 members.*ReadLimits.max_members=64"):
            read_scene(p)

    assert _peak_of(read) < 16 * 2**20  # 2000 x 160 KB would be 320 MB


def npz_member(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arr)
    return buf.getvalue()


def test_only_the_requested_members_are_decompressed(tmp_path):
    a = scene_arrays(n=500, k=2)
    a["big_extra"] = np.random.default_rng(0).random((500_000, 4))  # 16 MB, stored
    p = write_npz_atomic(tmp_path / "id0.npz", a)
    peak = _peak_of(lambda: read_npz_members(p, keys=("xyz", "color")))
    contents = read_npz_members(p, keys=("xyz", "color"))
    assert list(contents.arrays) == ["xyz", "color"] and not contents.problems
    assert peak < 2 * 2**20


@pytest.mark.slow
def test_the_issue_bomb_fifty_million_float64_points_converts_in_little_memory(tmp_path):
    """The issue's file: 50 M float64 points of zeros in about 1.2 MB (took 6.7 GB to convert)."""
    a = scene_arrays(n=100, k=1)
    p = _bomb(tmp_path / "id0.npz", "xyz", (50_000_000, 3), {k: v for k, v in a.items() if k != "xyz"})
    assert p.stat().st_size < 2_000_000
    # the convert command alone (the full CLI also registers commands that import torch, ~290 MB); peak RSS
    # from VmHWM, which starts afresh at exec (ru_maxrss may carry the forking parent's RSS)
    code = ("import argparse, resource, sys\nfrom loaders.cli import register_convert\n"
            "from toolkit.errors import ToolkitError\n"
            "p = argparse.ArgumentParser(); register_convert(p.add_subparsers())\n"
            "a = p.parse_args(sys.argv[1:])\ntry:\n    rc = a.func(a)\n"
            "except ToolkitError as e:\n    print(e, file=sys.stderr); rc = 2\n"
            "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
            "print(rc, hwm[0].split()[1] if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    res = subprocess.run([sys.executable, "-c", code, "convert", str(p), str(tmp_path / "out"), "--to", "ply"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    rc, rss_kb = res.stdout.split()
    assert rc == "2" and "ReadLimits.max_ratio" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert int(rss_kb) < 200 * 1024, rss_kb  # KiB: far below the 2 GB bound (the old reader needed 6.7 GB)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").rglob("*.ply"))


def test_errors_are_toolkit_errors_for_every_limit(tmp_path):
    """A refused file raises a ToolkitError subclass (the CLI's one-line, exit-2 path), never a bare one."""
    a = scene_arrays(n=50, k=1)
    p = write_npz_atomic(tmp_path / "x.npz", a)
    for limits in (ReadLimits(max_points=10), ReadLimits(max_total_bytes=1), ReadLimits(max_members=2)):
        with pytest.raises(ToolkitError, match=str(p)):
            read_scene(p, limits=limits)
    assert load_scene(p).arrays.keys() == a.keys() and npz_bytes(a) == p.read_bytes()


def test_cli_limit_options_reach_the_reader(tmp_path):
    p = write_npz_atomic(tmp_path / "id0.npz", scene_arrays(n=50, k=1))
    res = _tabletop("convert", str(p), str(tmp_path / "a"), "--to", "ply", "--max-points", "10")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "declares 50 points, which exceeds the limit ReadLimits.max_points=10" in res.stderr
    res = _tabletop("convert", str(p), str(tmp_path / "b"), "--to", "ply", "--max-gb", "1e-6")
    assert res.returncode == 2 and "ReadLimits.max_total_bytes=1073" in res.stderr, res.stderr
    res = _tabletop("convert", str(p), str(tmp_path / "c"), "--to", "ply")
    assert res.returncode == 0 and (tmp_path / "c" / "id0.ply").is_file(), res.stderr


def test_scene_ply_with_a_damaged_bbox_element_is_a_format_error(tmp_path):
    """Found by `make fuzz` (seed 7): a header byte change renamed a bbox property -> ValueError traceback."""
    p = write_scene_ply(tmp_path / "s.ply", scene_arrays(n=100, k=2))
    data = p.read_bytes()
    p.write_bytes(data.replace(b"property float cx\n", b"property float qx\n", 1))
    with pytest.raises(FormatError, match=r"s\.ply: bbox property 'cx' is missing"):
        read_scene_ply(p)
    p.write_bytes(data.replace(b"property uchar red\n", b"property uchar rex\n", 1))
    with pytest.raises(FormatError, match=r"s\.ply"):  # colour gone but the toscene comment wants it
        read_scene_ply(p)


def test_absurd_bbox_class_ids_are_reported_as_given_not_wrapped(tmp_path):
    """Issue 21 finding 8: a bbox class id of 1e20 printed as -9223372036854775808 (the int64 cast wrapped)."""
    from loaders.toscene.reader import read_scene
    from toolkit.errors import FormatError

    n = 50
    rng = np.random.default_rng(0)
    arrays = dict(xyz=rng.random((n, 3)).astype(np.float32), color=np.full((n, 3), 100, np.uint8),
                  semantic_label=np.full(n, 41, np.int32), instance_label=np.ones(n, np.int32))
    for value, shown in ((1e20, "1e+20"), (-3.0, "-3"), (91.0, "91")):
        path = tmp_path / f"s{shown}.npz"
        np.savez(path, **arrays, bbox=np.array([[0.5, 0.5, 0.5, 1, 1, 1, value]], np.float64))
        with pytest.raises(FormatError) as exc:
            read_scene(path)
        assert f"class ids [{shown}] outside the taxonomy" in str(exc.value)
        assert "9223372036854775808" not in str(exc.value)
