"""`tabletop fuse --depth-filter off|<preset>` and its parameters reach the fuser's pre-filter.

Each CLI cloud is compared with TSDF fusion of the same views in memory under the settings the flags
name (the preset table of scene_gen.fusion.depth_filter); the filter's own effect is checked on a noisy
plane (off keeps the noise, bilateral and strong remove more of it).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from scene_gen.fusion.depth_filter import FILTER_PRESETS, filter_settings
from scene_gen.fusion.frames import write_frames
from scene_gen.fusion.tsdf import TsdfFuser, TsdfSettings, fuse_views
from scene_gen.sensor.trajectory import look_at
from toolkit.cli.main import main
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView
from toolkit.errors import ConfigError

K = CameraIntrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)


def noisy_plane_views(n: int = 3, seed: int = 0) -> list[RenderedView]:
    """Cameras 1 m above the plane z = 0 looking down; depth 1 m with 4 mm Gaussian noise, quantised to 0.1 mm."""
    rng = np.random.default_rng(seed)
    views = []
    for i in range(n):
        T = look_at(np.array([0.02 * i, 0.0, 1.0]), np.array([0.02 * i, 0.0, 0.0]), up=(0.0, 1.0, 0.0))
        depth = (1.0 + rng.normal(0.0, 0.004, (K.height, K.width))).astype(np.float32)
        depth = np.rint(depth / np.float32(1e-4)) * np.float32(1e-4)
        shape = (K.height, K.width)
        views.append(RenderedView(Camera(f"v{i}", K, T), np.full((*shape, 3), 90, np.uint8), depth,
                                  np.full(shape, -1), np.full(shape, -1), np.zeros((*shape, 3), np.float32)))
    return views


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    views = noisy_plane_views()
    root = tmp_path_factory.mktemp("filter") / "frames"
    write_frames(views, root)
    return views, root


def _cli(capsys, root, out, *flags):
    rc = main(["fuse", str(root), "--out", str(out), "--voxel", "0.01", "--no-level", "--no-progress", *flags])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    with np.load(out) as z:
        return z["xyz"], cap.out


@pytest.mark.parametrize("flags, fields", [
    ((), dict(depth_filter="bilateral", filter_kernel=5, filter_sigma=0.03, filter_spatial_sigma=2.0)),
    (("--depth-filter", "off"), dict(depth_filter="none")),
    (("--depth-filter", "strong"), dict(depth_filter="bilateral", filter_kernel=7, filter_sigma=0.06,
                                        filter_spatial_sigma=3.0)),
    (("--depth-filter", "bilateral", "--filter-kernel", "9", "--filter-sigma", "0.2", "--filter-spatial-sigma", "4"),
     dict(depth_filter="bilateral", filter_kernel=9, filter_sigma=0.2, filter_spatial_sigma=4.0)),
])
def test_flags_reach_the_fuser(folder, tmp_path, capsys, flags, fields):
    views, root = folder
    xyz, out = _cli(capsys, root, tmp_path / "o.npz", *flags)
    expected = fuse_views(views, replace(TsdfSettings(voxel_size=0.01), **fields))
    assert np.array_equal(xyz, expected.xyz)
    assert ("depth filter: off" in out) == (fields["depth_filter"] == "none")
    if fields["depth_filter"] == "bilateral":
        assert f"kernel {fields['filter_kernel']} px, sigma {fields['filter_sigma']:g} 1/m" in out


def test_presets_differ_and_filtering_smooths_the_noise():
    views = noisy_plane_views(1)
    spread = {}
    for name in ("off", *FILTER_PRESETS):
        fuser = TsdfFuser(replace(TsdfSettings(), **filter_settings(name)))
        spread[name] = float(np.std(fuser.filtered_depth(views[0].depth)))
    assert spread["off"] == pytest.approx(0.004, rel=0.1)  # the noise as made
    assert spread["bilateral"] < 0.5 * spread["off"] and spread["strong"] < spread["bilateral"]


def test_bad_filter_flags_are_one_line_errors(folder, tmp_path, capsys):
    _, root = folder
    out = tmp_path / "o.npz"
    assert main(["fuse", str(root), "--out", str(out), "--depth-filter", "off", "--filter-sigma", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--filter-sigma given with --depth-filter off" in err[0]
    assert main(["fuse", str(root), "--out", str(out), "--filter-kernel", "4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--filter-kernel 4: expected an odd number" in err[0]
    with pytest.raises(SystemExit) as exc:
        main(["fuse", str(root), "--out", str(out), "--depth-filter", "median"])
    assert exc.value.code == 2 and "invalid choice: 'median'" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(ConfigError, match="expected one of off, bilateral, strong"):
        filter_settings("median")
