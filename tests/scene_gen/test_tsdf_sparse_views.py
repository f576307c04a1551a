"""A view whose only in-range depth is a sliver at the image border touches no TSDF block in Open3D
(which raised "No block is touched" and killed a whole `generate` run at scene 39 of 300): it is skipped
like an empty view, and fusion goes on with the next views."""

from __future__ import annotations

import numpy as np

from scene_gen.fusion.tsdf import TsdfFuser, TsdfSettings
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView

#: The measured view (scene id39 of `generate --seed 7 --num-scenes 300 sensor.width=424 sensor.height=240
#: sensor.num_views=6`, view 1): (row, column, z-depth m) of its only valid pixels, and its pose.
PIXELS = [(98, 420, 0.4804), (98, 421, 0.4804), (99, 421, 0.476), (99, 422, 0.4753), (99, 423, 0.4741),
          (100, 421, 0.4728), (100, 422, 0.4734), (100, 423, 0.4728), (101, 422, 0.4703), (101, 423, 0.4703),
          (102, 421, 0.4685), (102, 422, 0.4672), (102, 423, 0.4703), (103, 422, 0.4672), (103, 423, 0.4685),
          (104, 422, 0.4624), (104, 423, 0.4648), (105, 423, 0.4565), (106, 423, 0.4571), (107, 423, 0.4519),
          (109, 423, 0.4462)]
T_WORLD_FROM_CAMERA = [[0.432832, 0.5417, -0.720568, 0.123601], [0.901475, -0.26009, 0.345972, -0.18537],
                       [-0.0, -0.799321, -0.600904, 0.950043], [0.0, 0.0, 0.0, 1.0]]


def _pose(T) -> np.ndarray:
    T = np.array(T, np.float64)
    u, _, vt = np.linalg.svd(T[:3, :3])  # the rounded rotation, made exactly orthonormal again
    T[:3, :3] = u @ vt
    return T


def _view(depth: np.ndarray, T=None) -> RenderedView:
    h, w = depth.shape
    cam = Camera("v", CameraIntrinsics(w, h, 223.4014, 223.4014, 211.5, 119.5), _pose(np.eye(4) if T is None else T))
    return RenderedView(cam, np.full((h, w, 3), 128, np.uint8), depth, np.zeros((h, w), np.int32),
                        np.zeros((h, w), np.int32), np.zeros((h, w, 3), np.float32))


def test_a_border_sliver_of_depth_is_skipped_and_fusion_goes_on():
    sliver = np.zeros((240, 424), np.float32)
    for row, col, z in PIXELS:
        sliver[row, col] = z
    fuser = TsdfFuser(TsdfSettings())
    assert fuser.filtered_depth(sliver).max() > 0  # the pre-filter keeps it: Open3D gets in-range depth
    assert fuser.integrate(_view(sliver, T_WORLD_FROM_CAMERA)) is False
    wall = np.full((240, 424), 0.8, np.float32)  # a plane 0.8 m ahead
    assert fuser.integrate(_view(wall)) is True
    points = fuser.extract()
    assert len(points.xyz) > 1000 and np.allclose(np.median(points.xyz[:, 2]), 0.8, atol=0.01)
