"""The `tabletop` command as a user runs it: exit codes, one-line errors, nothing half-written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

TABLETOP = [sys.executable, "-m", "toolkit"]


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*TABLETOP, *args], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_info_reports_versions_extras_and_commands():
    res = run("info", "--json", "--no-probe")
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert {"numpy", "torch", "mujoco", "trimesh"} <= set(report["versions"])
    assert report["extras"]["cpu/cuda (open3d)"] is True
    assert "generate" in report["commands"] and "info" in report["commands"]
    assert report["broken_commands"] == {}
    assert report["cuda"]["torch"] in (True, False)


def test_info_probes_raycast_backend():
    res = run("info")
    assert res.returncode == 0, res.stderr
    assert "raycast (open3d, no GL)" in res.stdout
    line = next(ln for ln in res.stdout.splitlines() if "raycast (open3d" in ln)
    assert line.split()[-1] == "yes"


def _one_line_error(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    return lines[0]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["fusion.voxl_size=0.004"], "unknown key fusion.voxl_size (did you mean fusion.voxel_size?)"),
        (["fusion.voxel_size=-0.004"], "fusion.voxel_size = -0.004 is invalid"),
        (["sensor.num_views=0"], "sensor.num_views = 0 is invalid"),
        (["--preset", "nope"], "unknown preset 'nope'"),
        (["--num-scenes", "0"], "--num-scenes must be >= 1"),
        (["--num-scenes", "two"], "invalid int value: 'two'"),
        (["scene.num_objects=[5, 2]"], "scene.num_objects = (5, 2) is invalid"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, extra, fragment):
    out = tmp_path / "ds"
    res = run("generate", "--out", str(out), *extra)
    line = _one_line_error(res)
    assert fragment in line, line
    assert not out.exists(), "a failed run must leave no output behind"


def test_bad_config_file(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("fusion:\n  voxel_size: 0.004\n  trunc: 3\n")
    res = run("generate", "--out", str(tmp_path / "ds"), "--config", str(cfg))
    line = _one_line_error(res)
    assert "unknown key fusion.trunc" in line and "c.yaml" in line
    assert not (tmp_path / "ds").exists()


@pytest.mark.parametrize("where", ["under-a-file", "proc"])
def test_unwritable_output(tmp_path, where):
    if where == "under-a-file":
        (tmp_path / "plain").write_text("x")
        out = tmp_path / "plain" / "ds"
    else:
        out = Path("/proc/tabletop-cannot-write-here")
    res = run("generate", "--out", str(out), "--num-scenes", "1")
    line = _one_line_error(res)
    assert "not writable" in line or "not a folder" in line, line
    assert str(out) in line


def test_other_settings_in_the_same_folder_are_refused(tmp_path):
    out = tmp_path / "ds"
    ok = run("generate", "--out", str(out), "--quiet", "sensor.width=160", "sensor.height=120", "sensor.num_views=2")
    assert ok.returncode == 0, ok.stderr
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    res = run("generate", "--out", str(out), "--seed", "5", "sensor.width=160", "sensor.height=120", "sensor.num_views=2")
    assert "holds a run with other settings" in _one_line_error(res)
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


def test_no_command_prints_help():
    res = run()
    assert res.returncode == 2 and "generate" in res.stdout


def test_missing_extra_names_the_extra(monkeypatch):
    from toolkit import extras
    from toolkit.errors import MissingExtraError

    monkeypatch.setitem(extras.EXTRA_OF_MODULE, "tabletop_fake_gl_module", "gl")
    with pytest.raises(MissingExtraError, match=r"for GL rendering .*pip install 'tabletop-toolkit\[gl\]'"):
        extras.require("tabletop_fake_gl_module", "GL rendering")
    with pytest.raises(MissingExtraError, match=r"tabletop-toolkit\[cpu\]"):
        monkeypatch.setitem(extras.EXTRA_OF_MODULE, "tabletop_fake_o3d", "cpu")
        extras.require("tabletop_fake_o3d")


def test_parser_imports_no_heavy_library():
    """`tabletop --help` must be fast: building the parser imports no torch, numba, open3d or MuJoCo
    (each subcommand imports its libraries when it runs)."""
    heavy = ("torch", "numba", "open3d", "mujoco", "scipy", "trimesh", "pyrender")
    code = ("import sys; from toolkit.cli.main import build_parser; p, failures = build_parser(); assert not failures;"
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "", f"tabletop's parser imports {res.stdout.strip()}"


def test_info_failure_lines_are_readable():
    from toolkit.cli.info import _failure_text, _probe_all

    # MuJoCo's OSMesa renderer raising in __del__ without a context: a known cause, said in words
    raw = ("Traceback (most recent call last):\n  File \"x.py\", line 1\nctypes.ArgumentError: argument 2: TypeError: "
           "No array-type handler for type builtins.NoneType (value: None) registered\n")
    assert "ArgumentError" not in _failure_text(raw, 1) and "OSMesa" in _failure_text(raw, 1)
    got = _probe_all({"works": "ok(41 + 1)", "raises": "raise ValueError('bad backend')",
                      "dies late": "import atexit; atexit.register(lambda: 1 / 0); ok()"})
    assert got["works"] == (True, "42")
    assert got["raises"] == (False, "no (ValueError: bad backend)")
    assert got["dies late"][0] is True  # a library failing in its own teardown does not fail the probe
