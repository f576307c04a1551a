"""RGB-D frame folders: exact round trips, the TUM and Redwood formats, and errors that name the file.

Also holds `write_tum_folder` / `write_redwood_folder`, independent writers of those layouts (from the
formats' specifications, with scipy quaternions and Open3D's own intrinsics writer), used by
test_fuse_cli.py too.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from scene_gen.fusion.frames import (
    DEFAULT_INTRINSICS,
    FREIBURG_INTRINSICS,
    associate,
    decode_depth,
    detect_layout,
    quaternion_matrix,
    read_frames,
    read_log_trajectory,
    resolve_intrinsics,
    write_frames,
)
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView
from toolkit.errors import ContractError, FormatError

K = CameraIntrinsics(64, 48, 50.5, 51.25, 31.7, 23.2)


def _pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
    T[:3, 3] = rng.uniform(-1.0, 1.0, 3)
    return T


def synthetic_views(n: int = 3, seed: int = 0, k: CameraIntrinsics = K, unit: float = 1e-4) -> list[RenderedView]:
    """Views with random colours, random rigid poses (full float64 precision) and depth in `unit` steps
    (made as the sensor model does: float32 rint(d / unit) * unit), a fifth of it invalid (0)."""
    rng = np.random.default_rng(seed)
    views = []
    for i in range(n):
        color = rng.integers(0, 256, (k.height, k.width, 3), dtype=np.uint8)
        d = rng.uniform(0.2, 4.0, (k.height, k.width)).astype(np.float32)
        d[rng.random(d.shape) < 0.2] = 0
        u = np.float32(unit)
        depth = np.rint(d / u) * u
        shape = (k.height, k.width)
        views.append(RenderedView(Camera(f"view{i:03d}", k, _pose(rng)), color, depth, np.full(shape, 3, np.int32),
                                  np.full(shape, 41, np.int32), np.ones((*shape, 3), np.float32)))
    return views


def _png(path: Path, array: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(array).save(path, format="PNG")


def _raw(depth: np.ndarray, scale: float) -> np.ndarray:
    return np.rint(depth.astype(np.float64) * scale).astype(np.uint16)


def write_tum_folder(views, folder: Path, *, depth_scale: float = 5000.0, t0: float = 1305031102.0,
                     dt: float = 0.1, with_decoys: bool = True) -> Path:
    """A TUM RGB-D folder: rgb.txt, depth.txt, groundtruth.txt, intrinsics.json (for --intrinsics).

    Depth is stamped 10 ms after colour; the true pose 4 ms after the depth. Decoy poses (0.5 m off)
    sit 15 ms before the depth (inside associate.py's 0.02 s window, but not the nearest) and 30 ms
    after (outside it), so only nearest-timestamp association gives the right poses. One colour entry
    has no depth image within 0.02 s.
    """
    folder.mkdir(parents=True, exist_ok=True)
    rgb_lines = ["# color images", "# file: 'synthetic.bag'", "# timestamp filename"]
    depth_lines = ["# depth maps", "# file: 'synthetic.bag'", "# timestamp filename"]
    gt_lines = ["# ground truth trajectory", "# file: 'synthetic.bag'", "# timestamp tx ty tz qx qy qz qw"]
    for i, v in enumerate(views):
        tr, td = t0 + i * dt, t0 + i * dt + 0.01
        _png(folder / f"rgb/{tr:.6f}.png", v.color)
        _png(folder / f"depth/{td:.6f}.png", _raw(v.depth, depth_scale))
        rgb_lines.append(f"{tr:.6f} rgb/{tr:.6f}.png")
        depth_lines.append(f"{td:.6f} depth/{td:.6f}.png")
        T = v.camera.T_world_from_camera
        q = Rotation.from_matrix(T[:3, :3]).as_quat()  # x, y, z, w
        row = lambda t, p, q=q: f"{t:.6f} " + " ".join(repr(float(x)) for x in (*p, *q))  # noqa: E731
        if with_decoys:
            gt_lines.append(row(td - 0.015, T[:3, 3] + 0.5))
        gt_lines.append(row(td + 0.004, T[:3, 3]))
        if with_decoys:
            gt_lines.append(row(td + 0.03, T[:3, 3] - 0.5))
    rgb_lines.append(f"{t0 + len(views) * dt + 0.5:.6f} rgb/unpaired.png")  # no depth near it: left out
    for name, lines in (("rgb.txt", rgb_lines), ("depth.txt", depth_lines), ("groundtruth.txt", gt_lines)):
        (folder / name).write_text("\n".join(lines) + "\n")
    k = views[0].camera.intrinsics
    (folder / "intrinsics.json").write_text(json.dumps({"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy}))
    return folder / "intrinsics.json"


def write_redwood_folder(views, folder: Path, *, depth_scale: float = 1000.0, color_suffix: str = ".png") -> Path:
    """An Open3D reconstruction-system folder: color/, depth/ (mm), camera_intrinsic.json written by
    Open3D itself, and trajectory.log (Redwood: 'i i i+1' then the 4 rows of T_world_from_camera)."""
    import open3d as o3d

    folder.mkdir(parents=True, exist_ok=True)
    log = []
    for i, v in enumerate(views):
        (folder / "color").mkdir(exist_ok=True)
        Image.fromarray(v.color).save(folder / f"color/{i:06d}{color_suffix}")
        _png(folder / f"depth/{i:06d}.png", _raw(v.depth, depth_scale))
        log.append(f"{i} {i} {i + 1}")
        log += [" ".join(repr(float(x)) for x in row) for row in v.camera.T_world_from_camera]
    (folder / "trajectory.log").write_text("\n".join(log) + "\n")
    k = views[0].camera.intrinsics
    o3d.io.write_pinhole_camera_intrinsic(str(folder / "camera_intrinsic.json"),
                                          o3d.camera.PinholeCameraIntrinsic(k.width, k.height, k.fx, k.fy, k.cx, k.cy))
    return folder


# ----------------------------------------------------------------------------------- round trips


def test_write_read_round_trip_is_exact(tmp_path):
    views = synthetic_views(3)
    index = write_frames(views, tmp_path / "f")
    doc = json.loads(index.read_text())
    assert doc["format"] == "tabletop.rgbd_frames" and doc["version"] == 1 and doc["depth_scale"] == 10000
    assert [f["color"] for f in doc["frames"]] == ["color/000000.png", "color/000001.png", "color/000002.png"]
    fs = read_frames(tmp_path / "f")
    assert fs.layout == "tabletop" and len(fs) == 3 and fs.depth_scale == 10000 and fs.intrinsics == K
    assert [c.name for c in fs.cameras] == ["view000", "view001", "view002"]
    for v, w in zip(views, fs.views(), strict=True):
        assert np.array_equal(w.color, v.color)
        assert w.depth.dtype == np.float32 and np.array_equal(w.depth, v.depth)  # bit-exact, zeros kept
        assert np.array_equal(w.camera.T_world_from_camera, v.camera.T_world_from_camera)  # float64-exact
        assert w.camera.intrinsics == v.camera.intrinsics
        assert np.all(w.instance == -1) and np.all(w.semantic == -1) and not np.any(w.normal)
    # files are 8-bit RGB and 16-bit grey PNGs
    with Image.open(tmp_path / "f/color/000000.png") as im:
        assert im.mode == "RGB"
    with Image.open(tmp_path / "f/depth/000000.png") as im:
        assert im.mode == "I;16"
        assert np.array_equal(np.asarray(im), np.rint(views[0].depth.astype(np.float64) * 1e4).astype(np.uint16))


@pytest.mark.parametrize("scale", [10000, 5000, 1000])
def test_every_16_bit_depth_value_round_trips_bit_exactly(tmp_path, scale):
    k = CameraIntrinsics(256, 256, 200.0, 200.0, 127.5, 127.5)
    raw = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    depth = raw.astype(np.float32) * np.float32(1.0 / scale)  # the sensor model's quantised values
    view = RenderedView(Camera("v", k, np.eye(4)), np.zeros((256, 256, 3), np.uint8), depth,
                        np.zeros((256, 256), np.int32), np.zeros((256, 256), np.int32), np.zeros((256, 256, 3)))
    write_frames([view], tmp_path, depth_scale=scale)
    back = read_frames(tmp_path).load(0).depth
    assert np.array_equal(back, depth)
    with Image.open(tmp_path / "depth/000000.png") as im:
        assert np.array_equal(np.asarray(im), raw)


def test_write_refuses_depth_beyond_16_bits_and_mixed_intrinsics(tmp_path):
    v = synthetic_views(1)[0]
    far = RenderedView(v.camera, v.color, np.full(v.depth.shape, 7.0, np.float32), v.instance, v.semantic, v.normal)
    with pytest.raises(ContractError, match="view000.*16-bit.*6.5535 m"):
        write_frames([far], tmp_path / "a")
    other = synthetic_views(1, k=CameraIntrinsics(64, 48, 40.0, 40.0, 31.5, 23.5))[0]
    with pytest.raises(ContractError, match="intrinsics"):
        write_frames([v, other], tmp_path / "b")
    assert not (tmp_path / "b/frames.json").exists()  # the index is written last
    with pytest.raises(ContractError, match="no views"):
        write_frames([], tmp_path / "c")


def test_depth_scale_and_intrinsics_overrides(tmp_path):
    views = synthetic_views(1)
    write_frames(views, tmp_path)
    fs = read_frames(tmp_path, depth_scale=5000)  # the PNG read as 5000 units per metre: twice as far
    assert fs.depth_scale == 5000 and np.allclose(fs.load(0).depth, 2 * views[0].depth, rtol=1e-6)
    other = CameraIntrinsics(64, 48, 70.0, 70.0, 32.0, 24.0)
    assert read_frames(tmp_path, layout="tabletop", intrinsics=other).cameras[0].intrinsics == other


def test_select_every_and_max_frames(tmp_path):
    write_frames(synthetic_views(5), tmp_path)
    fs = read_frames(tmp_path)
    assert [c.name for c in fs.select(every=2).cameras] == ["view000", "view002", "view004"]
    assert [c.name for c in fs.select(every=2, max_frames=2).cameras] == ["view000", "view002"]
    with pytest.raises(ContractError):
        fs.select(every=0)


# ----------------------------------------------------------------------------------- TUM, Redwood


def _associate_py(first: dict[float, str], second: dict[float, str], max_difference: float) -> list[tuple[float, float]]:
    """TUM's associate.py, verbatim in algorithm (the reference implementation)."""
    first_keys, second_keys = list(first), list(second)
    potential = [(abs(a - b), a, b) for a in first_keys for b in second_keys if abs(a - b) < max_difference]
    potential.sort()
    matches = []
    for _, a, b in potential:
        if a in first_keys and b in second_keys:
            first_keys.remove(a)
            second_keys.remove(b)
            matches.append((a, b))
    matches.sort()
    return matches


def test_associate_equals_tums_associate_py():
    rng = np.random.default_rng(3)
    for trial in range(20):
        a = np.unique(np.round(np.cumsum(rng.uniform(0.0, 0.05, 60)) + 100.0, 6))
        b = np.unique(np.round(np.cumsum(rng.uniform(0.0, 0.05, 70)) + 100.0, 6))
        got = [(a[i], b[j]) for i, j in associate(a, b, 0.02)]
        assert got == _associate_py(dict.fromkeys(a, ""), dict.fromkeys(b, ""), 0.02), trial
    # nearest wins even when a farther candidate comes first; the window is strict
    assert associate([1.0], [0.985, 1.004]) == [(0, 1)]
    assert associate([1.0], [1.02]) == []


def test_quaternion_matrix_equals_scipy():
    rng = np.random.default_rng(0)
    for q in rng.normal(size=(50, 4)) * 3.0:
        assert np.allclose(quaternion_matrix(*q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


def test_tum_folder_is_read_with_nearest_poses(tmp_path):
    views = synthetic_views(3, unit=1.0 / 5000.0)
    spec = write_tum_folder(views, tmp_path)
    assert detect_layout(tmp_path) == "tum"
    fs = read_frames(tmp_path, intrinsics=spec)
    assert fs.layout == "tum" and fs.depth_scale == 5000 and len(fs) == 3
    assert fs.intrinsics == K  # width and height from the images, as the JSON gives none
    assert any("1 of 4 colour image(s) had no depth image" in n for n in fs.notes)
    for v, w in zip(views, fs.views(), strict=True):
        assert np.allclose(w.camera.T_world_from_camera, v.camera.T_world_from_camera, atol=1e-12)  # not a decoy
        assert np.array_equal(w.color, v.color)
        assert np.array_equal(w.depth, v.depth)  # depth in 1/5000 m steps round-trips exactly
    # default intrinsics: ROS 525/525/319.5/239.5 at 640x480, or a Freiburg calibration by name
    assert resolve_intrinsics("fr2") == CameraIntrinsics(640, 480, *FREIBURG_INTRINSICS["fr2"])
    with pytest.raises(FormatError, match=r"rgb/1305031102\.000000\.png: image is 64x48 but the intrinsics are 640x480"):
        read_frames(tmp_path)
    assert read_frames(tmp_path, layout="tum", intrinsics=K).intrinsics == K
    assert DEFAULT_INTRINSICS == (525.0, 525.0, 319.5, 239.5)


def test_tum_pose_outside_the_window_leaves_the_frame_out(tmp_path):
    views = synthetic_views(2, unit=1.0 / 5000.0)
    spec = write_tum_folder(views, tmp_path, with_decoys=False)
    gt = tmp_path / "groundtruth.txt"
    lines = gt.read_text().splitlines()
    t, rest = lines[-1].split(" ", 1)
    lines[-1] = f"{float(t) + 0.05:.6f} {rest}"  # the second frame's pose is now 54 ms from its depth
    gt.write_text("\n".join(lines) + "\n")
    fs = read_frames(tmp_path, intrinsics=spec)
    assert len(fs) == 1 and any("no groundtruth pose" in n for n in fs.notes)


def test_redwood_folder_with_open3d_intrinsics(tmp_path):
    views = synthetic_views(3, unit=1e-3)
    write_redwood_folder(views, tmp_path)
    assert detect_layout(tmp_path) == "redwood"
    fs = read_frames(tmp_path)
    assert fs.layout == "redwood" and fs.depth_scale == 1000 and fs.intrinsics == K
    for v, w in zip(views, fs.views(), strict=True):
        assert np.array_equal(w.camera.T_world_from_camera, v.camera.T_world_from_camera)
        assert np.array_equal(w.color, v.color) and np.array_equal(w.depth, v.depth)


def test_redwood_reads_jpg_colour(tmp_path):
    views = synthetic_views(2, unit=1e-3)
    smooth = [RenderedView(v.camera, np.broadcast_to(np.array([200, 40, 90], np.uint8), v.color.shape), v.depth,
                           v.instance, v.semantic, v.normal) for v in views]
    write_redwood_folder(smooth, tmp_path, color_suffix=".jpg")
    color = read_frames(tmp_path).load(1).color
    assert color.shape == (48, 64, 3) and np.abs(color.astype(int) - [200, 40, 90]).max() <= 3


def test_log_trajectory_written_by_open3d(tmp_path):
    import open3d as o3d

    rng = np.random.default_rng(5)
    poses = [_pose(rng) for _ in range(4)]
    params = []
    for T in poses:
        p = o3d.camera.PinholeCameraParameters()
        p.intrinsic = o3d.camera.PinholeCameraIntrinsic(64, 48, 50.0, 50.0, 31.5, 23.5)
        p.extrinsic = np.linalg.inv(T)  # Open3D keeps T_camera_from_world and writes its inverse
        params.append(p)
    traj = o3d.camera.PinholeCameraTrajectory()
    traj.parameters = params
    o3d.io.write_pinhole_camera_trajectory(str(tmp_path / "t.log"), traj)
    got = read_log_trajectory(tmp_path / "t.log")  # 8 decimals: re-orthonormalised
    assert len(got) == 4
    for T, G in zip(poses, got, strict=True):
        assert np.allclose(G, T, atol=2e-8)
        assert np.allclose(G[:3, :3].T @ G[:3, :3], np.eye(3), atol=1e-12)


def test_open3d_intrinsic_json_and_plain_json(tmp_path):
    import open3d as o3d

    o3d.io.write_pinhole_camera_intrinsic(str(tmp_path / "k.json"),
                                          o3d.camera.PinholeCameraIntrinsic(640, 480, 517.3, 516.5, 318.6, 255.3))
    assert resolve_intrinsics(tmp_path / "k.json") == CameraIntrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)
    (tmp_path / "p.json").write_text(json.dumps({"fx": 500, "fy": 501, "cx": 10.5, "cy": 11.5}))
    assert resolve_intrinsics(str(tmp_path / "p.json"), (32, 24)) == CameraIntrinsics(32, 24, 500, 501, 10.5, 11.5)
    (tmp_path / "bad.json").write_text(json.dumps({"fx": 500, "fy": 501, "cx": 10.5}))
    with pytest.raises(FormatError, match=r"bad\.json.*missing cy"):
        resolve_intrinsics(tmp_path / "bad.json", (32, 24))
    with pytest.raises(FormatError, match=r"nope\.json.*not found"):
        resolve_intrinsics(tmp_path / "nope.json")


# ----------------------------------------------------------------------------------- errors


@pytest.fixture
def frames_dir(tmp_path) -> Path:
    write_frames(synthetic_views(2), tmp_path / "f")
    return tmp_path / "f"


def test_wrong_image_size_names_the_file(frames_dir):
    _png(frames_dir / "color/000001.png", np.zeros((40, 64, 3), np.uint8))
    with pytest.raises(FormatError, match=r"color/000001\.png: image is 64x40 but the intrinsics are 64x48"):
        read_frames(frames_dir)


def test_8_bit_depth_names_the_file(frames_dir):
    _png(frames_dir / "depth/000000.png", np.full((48, 64), 7, np.uint8))
    with pytest.raises(FormatError, match=r"depth/000000\.png: depth image has mode L \(8-bit\).*16-bit"):
        read_frames(frames_dir)


def test_missing_files_and_poses_name_the_file(frames_dir, tmp_path):
    (frames_dir / "color/000001.png").unlink()
    with pytest.raises(FormatError, match=r"color/000001\.png: colour image not found"):
        read_frames(frames_dir)
    doc = json.loads((frames_dir / "frames.json").read_text())
    del doc["frames"][0]["T_world_from_camera"]
    (frames_dir / "frames.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=r"frames\.json: frames\[0\]: missing 'T_world_from_camera'"):
        read_frames(frames_dir)
    doc["frames"] = []
    (frames_dir / "frames.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=r"frames\.json: no frames"):
        read_frames(frames_dir)
    # TUM without groundtruth.txt, Redwood with a short trajectory
    views = synthetic_views(2, unit=1e-3)
    write_tum_folder(views, tmp_path / "tum")
    (tmp_path / "tum/groundtruth.txt").unlink()
    with pytest.raises(FormatError, match=r"groundtruth\.txt: not found"):
        read_frames(tmp_path / "tum", intrinsics=K)
    write_redwood_folder(views, tmp_path / "rw")
    log = tmp_path / "rw/trajectory.log"
    log.write_text("\n".join(log.read_text().splitlines()[:5]) + "\n")
    with pytest.raises(FormatError, match=r"trajectory\.log: 1 pose\(s\) for 2 frame\(s\)"):
        read_frames(tmp_path / "rw")


def test_unreadable_pose_lines_name_file_and_line(tmp_path):
    views = synthetic_views(2, unit=1e-3)
    write_tum_folder(views, tmp_path / "tum")
    gt = tmp_path / "tum/groundtruth.txt"
    lines = gt.read_text().splitlines()
    lines[4] = "1305031102.014 0.1 0.2 zero 0 0 0 1"
    gt.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"groundtruth\.txt: line 5: expected 'timestamp tx ty tz qx qy qz qw'"):
        read_frames(tmp_path / "tum", intrinsics=K)
    write_redwood_folder(views, tmp_path / "rw")
    log = tmp_path / "rw/trajectory.log"
    lines = log.read_text().splitlines()
    lines[7] = "0.1 0.2 0.3"
    log.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"trajectory\.log: line 8: expected 4 numbers"):
        read_frames(tmp_path / "rw")
    lines[7] = "0 0 0 1"
    lines[6] = "0 0 2 0"  # a row that breaks the rotation
    log.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"trajectory\.log: line 6: the rotation part is not a proper rotation"):
        read_frames(tmp_path / "rw")


def test_unknown_layout_lists_what_each_layout_needs(tmp_path):
    (tmp_path / "color").mkdir()
    with pytest.raises(FormatError, match=r"cannot tell the layout.*frames\.json.*rgb\.txt and depth\.txt.*\*\.log"):
        read_frames(tmp_path)
    with pytest.raises(FormatError, match="not a folder"):
        read_frames(tmp_path / "missing")
    with pytest.raises(FormatError, match=r"frames\.json.*not found"):
        read_frames(tmp_path, layout="tabletop")


def test_decode_depth_keeps_zero_invalid():
    raw = np.array([[0, 1, 65535]], np.uint16)
    d = decode_depth(raw, 1000.0)
    assert d.dtype == np.float32 and d[0, 0] == 0 and d[0, 1] == np.float32(1.0) * np.float32(0.001)
    assert d[0, 2] == pytest.approx(65.535)


# ----------------------------------------------------------------------------------- which files


def test_redwood_trajectory_choice(tmp_path):
    views = synthetic_views(2, unit=1e-3)
    write_redwood_folder(views, tmp_path / "rw")
    log = tmp_path / "rw/trajectory.log"
    other = [v.camera.T_world_from_camera.copy() for v in views]
    for T in other:
        T[:3, 3] += 0.25
    text = []
    for i, T in enumerate(other):
        text += [f"{i} {i} {i + 1}", *(" ".join(repr(float(x)) for x in row) for row in T)]
    (tmp_path / "rw/odometry.log").write_text("\n".join(text) + "\n")
    with pytest.raises(FormatError, match=r"several \*\.log files \(odometry\.log, trajectory\.log\).*--trajectory"):
        read_frames(tmp_path / "rw")
    for chosen, poses in ((log, [v.camera.T_world_from_camera for v in views]), (tmp_path / "rw/odometry.log", other)):
        fs = read_frames(tmp_path / "rw", trajectory=chosen)
        assert fs.trajectory == chosen
        assert all(np.array_equal(c.T_world_from_camera, T) for c, T in zip(fs.cameras, poses, strict=True))
    # a trajectory outside the folder: the folder needs no *.log of its own
    moved = tmp_path / "poses.log"
    log.rename(moved)
    (tmp_path / "rw/odometry.log").unlink()
    assert read_frames(tmp_path / "rw", trajectory=moved).trajectory == moved
    with pytest.raises(FormatError, match=r"missing\.log: trajectory file not found"):
        read_frames(tmp_path / "rw", trajectory=tmp_path / "missing.log")
    write_frames(views, tmp_path / "ours")
    with pytest.raises(FormatError, match="keeps its poses in frames.json"):
        read_frames(tmp_path / "ours", trajectory=moved)


def test_redwood_intrinsics_file_choice(tmp_path):
    views = synthetic_views(2, unit=1e-3)
    folder = write_redwood_folder(views, tmp_path / "rw")
    standard = folder / "camera_intrinsic.json"
    fs = read_frames(folder)
    assert fs.intrinsics_source == f"file {standard}" and fs.intrinsics == K
    # any other name: the one intrinsics JSON is used (plain fx/fy/cx/cy too, size from the images)
    renamed = folder / "d435_calibration.json"
    standard.rename(renamed)
    (folder / "config.json").write_text(json.dumps({"voxel_size": 0.01}))  # not intrinsics: passed over, noted
    fs = read_frames(folder)
    assert fs.intrinsics_source == f"file {renamed}" and fs.intrinsics == K
    assert any("config.json holds no intrinsics" in n for n in fs.notes)
    (folder / "plain.json").write_text(json.dumps({"fx": 40.0, "fy": 40.0, "cx": 31.5, "cy": 23.5}))
    with pytest.raises(FormatError, match=r"several intrinsics files \(d435_calibration\.json, plain\.json\).*--intrinsics"):
        read_frames(folder)
    assert read_frames(folder, intrinsics=folder / "plain.json").intrinsics == CameraIntrinsics(64, 48, 40.0, 40.0, 31.5, 23.5)
    assert read_frames(folder, intrinsics=folder / "plain.json").intrinsics_source == f"file {folder / 'plain.json'}"
    (folder / "plain.json").unlink()
    # named like intrinsics but unreadable as such: an error, never the default
    (folder / "intrinsic_left.json").write_text(json.dumps({"focal": 40.0}))
    with pytest.raises(FormatError, match=r"intrinsic_left\.json: named like an intrinsics file but holds no intrinsics"):
        read_frames(folder)
    (folder / "intrinsic_left.json").unlink()
    renamed.unlink()
    # no intrinsics file at all: the built-in default, named as such (and here the wrong size: an error)
    with pytest.raises(FormatError, match="image is 64x48 but the intrinsics are 640x480"):
        read_frames(folder)
    from scene_gen.fusion.intrinsics import DEFAULT_INTRINSICS_NAME, find_intrinsics_file

    assert find_intrinsics_file(folder)[0] is None and DEFAULT_INTRINSICS_NAME.startswith("built-in default")


def test_tum_sources_and_trajectory_override(tmp_path):
    views = synthetic_views(2, unit=1.0 / 5000.0)
    spec = write_tum_folder(views, tmp_path, with_decoys=False)
    fs = read_frames(tmp_path, intrinsics=spec)
    assert fs.trajectory == tmp_path / "groundtruth.txt" and fs.intrinsics_source == f"file {spec}"
    alt = tmp_path / "slam_poses.txt"
    lines = (tmp_path / "groundtruth.txt").read_text().splitlines()
    shifted = []
    for line in lines:
        if line.startswith("#"):
            shifted.append(line)
            continue
        f = line.split()
        shifted.append(" ".join([f[0], str(float(f[1]) + 1.0), *f[2:]]))
    alt.write_text("\n".join(shifted) + "\n")
    moved = read_frames(tmp_path, intrinsics=spec, trajectory=alt)
    assert moved.trajectory == alt
    for a, b in zip(fs.cameras, moved.cameras, strict=True):
        assert np.allclose(b.T_world_from_camera[:3, 3] - a.T_world_from_camera[:3, 3], [1.0, 0.0, 0.0])
    with pytest.raises(FormatError, match="image is 64x48 but the intrinsics are 640x480"):  # fr1 is 640x480
        read_frames(tmp_path, intrinsics="fr1")
    from scene_gen.fusion.intrinsics import describe_spec

    assert describe_spec("FR1") == "TUM Freiburg calibration fr1"
