"""Issue 20 Build 5 (reader side): every key `tabletop fuse` writes is known to the TO-Scene reader, so the
project's own `convert` and `view` (both read through `read_scene`) raise no "unexpected extra key" warning
for a fused file, the file converts to every format and back bitwise, and an unknown key still warns."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from loaders.toscene import ExtraKeyWarning, read_scene
from loaders.toscene.reader import KNOWN_EXTRA_KEYS
from toolkit.io import write_npz_atomic

ROOT = Path(__file__).resolve().parents[2]


def _tabletop(*args: str) -> subprocess.CompletedProcess:
    code = "import sys; from toolkit.cli.main import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=180, cwd=ROOT,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})


def _fused(n: int = 500, seed: int = 0) -> dict[str, np.ndarray]:
    """The keys and dtypes `tabletop fuse` writes (scene_gen/fusion/cli.py)."""
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=(n, 3))
    c, s = np.cos(0.3), np.sin(0.3)
    T = np.array([[c, -s, 0, 0.1], [s, c, 0, -0.2], [0, 0, 1, 0.13], [0, 0, 0, 1]], np.float64)
    return {"xyz": rng.uniform(-1, 1, (n, 3)).astype(np.float32), "color": rng.integers(0, 256, (n, 3)).astype(np.uint8),
            "normal": (normal / np.linalg.norm(normal, axis=1, keepdims=True)).astype(np.float32),
            "T_world_from_trajectory": T}


def test_fuse_writes_only_known_keys():
    from scene_gen.fusion.cli import TRANSFORM_KEY

    assert TRANSFORM_KEY in KNOWN_EXTRA_KEYS and "normal" in KNOWN_EXTRA_KEYS


def test_fused_file_converts_everywhere_without_extra_key_warnings(tmp_path):
    src = write_npz_atomic(tmp_path / "fused.npz", _fused())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # what `view` does: read_scene
        scene = read_scene(src)
    assert set(scene.extras) == {"normal", "T_world_from_trajectory"}
    for to, out in (("pointcept", "fused_pc"), ("ply", "fused.ply"), ("toscene", "copy.npz")):
        res = _tabletop("convert", str(src), str(tmp_path / out), "--to", to, "--no-progress")
        assert res.returncode == 0 and res.stderr == "", res.stderr
        res = _tabletop("convert", str(tmp_path / out), str(tmp_path / f"back_{to}.npz"), "--to", "toscene",
                        "--no-progress")
        assert res.returncode == 0 and res.stderr == "", res.stderr
        assert (tmp_path / f"back_{to}.npz").read_bytes() == src.read_bytes(), to


def test_unknown_key_still_warns_and_a_bad_known_key_is_refused(tmp_path):
    a = _fused()
    a["confidence"] = np.ones(500, np.float32)
    src = write_npz_atomic(tmp_path / "odd.npz", a)
    res = _tabletop("convert", str(src), str(tmp_path / "odd.ply"), "--to", "ply", "--no-progress")
    assert res.returncode == 0 and "unexpected extra key(s) ['confidence']" in res.stderr, res.stderr
    with pytest.warns(ExtraKeyWarning, match="confidence"):
        read_scene(src)
    b = _fused()
    b["T_world_from_trajectory"] = np.eye(3)
    bad = write_npz_atomic(tmp_path / "bad.npz", b)
    res = _tabletop("convert", str(bad), str(tmp_path / "bad.ply"), "--to", "ply")
    assert res.returncode == 2 and "'T_world_from_trajectory': expected a (4, 4) float transform" in res.stderr
    assert not (tmp_path / "bad.ply").exists()
