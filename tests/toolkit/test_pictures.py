"""toolkit.vis pictures: the splatter against the pinhole model and a brute-force z-buffer, label and depth
panels, grasp wireframes, the sheet composer, and byte-identical PNGs for the same input."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from toolkit.errors import ContractError
from toolkit.vis import pictures as pc
from toolkit.vis import sheet
from toolkit.vis.rerun_log import GRASP_FAILURE, GRASP_SUCCESS, instance_color
from toolkit.vis.splat import PinholeView, fit_view, intrinsics_for, look_at, orbit_view, splat

WHITE = (255, 255, 255)
RED = (255, 0, 0)
BLUE = (0, 0, 255)


def _camera(width=160, height=120) -> PinholeView:
    """A camera 1 m above (0.1, 0.2, 0) looking straight down, +x of the image along world +x."""
    T = look_at((0.1, 0.2, 1.0), (0.1, 0.2, 0.0), up=(0.0, 1.0, 0.0))
    return PinholeView(intrinsics_for(width, height, 50.0), width, height, T)


def _pixel(view: PinholeView, p) -> tuple[int, int]:
    """(row, col) of world point p by the pinhole model, computed here independently of splat."""
    R, t = view.T_world_from_camera[:3, :3], view.T_world_from_camera[:3, 3]
    c = R.T @ (np.asarray(p, float) - t)
    uvw = view.K @ c
    return int(round(uvw[1] / uvw[2])), int(round(uvw[0] / uvw[2]))


def test_look_at_gives_opencv_axes_and_the_target_projects_to_the_principal_point():
    T = look_at((1.0, -2.0, 1.5), (0.0, 0.0, 0.5))
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    forward = np.array([-1.0, 2.0, -1.0]) / np.sqrt(6)
    assert np.allclose(R[:, 2], forward)
    assert R[2, 1] < 0  # image +y (down) points toward world -z
    assert abs(R[2, 0]) < 1e-12  # image rows are horizontal: no roll
    view = PinholeView(intrinsics_for(200, 100), 200, 100, T)
    uv, z = view.project(np.array([[0.0, 0.0, 0.5]]))
    assert np.allclose(uv[0], [99.5, 49.5]) and np.isclose(z[0], np.sqrt(6))


def test_a_red_point_lands_where_the_camera_model_says():
    view = _camera()
    p = np.array([[0.13, 0.17, 0.05]])
    s = splat(p, np.array([RED], np.uint8), view, point_size=1e-4, shading=0.0)
    row, col = _pixel(view, p[0])
    assert tuple(s.rgb[row, col]) == RED
    assert np.count_nonzero(np.any(s.rgb != WHITE, axis=2)) == 1  # one pixel, nothing else drawn
    assert s.index[row, col] == 0 and np.isclose(s.depth[row, col], 0.95, atol=1e-6)
    # world +x is image +u for this camera: a point 1 cm further along x is to the right
    s2 = splat(p + [0.01, 0, 0], np.array([RED], np.uint8), view, point_size=1e-4, shading=0.0)
    assert np.argwhere(np.all(s2.rgb == RED, axis=2))[0][1] > col


def test_the_nearest_point_wins_whatever_the_input_order():
    view = _camera()
    near, far = [0.1, 0.2, 0.3], [0.1, 0.2, 0.0]  # on the optical axis, 0.7 m and 1.0 m away
    row, col = _pixel(view, near)
    for xyz, rgb in (([near, far], [RED, BLUE]), ([far, near], [BLUE, RED])):
        s = splat(np.array(xyz), np.array(rgb, np.uint8), view, point_size=0.02, shading=0.0)
        assert tuple(s.rgb[row, col]) == RED and np.isclose(s.depth[row, col], 0.7)
        assert BLUE not in {tuple(c) for c in s.rgb.reshape(-1, 3)}  # the far point is hidden (same ray, smaller)
    behind = splat(np.array([[0.1, 0.2, 1.5]]), np.array([RED], np.uint8), view, shading=0.0)
    assert np.all(behind.index == -1)  # behind the camera: nothing drawn


def test_splat_sizes_follow_depth_and_agree_with_a_brute_force_z_buffer():
    view = _camera(64, 48)
    f = view.K[0, 0]
    rng = np.random.default_rng(3)
    n = 300
    xyz = np.column_stack([rng.uniform(-0.2, 0.4, n), rng.uniform(-0.05, 0.45, n), rng.uniform(0.0, 0.5, n)])
    size = rng.uniform(0.002, 0.03, n)
    colors = rng.integers(0, 256, (n, 3)).astype(np.uint8)
    s = splat(xyz, colors, view, point_size=size, shading=0.0)
    # brute force: every point paints its square where it is nearer than what is there
    best = np.full((48, 64), np.inf)
    index = np.full((48, 64), -1)
    for i, p in enumerate(xyz):
        (row, col), z = _pixel(view, p), 1.0 - p[2]
        r = int(np.clip(np.rint(f * size[i] / (2 * z) - 0.5), 0, 8))
        for y in range(row - r, row + r + 1):
            for x in range(col - r, col + r + 1):
                if 0 <= y < 48 and 0 <= x < 64 and z < best[y, x]:
                    best[y, x], index[y, x] = z, i
    assert np.array_equal(s.index, index)
    assert np.array_equal(s.rgb[index >= 0], colors[index[index >= 0]])
    perm = rng.permutation(n)
    again = splat(xyz[perm], colors[perm], view, point_size=size[perm], shading=0.0)
    assert np.array_equal(again.rgb, s.rgb)  # order of the points does not matter


def test_fit_view_fills_the_image_with_the_points_and_keeps_the_pose():
    rng = np.random.default_rng(0)
    xyz = rng.uniform([-0.3, -0.2, 0.7], [0.3, 0.2, 0.8], (2000, 3))
    view = orbit_view(xyz.mean(0), 2.0, 20.0, 40.0, 200, 150)  # far too wide: the points are small
    fitted = fit_view(view, xyz, margin=0.05, percentile=0.0)
    assert np.array_equal(fitted.T_world_from_camera, view.T_world_from_camera)
    uv, _ = fitted.project(xyz)
    lo, hi = uv.min(0), uv.max(0)
    assert np.all(lo >= 0.05 * np.array([200, 150]) - 1) and np.all(hi <= 0.95 * np.array([200, 150]) + 1)
    # one of the two axes touches both margins, and the box is centred
    span = (hi - lo) / np.array([200 * 0.9, 150 * 0.9])
    assert np.isclose(span.max(), 1.0, atol=0.02)
    assert np.allclose((lo + hi) / 2, [99.5, 74.5], atol=1.0)


def test_the_instance_picture_has_one_colour_per_instance():
    view = _camera(120, 90)
    # three flat squares facing the camera (instances 1, 2, 5) and the background instance 0
    blocks = []
    for k, (x, y) in zip((1, 2, 5, 0), ((0.0, 0.1), (0.2, 0.1), (0.0, 0.3), (0.2, 0.3)), strict=True):
        gx, gy = np.meshgrid(np.linspace(x - 0.04, x + 0.04, 20), np.linspace(y - 0.04, y + 0.04, 20))
        blocks.append((np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.2)]), np.full(gx.size, k)))
    xyz = np.concatenate([b[0] for b in blocks])
    inst = np.concatenate([b[1] for b in blocks])
    cloud = pc.CloudArrays(xyz, np.full((len(xyz), 3), 90, np.uint8), np.where(inst > 0, 45, 12), inst)
    img = pc.render_cloud(cloud, view, "instance", point_size=0.008)
    colours = {tuple(c) for c in img.reshape(-1, 3)} - {WHITE}
    assert colours == {instance_color(k) for k in (0, 1, 2, 5)}
    # each instance is drawn where its points project
    for k, (x, y) in zip((1, 2, 5), ((0.0, 0.1), (0.2, 0.1), (0.0, 0.3)), strict=True):
        row, col = _pixel(view, (x, y, 0.2))
        assert tuple(img[row, col]) == instance_color(k)


def test_label_and_depth_panels():
    ids = np.array([[-1, 0, 3], [3, 7, 7]])
    img = pc.instance_colors(ids, pc.NOTHING)
    assert tuple(img[0, 0]) == pc.NOTHING and tuple(img[1, 1]) == instance_color(7)
    assert len({tuple(c) for c in img.reshape(-1, 3)}) == 4
    depth = np.array([[0.0, 0.5, 1.0, 1.5, 2.5]], np.float32)
    lut = pc.depth_lut()
    d = pc.depth_colors(depth, 0.5, 1.5)
    assert tuple(d[0, 0]) == pc.NOTHING and tuple(d[0, 1]) == tuple(lut[0]) and tuple(d[0, 3]) == tuple(lut[255])
    assert tuple(d[0, 4]) == tuple(lut[255])  # clipped above the scale
    assert tuple(d[0, 2]) == tuple(lut[128])
    lo, hi = pc.depth_range([np.linspace(0.42, 1.93, 1000).astype(np.float32), np.zeros((3, 3), np.float32)])
    assert (lo, hi) == (0.4, 1.95)
    bar = sheet.colorbar(lut, lo, hi, 120)
    column = bar[6:114, 3]
    assert tuple(column[0]) == tuple(lut[255]) and tuple(column[-1]) == tuple(lut[0])  # hi at the top


def _views(n=2):
    rng = np.random.default_rng(1)
    out = []
    for i in range(n):
        inst = np.full((60, 80), -1, np.int64)
        inst[10:50, :] = 0
        inst[20:30, 10:30], inst[35:45, 40:70] = 1, 2 + i
        depth = np.where(inst >= 0, rng.uniform(0.6, 1.2, (60, 80)), 0).astype(np.float32)
        out.append(pc.ViewImages(f"view{i:03d}", rng.integers(0, 256, (60, 80, 3)).astype(np.uint8), depth, inst))
    return out


def _cloud():
    rng = np.random.default_rng(2)
    xyz = rng.uniform([-0.3, -0.3, 0.7], [0.3, 0.3, 0.9], (3000, 3))
    inst = (np.arange(3000) % 4).astype(np.int64)
    sem = np.where(inst > 0, 41 + inst, 12).astype(np.int64)
    return pc.CloudArrays(xyz, rng.integers(0, 256, (3000, 3)).astype(np.uint8), sem, inst)


def test_scene_sheet_shows_every_panel_and_is_byte_identical_for_the_same_input():
    views, cloud = _views(), _cloud()
    a = pc.scene_sheet(views, cloud, title="t", panel_width=160, cloud_width=200)
    b = pc.scene_sheet(_views(), _cloud(), title="t", panel_width=160, cloud_width=200)
    assert np.array_equal(a, b) and sheet.png_bytes(a) == sheet.png_bytes(b)
    colours = {tuple(c) for c in a.reshape(-1, 3)}
    # every instance of every view is on the sheet (label panels are resized without mixing colours)
    assert {instance_color(k) for k in (0, 1, 2, 3)} <= colours
    # the first RGB panel is the view's image box-filtered to 160 px, below the heading and its title line
    small = sheet.resize(views[0].rgb, 160)
    assert small.shape == (120, 160, 3)
    y0 = 8 + sheet.TITLE_PX + 8 + sheet.TITLE_PX + 6
    assert np.array_equal(a[y0:y0 + 120, 8:8 + 160], small)
    with pytest.raises(ContractError, match="nothing to draw"):
        pc.scene_sheet([], None)


def test_png_round_trip_and_atomic_write(tmp_path):
    img = pc.scene_sheet(_views(1), None, panel_width=80)
    size = sheet.write_png(tmp_path / "a.png", img)
    data = (tmp_path / "a.png").read_bytes()
    assert size == len(data) and data == sheet.png_bytes(img)
    back = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
    assert np.array_equal(back, img)
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]  # no temporary left


def test_grasp_boxes_are_drawn_where_the_camera_model_puts_their_corners():
    view = _camera(160, 120)
    T = np.eye(4)
    T[:3, 3] = (0.1, 0.2, 0.3)
    boxes = np.array([[[-0.05, -0.01, -0.02], [0.05, 0.01, 0.0]]])
    img = np.full((120, 160, 3), 255, np.uint8)
    drawn = pc.draw_grasps(img, np.zeros((120, 160), np.float32), view, T[None], boxes, [GRASP_SUCCESS], thickness=1)
    for corner in ((-0.05, -0.01, 0.0), (0.05, 0.01, 0.0), (0.05, -0.01, -0.02)):
        row, col = _pixel(view, np.asarray(corner) + T[:3, 3])
        assert tuple(drawn[row, col]) == GRASP_SUCCESS
    row, col = _pixel(view, T[:3, 3] + (0.0, 0.0, -0.01))  # the box's inside stays empty
    assert tuple(drawn[row, col]) == WHITE
    # behind a nearer surface (depth 0.5 m < 0.7 m) an edge is only blended in
    hidden = pc.draw_grasps(img, np.full((120, 160), 0.5, np.float32), view, T[None], boxes, [GRASP_FAILURE],
                            hidden_alpha=0.5, thickness=1)
    row, col = _pixel(view, (0.15, 0.21, 0.3))
    assert tuple(hidden[row, col]) == tuple(np.rint(0.5 * np.array(GRASP_FAILURE) + 127.5).astype(int))
    assert GRASP_FAILURE not in {tuple(c) for c in hidden.reshape(-1, 3)}


def test_grasp_picture_colours_by_outcome_and_checks_its_input():
    cloud = _cloud()
    poses = np.repeat(np.eye(4)[None], 3, axis=0)
    poses[:, :3, 3] = [(-0.1, 0.0, 1.0), (0.1, 0.0, 1.0), (0.0, 0.15, 1.0)]
    boxes = np.array([[[-0.04, -0.01, -0.06], [0.04, 0.01, 0.0]]])
    outcomes = ["success", "failure", "planned"]
    img = pc.grasp_picture(cloud.xyz, cloud.color, poses, boxes, outcomes, width=200, height=150)
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    assert {pc.OUTCOME_COLORS[o] for o in outcomes} <= colours
    again = pc.grasp_picture(cloud.xyz, cloud.color, poses, boxes, outcomes, width=200, height=150)
    assert sheet.png_bytes(img) == sheet.png_bytes(again)
    only_success = pc.grasp_picture(cloud.xyz, None, poses[:1], boxes, ["success"], width=200, height=150,
                                    instance=cloud.instance)
    # the faded cloud never has the full-strength outcome colours: they come from the grippers only
    assert GRASP_FAILURE not in {tuple(c) for c in only_success.reshape(-1, 3)}
    with pytest.raises(ContractError, match="outcomes must be one of"):
        pc.grasp_picture(cloud.xyz, cloud.color, poses, boxes, ["success", "lifted", "planned"])
    with pytest.raises(ContractError, match="2 outcomes for 3 grasps"):
        pc.grasp_picture(cloud.xyz, cloud.color, poses, boxes, ["success", "failure"])


def test_thumbnail_grid_lays_out_columns_and_is_deterministic():
    items = [(f"id{i}", _cloud()) for i in range(5)]
    g = pc.thumbnail_grid(items, columns=2, width=60, height=45)
    again = pc.thumbnail_grid(items, columns=2, width=60, height=45)
    assert sheet.png_bytes(g) == sheet.png_bytes(again)
    thumb = pc.thumbnail(items[0][1], 60, 45)
    assert thumb.shape == (45, 60, 3)
    assert 2 * 60 <= g.shape[1] < 3 * 60 + 40  # two columns
    assert g.shape[0] > 3 * 45  # three rows
    with pytest.raises(ContractError, match="no scenes"):
        pc.thumbnail_grid([])


def test_grasp_pictures_keep_every_gripper_box_in_view():
    cloud = _cloud()
    poses = np.repeat(np.eye(4)[None], 2, axis=0)
    poses[:, :3, 3] = [(-0.5, 0.0, 1.2), (0.6, 0.4, 1.3)]  # far outside the cloud's objects
    boxes = np.array([[[-0.04, -0.01, -0.06], [0.04, 0.01, 0.0]]])
    framing = pc.CloudArrays(np.concatenate([cloud.xyz, poses[:, :3, 3] + 0.04, poses[:, :3, 3] - 0.06]))
    view = pc.cloud_view(framing, 200, 150, 30.0, 45.0, percentile=0.0)
    uv, z = view.project(framing.xyz)
    assert np.all(z > 0) and np.all(uv >= -0.5) and np.all(uv <= [199.5, 149.5])
    img = pc.grasp_picture(cloud.xyz, cloud.color, poses, boxes, ["failure", "failure"], width=200, height=150)
    panel = img[8 + sheet.TITLE_PX + 8 + sheet.TITLE_PX + 6:][:150, 8:208]
    failure = np.all(panel == GRASP_FAILURE, axis=2)
    assert failure.any()
    # both grippers are drawn: the failure pixels fall into two separate groups, away from the border
    cols = np.nonzero(failure.any(axis=0))[0]
    assert np.max(np.diff(cols)) > 10 and cols.min() > 0 and cols.max() < 199


def test_palette_pngs_are_small_deterministic_and_close():
    img = pc.scene_sheet(_views(1), _cloud(), panel_width=120, cloud_width=160)
    a, b = sheet.png_bytes(img, colors=64), sheet.png_bytes(img, colors=64)
    assert a == b and len(a) < len(sheet.png_bytes(img))
    back = np.asarray(Image.open(io.BytesIO(a)).convert("RGB")).astype(int)
    assert len({tuple(c) for c in back.reshape(-1, 3)}) <= 64
    assert np.abs(back - img.astype(int)).mean() < 12  # a palette, not a different picture
