"""Issue 20, Done-when 3: a real-frames folder laid out as Open3D's Redwood samples fuses levelled.

The folder is rendered by the project's own sensor (raycast renderer, D435i noise) from a composed scene
with its room (floor, walls, ceiling), then moved into a Redwood-like trajectory frame: floor along -y at
y = 0.13, turned 37 degrees about the vertical. It holds color/*.jpg, depth/*.png (uint16 mm), two *.log
files (the trajectory and a drifted odometry log of the same format) and its intrinsics under a
non-standard name (`intrinsic_d435i.json`, written by Open3D). The checks of the levelled cloud use the
ground truth (the scene's own floor) and a plain least-squares fit, not the levelling code.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from loaders.toscene.reader import ExtraKeyWarning, read_scene
from scene_gen.dataset.config import resolve_generate_config
from scene_gen.fusion.cli import TRANSFORM_KEY
from scene_gen.scenes.compose import compose_scene
from scene_gen.sensor.config import SensorConfig
from scene_gen.sensor.scan import scan_scene
from toolkit.cli.main import main

SMALL = ("sensor.width=424", "sensor.height=240")
FLOOR_Y = 0.13


def redwood_frame() -> np.ndarray:
    """T_trajectory_from_world: world +z -> trajectory -y, the floor z = 0 -> the plane y = 0.13, a yaw of 37 deg."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("x", 90, degrees=True).as_matrix() @ Rotation.from_euler("z", 37, degrees=True).as_matrix()
    T[:3, 3] = (0.42, FLOOR_Y, -1.3)
    return T


def write_log(path: Path, poses) -> None:
    """A Redwood / Open3D .log: per frame 'i i i+1' then the 4 rows of T_world_from_camera."""
    lines = []
    for i, T in enumerate(poses):
        lines.append(f"{i} {i} {i + 1}")
        lines += [" ".join(f"{float(x):.10f}" for x in row) for row in T]
    path.write_text("\n".join(lines) + "\n")


def write_real_folder(views, folder: Path, T_traj_from_world: np.ndarray) -> dict[str, Path]:
    """Redwood layout: color/*.jpg, depth/*.png (mm), trajectory.log, odometry.log, intrinsic_d435i.json."""
    import open3d as o3d

    (folder / "color").mkdir(parents=True)
    (folder / "depth").mkdir()
    poses = []
    for i, v in enumerate(views):
        Image.fromarray(v.color).save(folder / f"color/{i:06d}.jpg", quality=95)
        raw = np.rint(v.depth.astype(np.float64) * 1000.0).astype(np.uint16)
        Image.fromarray(raw).save(folder / f"depth/{i:06d}.png")
        poses.append(T_traj_from_world @ v.camera.T_world_from_camera)
    write_log(folder / "trajectory.log", poses)
    drift = [T.copy() for T in poses]
    for i, T in enumerate(drift):  # frame-to-frame odometry drifts: 2 cm and 1 degree per frame
        T[:3, 3] += 0.02 * i
        T[:3, :3] = Rotation.from_euler("y", i, degrees=True).as_matrix() @ T[:3, :3]
    write_log(folder / "odometry.log", drift)
    k = views[0].camera.intrinsics
    o3d.io.write_pinhole_camera_intrinsic(str(folder / "intrinsic_d435i.json"),
                                          o3d.camera.PinholeCameraIntrinsic(k.width, k.height, k.fx, k.fy, k.cx, k.cy))
    return {"trajectory": folder / "trajectory.log", "odometry": folder / "odometry.log",
            "intrinsics": folder / "intrinsic_d435i.json"}


@pytest.fixture(scope="module")
def real_folder(tmp_path_factory):
    cfg = resolve_generate_config("vanilla", None, SMALL)
    scene = compose_scene("id0", 5, cfg.scene).scene  # unsettled: levelling needs the floor, not the physics
    sensor = replace(cfg.sensor, num_views=6)
    assert isinstance(sensor, SensorConfig)
    views = [v.measured for v in scan_scene(scene, sensor, seed=3)]
    folder = tmp_path_factory.mktemp("redwood") / "scan"
    T = redwood_frame()
    files = write_real_folder(views, folder, T)
    return scene, folder, files, T


