"""loaders.rgbd.frame: back-projection, reading a frame, levelling one frame, the mask image.

Checked against independent computations: projecting the back-projected points with K gives their
pixels again; a known camera pose above a floor and a table is recovered up to a turn about z; the
mask image puts each value at its point's pixel.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from loaders.rgbd.frame import (
    RGBDFrame,
    backproject,
    frame_folder_pairs,
    frame_points,
    level_frame,
    mask_image,
    read_frame,
)
from loaders.rgbd.images import encode_depth, png_bytes
from toolkit.contracts import CameraIntrinsics
from toolkit.errors import FormatError

K = CameraIntrinsics(64, 48, 50.0, 52.0, 31.5, 23.5)


def test_backproject_inverts_the_projection():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.3, 2.0, (K.height, K.width)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = 0
    pixel, xyz = backproject(depth, K)
    assert np.array_equal(pixel, np.flatnonzero(depth.ravel() > 0))
    u = K.fx * xyz[:, 0] / xyz[:, 2] + K.cx
    v = K.fy * xyz[:, 1] / xyz[:, 2] + K.cy
    assert np.allclose(u, pixel % K.width, atol=1e-4) and np.allclose(v, pixel // K.width, atol=1e-4)
    assert np.array_equal(xyz[:, 2], depth.ravel()[pixel])


def _write(tmp_path, depth_m, scale, json_scale=None):
    (tmp_path / "color").mkdir(parents=True, exist_ok=True)
    (tmp_path / "depth").mkdir(parents=True, exist_ok=True)
    color = np.full((K.height, K.width, 3), 90, np.uint8)
    (tmp_path / "color" / "f.png").write_bytes(png_bytes(color))
    (tmp_path / "depth" / "f.png").write_bytes(png_bytes(encode_depth(depth_m, scale)))
    doc = {"width": K.width, "height": K.height, "fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy}
    if json_scale is not None:
        doc["depth_scale"] = json_scale
    (tmp_path / "intr.json").write_text(json.dumps(doc))
    return tmp_path


def test_read_frame_depth_scale_from_json_argument_and_default(tmp_path):
    depth = np.full((K.height, K.width), 1.2345, np.float32)
    root = _write(tmp_path, depth, 10000.0, json_scale=10000)
    f = read_frame(root / "color" / "f.png", root / "depth" / "f.png", root / "intr.json")
    assert np.allclose(f.depth, 1.2345, atol=1e-6) and f.intrinsics == K
    g = read_frame(root / "color" / "f.png", root / "depth" / "f.png", root / "intr.json", depth_scale=1000)
    assert np.allclose(g.depth, 12.345, atol=1e-5)  # the argument wins over the JSON
    mm = np.full((K.height, K.width), 1.25, np.float32)  # 1250 mm exactly
    root2 = _write(tmp_path / "b", mm, 1000.0)
    h = read_frame(root2 / "color" / "f.png", root2 / "depth" / "f.png", root2 / "intr.json")
    assert np.allclose(h.depth, 1.25, atol=1e-6)  # no depth_scale anywhere: millimetres
    h10 = read_frame(root2 / "color" / "f.png", root2 / "depth" / "f.png", root2 / "intr.json", depth_scale=10000)
    assert np.allclose(h10.depth, 0.125, atol=1e-6)
    pairs, intr = frame_folder_pairs(root)
    assert [s for s, _, _ in pairs] == ["f"] and intr.name == "intr.json"


def test_frame_folder_errors_name_the_folder(tmp_path):
    with pytest.raises(FormatError, match="no color/ folder"):
        frame_folder_pairs(tmp_path)
    root = _write(tmp_path, np.ones((K.height, K.width), np.float32), 1000.0)
    Image.fromarray(np.zeros((K.height, K.width, 3), np.uint8)).save(root / "color" / "g.png")
    with pytest.raises(FormatError, match=r"frames g lack"):
        frame_folder_pairs(root)


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_from_camera of an OpenCV camera (x right, y down, z forward) at eye looking at target, no roll."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = eye
    return T


def _render_planes(T_world_from_camera: np.ndarray, k: CameraIntrinsics, table_z: float, table_half: float):
    """Exact z-depth of a floor (z = 0) and a table top (z = table_z, |x|, |y| < table_half) seen by a camera."""
    v, u = np.mgrid[0:k.height, 0:k.width]
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, float)], -1).reshape(-1, 3)
    R, t = T_world_from_camera[:3, :3], T_world_from_camera[:3, 3]
    d = rays @ R.T
    depth = np.zeros(len(rays))
    for z0, half in ((table_z, table_half), (0.0, None)):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (z0 - t[2]) / d[:, 2]
        hit = (s > 0) & (depth == 0)
        p = t + s[:, None] * d
        if half is not None:
            hit &= (np.abs(p[:, 0]) < half) & (np.abs(p[:, 1]) < half)
        depth[hit] = s[hit]  # z-depth: the ray's z component is 1
    return depth.reshape(k.height, k.width).astype(np.float32)


def test_level_frame_recovers_the_pose_up_to_a_turn_about_z():
    k = CameraIntrinsics(160, 120, 120.0, 120.0, 79.5, 59.5)
    T = look_at(np.array([0.1, -0.9, 1.5]), np.array([0.0, 0.1, 0.75]))
    depth = _render_planes(T, k, 0.75, 0.5)
    rng = np.random.default_rng(1)
    depth = np.where(depth > 0, depth + rng.normal(0, 0.001, depth.shape).astype(np.float32), 0).astype(np.float32)
    pixel, cam = backproject(depth, k)
    lev = level_frame(cam)
    got = cam.astype(np.float64) @ lev.T_world_from_trajectory[:3, :3].T + lev.T_world_from_trajectory[:3, 3]
    want = cam.astype(np.float64) @ T[:3, :3].T + T[:3, 3]
    assert np.percentile(np.abs(got[:, 2] - want[:, 2]), 95) < 0.005  # heights: floor at 0, table at 0.75
    pts = frame_points(RGBDFrame(np.zeros((k.height, k.width, 3), np.uint8), depth, k))
    assert np.allclose(pts.xyz, got, atol=1e-5) and pts.level is not None


def test_mask_image_puts_values_at_pixels():
    depth = np.zeros((K.height, K.width), np.float32)
    depth[5:9, 10:20] = 1.0
    pts = frame_points(RGBDFrame(np.zeros((K.height, K.width, 3), np.uint8), depth, K), level=False)
    values = np.arange(len(pts.pixel)) % 7 + 1
    img = mask_image(pts, values)
    assert img.dtype == np.uint16 and img[5:9, 10:20].ravel().tolist() == values.tolist()
    assert img.sum() == values.sum()


def test_centre_puts_the_table_at_the_origin():
    k = CameraIntrinsics(160, 120, 120.0, 120.0, 79.5, 59.5)
    T = look_at(np.array([0.1, -0.9, 1.5]), np.array([0.0, 0.1, 0.75]))
    depth = _render_planes(T, k, 0.75, 0.5)
    frame = RGBDFrame(np.zeros((k.height, k.width, 3), np.uint8), depth, k)
    kept, centred = frame_points(frame), frame_points(frame, centre=True)
    table = np.abs(centred.xyz[:, 2] - 0.75) < 0.005
    assert table.sum() > 1000 and np.allclose(np.median(centred.xyz[table, :2], axis=0), 0.0, atol=1e-3)
    shift = centred.xyz - kept.xyz  # a pure shift in x, y
    assert np.allclose(shift, shift[0], atol=1e-5) and abs(shift[0, 2]) < 1e-6
