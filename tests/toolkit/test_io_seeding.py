import os
import zipfile

import numpy as np
import pytest

from toolkit.errors import OutputError
from toolkit.io import atomic_path, ensure_writable_dir, npz_bytes, remove_stale_temporaries, write_npz_atomic
from toolkit.seeding import derive_seed, make_rng


def test_npz_is_deterministic_and_readable(tmp_path):
    arrays = {"a": np.arange(5, dtype=np.int32), "b": np.ones((2, 3), np.float32)}
    assert npz_bytes(arrays) == npz_bytes(dict(arrays))
    path = write_npz_atomic(tmp_path / "x.npz", arrays)
    with np.load(path, allow_pickle=False) as z:
        assert z.files == ["a", "b"] and np.array_equal(z["a"], arrays["a"]) and z["b"].dtype == np.float32
    with zipfile.ZipFile(path) as zf:
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())
    with pytest.raises(TypeError, match="object"):
        npz_bytes({"o": np.array([{}], dtype=object)})


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.bin"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("crash mid-write")
    assert list(tmp_path.iterdir()) == []
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"whole")
    assert target.read_bytes() == b"whole" and list(tmp_path.iterdir()) == [target]
    (tmp_path / "stale.npz.tmp-123").write_bytes(b"x")
    assert remove_stale_temporaries(tmp_path) == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_dir_non_root(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(OutputError):
        ensure_writable_dir(ro / "sub")


def test_output_path_that_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        ensure_writable_dir(f)


def test_seeds_are_stable_and_distinct():
    assert derive_seed(0, "scene", 3) == derive_seed(0, "scene", 3)
    # golden value: the derivation must never change, or every dataset's scenes change
    assert derive_seed(0, "scene", 0) == 7154856698501176046
    assert len({derive_seed(s, "scene", k) for s in range(3) for k in range(100)}) == 300
    assert derive_seed(0, "scene", 1) != derive_seed(0, "scene", "1")
    assert make_rng(5, "a").integers(1 << 30) == make_rng(5, "a").integers(1 << 30)
    with pytest.raises(TypeError):
        derive_seed(1.5)