#: 8 mm voxels and 2.5 m range keep each fusion of the room a few seconds long
FAST = ("--voxel", "0.008", "--depth-max", "2.5")


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(["fuse", *argv, *FAST])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _load(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _lstsq_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    c = points.mean(axis=0)
    n = np.linalg.svd(points - c, full_matrices=False)[2][2]
    return (n if n[2] > 0 else -n), c


def test_redwood_folder_fuses_levelled_floor_at_z0(real_folder, tmp_path, capsys):
    scene, folder, files, T_traj_from_world = real_folder
    out = tmp_path / "level.npz"
    rc, stdout, err = _run(capsys, str(folder), "--out", str(out), "--trajectory", str(files["trajectory"]),
                           "--intrinsics", str(files["intrinsics"]), "--depth-filter", "bilateral",
                           "--filter-sigma", "0.03", "--level", "--no-progress")
    assert rc == 0, err
    # the summary names the intrinsics file, the depth scale and the trajectory used, and the levelling
    assert f"intrinsics: file {files['intrinsics']} (424x240" in stdout
    assert "depth scale: 1000 units per metre (the redwood layout's)" in stdout
    assert f"trajectory: {files['trajectory']}" in stdout
    assert "level: support plane = the lowest of" in stdout and f"level: {TRANSFORM_KEY} = [[" in stdout
    arrays = _load(out)
    assert list(arrays) == ["xyz", "color", "normal", TRANSFORM_KEY] and arrays["xyz"].dtype == np.float32
    T_level = arrays[TRANSFORM_KEY]
    with warnings.catch_warnings():  # the project's reader knows every key fuse writes
        warnings.simplefilter("error", ExtraKeyWarning)
        assert np.array_equal(read_scene(out).extras[TRANSFORM_KEY], T_level)
    # ground truth: which levelled points are floor (back to the scene's world frame through the truth)
    T_world = np.linalg.inv(T_traj_from_world) @ np.linalg.inv(T_level)
    xyz = arrays["xyz"].astype(np.float64)
    world = xyz @ T_world[:3, :3].T + T_world[:3, 3]
    floor = np.abs(world[:, 2]) < 0.02
    assert floor.sum() > 5000
    n, c = _lstsq_plane(xyz[floor])
    tilt = np.degrees(np.arccos(n[2]))
    assert tilt < 1.0, f"floor normal {n} is {tilt:.3f} degrees from +z"
    assert abs(c[2]) < 0.005, f"floor at z = {c[2] * 1e3:.2f} mm"
    assert abs(float(np.median(xyz[floor, 2]))) < 0.005
    # the recorded transform is a pure levelling: the world's up goes to +z (heading free), floor height 0
    up = (T_level @ T_traj_from_world)[:3, :3] @ [0.0, 0.0, 1.0]
    assert np.degrees(np.arccos(np.clip(up[2], -1, 1))) < 1.0
    # the table top stands at its true height above the levelled floor
    top = world[:, 2] > scene.table_top_height - 0.01
    top &= (world[:, 2] < scene.table_top_height + 0.01) & (np.abs(world[:, :2]).max(axis=1) < 0.2)
    assert top.sum() > 500 and abs(float(np.median(xyz[top, 2])) - scene.table_top_height) < 0.008
    # levelling is a rigid map of the unlevelled cloud: --no-level output, moved by the recorded T, is the same cloud
    raw_out = tmp_path / "raw.npz"
    rc, stdout, err = _run(capsys, str(folder), "--out", str(raw_out), "--trajectory", str(files["trajectory"]),
                           "--intrinsics", str(files["intrinsics"]), "--no-level", "--no-progress")
    assert rc == 0, err
    assert "level: off (--no-level)" in stdout
    raw = _load(raw_out)
    assert np.array_equal(raw[TRANSFORM_KEY], np.eye(4)) and len(raw["xyz"]) == len(xyz)
    assert abs(float(np.median(raw["xyz"][floor_of(raw["xyz"], T_traj_from_world), 1])) - FLOOR_Y) < 0.005
    moved = (raw["xyz"].astype(np.float64) @ T_level[:3, :3].T + T_level[:3, 3]).astype(np.float32)
    order = np.lexsort((moved[:, 2], moved[:, 1], moved[:, 0]))
    assert np.array_equal(moved[order], arrays["xyz"])
    assert np.allclose(raw["normal"][order] @ T_level[:3, :3].T, arrays["normal"], atol=1e-6)
    assert np.array_equal(raw["color"][order], arrays["color"])


def floor_of(xyz_traj: np.ndarray, T_traj_from_world: np.ndarray) -> np.ndarray:
    """Mask of the trajectory-frame points that are floor in the scene's world frame (|z| < 2 cm)."""
    T = np.linalg.inv(T_traj_from_world)
    return np.abs(xyz_traj.astype(np.float64) @ T[2, :3] + T[2, 3]) < 0.02


def test_two_logs_without_trajectory_is_one_error_naming_both(real_folder, tmp_path, capsys):
    _, folder, files, _ = real_folder
    out = tmp_path / "o.npz"
    rc, stdout, err = _run(capsys, str(folder), "--out", str(out), "--intrinsics", str(files["intrinsics"]))
    assert rc == 2 and stdout == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "odometry.log" in lines[0] and "trajectory.log" in lines[0]
    assert "--trajectory" in lines[0] and not out.exists()


def test_the_one_nonstandard_intrinsics_file_is_used_and_named(real_folder, tmp_path, capsys):
    _, folder, files, _ = real_folder
    out = tmp_path / "o.npz"
    rc, stdout, err = _run(capsys, str(folder), "--out", str(out), "--trajectory", str(files["trajectory"]),
                           "--no-level", "--depth-filter", "off", "--max-frames", "2", "--no-progress")
    assert rc == 0, err
    assert f"intrinsics: file {files['intrinsics']} (424x240" in stdout  # not the 640x480 built-in default
    assert "depth filter: off" in stdout


def test_several_intrinsics_files_are_an_error_listing_them(real_folder, tmp_path, capsys):
    _, folder, files, _ = real_folder
    second = folder / "intrinsic_copy.json"
    second.write_bytes(files["intrinsics"].read_bytes())
    try:
        rc, stdout, err = _run(capsys, str(folder), "--out", str(tmp_path / "o.npz"), "--trajectory",
                               str(files["trajectory"]))
    finally:
        second.unlink()
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1
    assert "intrinsic_copy.json" in lines[0] and "intrinsic_d435i.json" in lines[0] and "--intrinsics" in lines[0]


def test_the_odometry_log_chosen_explicitly_is_what_is_used(real_folder, tmp_path, capsys):
    _, folder, files, _ = real_folder
    out = tmp_path / "odo.npz"
    rc, stdout, err = _run(capsys, str(folder), "--out", str(out), "--trajectory", str(files["odometry"]),
                           "--intrinsics", str(files["intrinsics"]), "--no-level", "--max-frames", "2", "--no-progress")
    assert rc == 0, err
    assert f"trajectory: {files['odometry']}" in stdout
    ref = tmp_path / "traj.npz"
    assert _run(capsys, str(folder), "--out", str(ref), "--trajectory", str(files["trajectory"]), "--intrinsics",
                str(files["intrinsics"]), "--no-level", "--max-frames", "2", "--no-progress")[0] == 0
    assert not np.array_equal(_load(out)["xyz"][:100], _load(ref)["xyz"][:100])  # the drifted poses moved the cloud


@pytest.fixture(scope="module")
def table_only_folder(tmp_path_factory):
    """A scan that sees a table top and its objects but no floor: no room, no floor slab, no chairs, and of
    the table only its top slab (legs and bases end near the floor, a plane of their own)."""
    cfg = resolve_generate_config("vanilla", None, (*SMALL, "scene.room=false", "scene.floor=false", "scene.chairs=[0,0]"))
    scene = compose_scene("id0", 8, cfg.scene).scene

    def bottom(e):
        v = np.asarray(e.asset.vertices, np.float64)
        return float((v @ e.T_world_from_object[:3, :3].T + e.T_world_from_object[:3, 3])[:, 2].min())

    scene = replace(scene, background=tuple(b for b in scene.background if bottom(b) > scene.table_top_height - 0.1))
    assert scene.background  # the top slab
    views = [v.measured for v in scan_scene(scene, replace(cfg.sensor, num_views=4), seed=1)]
    folder = tmp_path_factory.mktemp("table_only") / "scan"
    T = redwood_frame()
    files = write_real_folder(views, folder, T)
    return scene, folder, files, T


def test_only_a_table_top_visible_goes_to_plane_height(table_only_folder, tmp_path, capsys):
    # decided: the table top is then the lowest (the only) horizontal plane: it goes to z = --plane-height
    # (default 0, and the summary says the floor is not at z = 0); --plane-height H puts the unseen floor there
    scene, folder, files, T_traj_from_world = table_only_folder
    common = ("--trajectory", str(files["trajectory"]), "--intrinsics", str(files["intrinsics"]), "--no-progress")
    h = scene.table_top_height
    for height, expected in ((None, 0.0), (h, h)):
        out = tmp_path / f"t{height}.npz"
        rc, stdout, err = _run(capsys, str(folder), "--out", str(out), *common,
                               *(["--plane-height", str(height)] if height is not None else []))
        assert rc == 0, err
        assert "level: support plane = the only horizontal plane found" in stdout and "--plane-height" in stdout
        arrays = _load(out)
        T_world = np.linalg.inv(T_traj_from_world) @ np.linalg.inv(arrays[TRANSFORM_KEY])
        xyz = arrays["xyz"].astype(np.float64)
        world = xyz @ T_world[:3, :3].T + T_world[:3, 3]
        top = (np.abs(world[:, 2] - h) < 0.01) & (np.abs(world[:, :2]).max(axis=1) < 0.25)
        assert top.sum() > 500
        n, c = _lstsq_plane(xyz[top])
        assert np.degrees(np.arccos(n[2])) < 1.0 and abs(c[2] - expected) < 0.005
    # --plane-height needs --level
    rc, _, err = _run(capsys, str(folder), "--out", str(tmp_path / "x.npz"), *common, "--no-level", "--plane-height", "0.7")
    assert rc == 2 and "--plane-height given with --no-level" in err and not (tmp_path / "x.npz").exists()


def _ceiling_views(n: int = 6, z: float = 2.6):
    """Cameras orbiting at 1.2 m, looking up at a grey ceiling z = 2.6 (exact z-depth per pixel)."""
    from scene_gen.sensor.trajectory import look_at
    from toolkit.contracts import Camera, CameraIntrinsics, RenderedView

    k = CameraIntrinsics(48, 36, 40.0, 40.0, 23.5, 17.5)
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, float)], axis=-1)
    views = []
    for a in np.linspace(0.0, 2 * np.pi, n, endpoint=False):
        T = look_at(np.array([np.cos(a), np.sin(a), 1.2]), np.array([0.0, 0.0, z]))
        dz = rays @ T[:3, :3].T[:, 2]
        depth = np.where(dz > 1e-6, (z - T[2, 3]) / np.maximum(dz, 1e-6), 0.0)
        depth = np.where(depth < 3.0, depth, 0.0).astype(np.float32)
        shape = depth.shape
        views.append(RenderedView(Camera(f"c{len(views)}", k, T), np.full((*shape, 3), 200, np.uint8), depth,
                                  np.full(shape, -1), np.full(shape, -1), np.zeros((*shape, 3), np.float32)))
    return views


def test_no_support_plane_exits_2_naming_the_folder_and_writes_nothing(tmp_path, capsys):
    from scene_gen.fusion.frames import write_frames

    write_frames(_ceiling_views(), tmp_path / "ceiling")
    out = tmp_path / "o.npz"
    rc = main(["fuse", str(tmp_path / "ceiling"), "--out", str(out), "--voxel", "0.01"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and not out.exists()
    assert str(tmp_path / "ceiling") in err[0] and "--level found no support plane" in err[0] and "--no-level" in err[0]
    assert main(["fuse", str(tmp_path / "ceiling"), "--out", str(out), "--voxel", "0.01", "--no-level", "--quiet"]) == 0
    with np.load(out) as z:
        assert abs(float(np.median(z["xyz"][:, 2])) - 2.6) < 0.01  # the frames' own frame: the ceiling stays up
