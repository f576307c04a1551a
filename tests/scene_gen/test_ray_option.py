"""Issue 21, finding 9 / build 7: `generate --ray` no longer swallows a KEY=VALUE override as Ray's address."""

from __future__ import annotations

import subprocess
import sys

import pytest

from scene_gen.cli import _overrides
from scene_gen.dataset.backends import looks_like_ray_address, outcomes
from toolkit.cli.main import build_parser
from toolkit.errors import ConfigError


@pytest.mark.parametrize(
    ("words", "ray", "overrides"),
    [
        (["--ray", "sensor.width=424", "sensor.height=240"], True, ["sensor.width=424", "sensor.height=240"]),
        (["fusion.voxel_size=0.005", "--ray", "sensor.width=424"], True, ["fusion.voxel_size=0.005", "sensor.width=424"]),
        (["--ray"], True, []),
        (["--ray", "auto", "sensor.width=424"], "auto", ["sensor.width=424"]),
        (["--ray", "10.0.0.7:6379"], "10.0.0.7:6379", []),
        (["--ray", "head-node.lab:6379", "--quiet"], "head-node.lab:6379", []),
        (["--ray", "ray://head:10001", "a.b=1"], "ray://head:10001", ["a.b=1"]),
        (["--ray", "[::1]:6379"], "[::1]:6379", []),
        ([], False, []),
    ],
)
def test_ray_takes_only_an_address(words, ray, overrides):
    parser, _ = build_parser()
    args = parser.parse_args(["generate", "--out", "x", *words])
    assert args.ray == ray
    assert _overrides(args) == overrides


@pytest.mark.parametrize("word", ["sensor.width=424", "auto=1", "host", "host:port", "ray:/x", "", "a b:1"])
def test_not_an_address(word):
    assert not looks_like_ray_address(word)


def test_the_backend_refuses_a_non_address():
    with pytest.raises(ConfigError, match="'sensor.width=424' is not a Ray address"):
        outcomes(lambda job: job, [], (), 1, "sensor.width=424")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "toolkit", *args], capture_output=True, text=True, timeout=300)


def test_the_override_after_ray_reaches_the_config(tmp_path):
    """Through the real command: an invalid override after --ray is reported as a config error (before the
    fix it was taken as Ray's address and the run died inside Ray)."""
    out = tmp_path / "ds"
    res = _run("generate", "--out", str(out), "--ray", "sensor.num_views=0")
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "sensor.num_views = 0 is invalid" in lines[0], res.stderr
    assert not out.exists()


def test_ray_address_option_is_checked(tmp_path):
    out = tmp_path / "ds"
    res = _run("generate", "--out", str(out), "--ray-address", "sensor.width=424")
    assert res.returncode == 2
    assert "is not a Ray address" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()
