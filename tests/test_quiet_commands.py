"""The one output policy on the commands that print results: `--quiet` prints nothing (stdout and stderr
empty at the file-descriptor level) and still writes the files; errors still come through."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import trimesh

TABLETOP = [sys.executable, "-m", "toolkit"]


def _run(*argv: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([*TABLETOP, *argv], capture_output=True, text=True, timeout=600, cwd=cwd)


def test_quiet_export_view_and_grasp_print_nothing_and_write_their_files(small_dataset, tmp_path):
    scene = str(small_dataset / "id0")
    cases = [
        (["export", scene, "--out", str(tmp_path / "s.glb"), "--quiet"], tmp_path / "s.glb"),
        (["view", scene, "--no-views", "--save", str(tmp_path / "v.rrd"), "--quiet"], tmp_path / "v.rrd"),
        (["grasp", "plan", "--scene", scene, "--out", str(tmp_path / "p.json"), "--top", "1", "--quiet"],
         tmp_path / "p.json"),
    ]
    for argv, out in cases:
        res = _run(*argv)
        assert res.returncode == 0, (argv, res.stderr)
        assert (res.stdout, res.stderr) == ("", ""), argv
        assert out.is_file() and out.stat().st_size > 0
    loud = _run("export", scene, "--out", str(tmp_path / "t.glb"))
    assert loud.stdout.startswith("wrote ")  # without --quiet the result line is printed
    bad = _run("export", str(tmp_path / "missing"), "--out", str(tmp_path / "u.glb"), "--quiet")
    assert bad.returncode == 2 and "missing" in bad.stderr and bad.stdout == ""  # errors are not hidden


def test_quiet_grasp_validate_on_a_mesh(tmp_path):
    trimesh.creation.box([0.05, 0.05, 0.05]).export(tmp_path / "b.stl")
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]  # approach straight down (+z of the grasp frame -> world -z)
    T[2, 3] = 0.04
    np.save(tmp_path / "g.npy", T[None])
    res = _run("grasp", "validate", "--mesh", str(tmp_path / "b.stl"), "--grasps", str(tmp_path / "g.npy"),
               "--out", str(tmp_path / "r.json"), "--quiet")
    assert res.returncode == 0, res.stderr
    assert (res.stdout, res.stderr) == ("", "") and (tmp_path / "r.json").is_file()
