"""`tabletop fuse` on frame folders of a real generated scene, against TSDF fusion of the same views in memory.

The views are the D435i-noise `measured` views of scene id0 of the shared `small_dataset` (424x240, 4 views),
without the room's walls and ceiling, so that a view can look into the void.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_rgbd_frames import write_redwood_folder, write_tum_folder

from loaders.ply import read_scene_ply
from loaders.toscene.reader import ExtraKeyWarning, read_scene
from scene_gen.fusion.cli import TRANSFORM_KEY, fuse_frames
from scene_gen.fusion.frames import read_frames, write_frames
from scene_gen.fusion.tsdf import TsdfSettings, fuse_views
from scene_gen.scenes.room import BOX_ID, CEILING_ID, SHELVES_ID
from scene_gen.sensor.config import SensorConfig
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene
from scene_gen.sensor.trajectory import look_at
from toolkit.cli.main import main
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView, Scene, load
from toolkit.taxonomy import DESK_ID, WALL_ID

ARRAYS = ("xyz", "color", "normal")


def without_room(scene: Scene) -> Scene:
    """The scene without walls, ceiling and wall furniture (its floor stays): views past it see nothing."""
    room = {WALL_ID, CEILING_ID, SHELVES_ID, BOX_ID, DESK_ID}
    return replace(scene, background=tuple(b for b in scene.background if b.class_id not in room))


@pytest.fixture(scope="module")
def scanned(small_dataset):
    scene = without_room(load(Scene, small_dataset / "sidecar/TO-vanilla/id0/scene.npz"))
    measured = [v.measured for v in scan_scene(scene, SensorConfig(width=424, height=240, num_views=4), seed=0)]
    return scene, measured


@pytest.fixture(scope="module")
def reference(scanned):
    """In-memory fusion of the measured views with the default settings."""
    return fuse_views(scanned[1], TsdfSettings())


def _fuse_cli(capsys, folder: Path, out: Path, *extra: str, level: bool = False) -> tuple[dict[str, np.ndarray], str]:
    """Run `tabletop fuse` (by default with --no-level: these tests compare with fusion in the world frame)."""
    rc = main(["fuse", str(folder), "--out", str(out), "--no-progress", *([] if level else ["--no-level"]), *extra])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    with np.load(out) as z:
        return {k: z[k] for k in z.files}, captured.out


def _quantised(view: RenderedView, scale: float) -> RenderedView:
    """The view as a `scale`-units-per-metre 16-bit depth PNG holds it (decoded as float32(raw) * float32(1/scale))."""
    raw = np.rint(view.depth.astype(np.float64) * scale)
    assert raw.max() <= 65535
    return replace(view, depth=raw.astype(np.float32) * np.float32(1.0 / scale))


def _assert_same_cloud(arrays, pts, exact: bool) -> None:
    assert arrays["xyz"].shape == pts.xyz.shape and len(pts.xyz) > 10000
    assert arrays["xyz"].dtype == np.float32 and arrays["color"].dtype == np.uint8 and arrays["normal"].dtype == np.float32
    if exact:
        for k in ARRAYS:
            assert arrays[k].tobytes() == getattr(pts, k).tobytes(), k
    else:
        assert np.allclose(arrays["xyz"], pts.xyz, rtol=0, atol=1e-6)
        assert np.abs(arrays["color"].astype(int) - pts.color).max() <= 1
        assert np.allclose(arrays["normal"], pts.normal, rtol=0, atol=1e-5)


def test_tabletop_layout_fuses_byte_identically_to_in_memory(scanned, reference, tmp_path, capsys):
    _, measured = scanned
    write_frames(measured, tmp_path / "frames")
    # the folder gives the measured views back exactly (depth: multiples of 0.1 mm at depth scale 10000)
    fs = read_frames(tmp_path / "frames")
    for v, w in zip(measured, fs.views(), strict=True):
        assert np.array_equal(w.color, v.color) and np.array_equal(w.depth, v.depth)
        assert np.array_equal(w.camera.T_world_from_camera, v.camera.T_world_from_camera)
        assert w.camera.intrinsics == v.camera.intrinsics
    arrays, out = _fuse_cli(capsys, tmp_path / "frames", tmp_path / "out.npz", "--ply", str(tmp_path / "out.ply"))
    _assert_same_cloud(arrays, reference, exact=True)
    assert list(arrays) == ["xyz", "color", "normal", TRANSFORM_KEY]
    assert arrays[TRANSFORM_KEY].dtype == np.float64 and np.array_equal(arrays[TRANSFORM_KEY], np.eye(4))  # --no-level
    assert "fused 4 frame(s)" in out and "0 skipped with no valid depth" in out and f"{len(reference.xyz)} points" in out
    assert "level: off (--no-level)" in out
    # a TO-Scene test-split file whose every key the reader knows (no extra-key warning), and a PLY of the same
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtraKeyWarning)
        scene = read_scene(tmp_path / "out.npz")
    assert not scene.has_labels and np.array_equal(scene.xyz, reference.xyz)
    assert np.array_equal(scene.extras["normal"], reference.normal)
    ply, _ = read_scene_ply(tmp_path / "out.ply")
    for k in (*ARRAYS, TRANSFORM_KEY):
        assert np.array_equal(ply[k], arrays[k]), k


def test_fusion_options_reach_the_fuser(scanned, tmp_path, capsys):
    _, measured = scanned
    write_frames(measured, tmp_path / "frames")
    settings = TsdfSettings(voxel_size=0.006, trunc_voxels=3.0, depth_max=1.6, min_views=2)
    expected = fuse_views(measured[::2], settings)
    arrays, out = _fuse_cli(capsys, tmp_path / "frames", tmp_path / "o.npz", "--voxel", "0.006", "--trunc-voxels", "3",
                            "--depth-max", "1.6", "--min-views", "2", "--every", "2", "--device", "CPU:0")
    _assert_same_cloud(arrays, expected, exact=True)
    assert "fused 2 frame(s) of 2 selected (4 in" in out
    assert len(expected.xyz) < len(fuse_views(measured[::2], replace(settings, min_views=1)).xyz)


def test_tum_layout_equals_fusion_of_the_quantised_views(scanned, tmp_path, capsys):
    _, measured = scanned
    spec = write_tum_folder(measured, tmp_path / "tum")
    arrays, out = _fuse_cli(capsys, tmp_path / "tum", tmp_path / "tum.npz", "--intrinsics", str(spec))
    assert "layout tum, depth scale 5000/m" in out and "note: 1 of 5 colour image(s)" in out
    assert f"intrinsics: file {spec} (424x240" in out and f"trajectory: {tmp_path / 'tum/groundtruth.txt'}" in out
    _assert_same_cloud(arrays, fuse_views([_quantised(v, 5000.0) for v in measured]), exact=False)


def test_redwood_layout_equals_fusion_of_the_quantised_views(scanned, tmp_path, capsys):
    _, measured = scanned
    write_redwood_folder(measured, tmp_path / "rw")
    arrays, out = _fuse_cli(capsys, tmp_path / "rw", tmp_path / "rw.npz")
    assert "layout redwood, depth scale 1000/m" in out
    assert f"intrinsics: file {tmp_path / 'rw/camera_intrinsic.json'}" in out and "trajectory.log" in out
    _assert_same_cloud(arrays, fuse_views([_quantised(v, 1000.0) for v in measured]), exact=False)


def test_one_view_gives_a_valid_smaller_cloud(scanned, reference, tmp_path, capsys):
    _, measured = scanned
    write_frames(measured[:1], tmp_path / "one")
    arrays, _ = _fuse_cli(capsys, tmp_path / "one", tmp_path / "one.npz")
    single = fuse_views(measured[:1])
    _assert_same_cloud(arrays, single, exact=True)
    assert 10000 < len(arrays["xyz"]) < len(reference.xyz)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtraKeyWarning)
        assert read_scene(tmp_path / "one.npz").num_points == len(single.xyz)
    # --max-frames 1 on the four-frame folder is the same cloud
    write_frames(measured, tmp_path / "four")
    assert np.array_equal(fuse_frames(read_frames(tmp_path / "four").select(max_frames=1)).xyz, single.xyz)


def test_all_zero_depth_exits_2_in_one_line_and_writes_nothing(scanned, tmp_path):
    _, measured = scanned
    blind = [replace(v, depth=np.zeros_like(v.depth)) for v in measured[:2]]
    write_frames(blind, tmp_path / "blind")
    out = tmp_path / "res" / "blind.npz"
    tabletop = str(Path(sys.executable).with_name("tabletop"))
    res = subprocess.run([tabletop, "fuse", str(tmp_path / "blind"), "--out", str(out), "--ply", str(tmp_path / "b.ply")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tabletop fuse: error: ")
    assert str(tmp_path / "blind") in lines[0] and "none of the 2 frame(s) has valid depth" in lines[0]
    assert not out.exists() and not (tmp_path / "res").exists() and not (tmp_path / "b.ply").exists()
    assert res.stdout == ""


def test_views_looking_away_from_the_table(scanned, reference, tmp_path, capsys):
    scene, measured = scanned
    k = measured[0].camera.intrinsics
    renderer = make_renderer("raycast", scene)
    sky = renderer.render(Camera("sky", k, look_at(np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 5.0]), up=(0.0, 1.0, 0.0))))
    floor = renderer.render(Camera("floor", k, look_at(np.array([1.3, 0.0, 0.6]), np.array([1.45, 0.0, 0.0]))))
    assert not np.any(sky.depth) and np.mean(floor.depth > 0) > 0.2
    write_frames([measured[0], sky, *measured[1:3], floor, measured[3]], tmp_path / "mixed")
    arrays, out = _fuse_cli(capsys, tmp_path / "mixed", tmp_path / "mixed.npz")
    assert "fused 5 frame(s) of 6 selected" in out and "1 skipped with no valid depth" in out
    # the table and everything near it is the cloud without those views; the floor view adds points beyond it
    near = arrays["xyz"][:, 0] < 0.9
    near_ref = reference.xyz[:, 0] < 0.9
    for key in ARRAYS:
        assert np.array_equal(arrays[key][near], getattr(reference, key)[near_ref]), key
    band = lambda xyz: xyz[(xyz[:, 0] > 1.1) & (xyz[:, 0] < 1.4)]  # noqa: E731  (floor the floor view sees)
    added, before = band(arrays["xyz"]), band(reference.xyz)
    assert len(added) > len(before) + 5000
    assert np.median(np.abs(added[:, 2])) < 0.004  # on the floor (z = 0) within a voxel; the noisy views' far floor is rougher


def test_bad_arguments_are_one_line_errors(tmp_path, capsys):
    assert main(["fuse", str(tmp_path / "missing"), "--out", str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing: not a folder" in err[0]
    assert main(["fuse", str(tmp_path), "--out", str(tmp_path / "o.txt")]) == 2
    assert "expected a .npz file name" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["fuse", str(tmp_path), "--out", str(tmp_path / "o.npz"), "--voxel", "-1"])
    assert exc.value.code == 2 and "expected a value > 0" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def _plane_views(n: int) -> list[RenderedView]:
    """n cameras 1 m above a grey plane z = 0, looking straight down."""
    k = CameraIntrinsics(32, 24, 30.0, 30.0, 15.5, 11.5)
    views = []
    for i in range(n):
        T = look_at(np.array([0.01 * i, 0.0, 1.0]), np.array([0.01 * i, 0.0, 0.0]), up=(0.0, 1.0, 0.0))
        shape = (24, 32)
        views.append(RenderedView(Camera(f"p{i}", k, T), np.full((*shape, 3), 128, np.uint8), np.ones(shape, np.float32),
                                  np.full(shape, -1), np.full(shape, -1), np.zeros((*shape, 3))))
    return views


def test_progress_bar_for_more_than_ten_frames(tmp_path, capsys):
    write_frames(_plane_views(11), tmp_path / "p")
    assert main(["fuse", str(tmp_path / "p"), "--out", str(tmp_path / "p.npz"), "--voxel", "0.01"]) == 0
    captured = capsys.readouterr()
    assert "11/11" in captured.err and "fused 11 frame(s)" in captured.out
    with np.load(tmp_path / "p.npz") as z:
        assert len(z["xyz"]) > 100 and np.allclose(z["xyz"][:, 2], 0.0, atol=1e-3)
    assert main(["fuse", str(tmp_path / "p"), "--out", str(tmp_path / "q.npz"), "--voxel", "0.01", "--quiet"]) == 0
    quiet = capsys.readouterr()
    assert quiet.err == "" and quiet.out == ""  # --quiet: no progress and no summary


def test_frames_beyond_depth_max_are_left_out_not_a_crash(tmp_path, capsys):
    # Open3D aborts integration of a depth image with nothing within depth_max; fuse leaves such frames out
    planes = _plane_views(3)
    far = replace(planes[1], depth=np.full_like(planes[1].depth, 5.0))
    write_frames([planes[0], far, planes[2]], tmp_path / "mixed")
    arrays, out = _fuse_cli(capsys, tmp_path / "mixed", tmp_path / "m.npz", "--voxel", "0.01")
    assert "fused 2 frame(s) of 3 selected" in out and "1 with depth only beyond --depth-max" in out
    expected = fuse_views([planes[0], planes[2]], TsdfSettings(voxel_size=0.01))
    for key in ARRAYS:
        assert np.array_equal(arrays[key], getattr(expected, key)), key


def test_a_fusion_without_points_exits_2_and_writes_nothing(tmp_path, capsys):
    write_frames(_plane_views(2), tmp_path / "p")
    out = tmp_path / "o.npz"
    assert main(["fuse", str(tmp_path / "p"), "--out", str(out), "--min-views", "3", "--voxel", "0.01"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fusing 2 frame(s) gave no surface points" in err[0] and "min_views 3" in err[0]
    assert main(["fuse", str(tmp_path / "p"), "--out", str(out), "--depth-max", "0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "none of the 2 frame(s) has valid depth closer than depth_max 0.5 m" in err[0]
    assert not out.exists()
