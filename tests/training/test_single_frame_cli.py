"""`tabletop segment` on single RGB-D frames rendered by the project's own renderer (raycast, D435i noise).

The frame is a view of a composed `vanilla` scene written as a frame folder (color/, depth/ 16-bit PNG,
intrinsics JSON with depth_scale). Checked against independent computations: the levelled points are
the renderer's world points up to a rotation about z and a shift (the frame's pose is unknown to
segment; levelling recovers gravity and the floor), the mask PNG holds exactly the per-point instances
at the points' pixels, the geometric baseline finds the rendered objects (IoU > 0.5 with the renderer's
instance image), and a rerun gives the same bytes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from loaders.rgbd.images import encode_depth, png_bytes
from toolkit.io import write_bytes_atomic

DEPTH_SCALE = 10000.0


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    """(frame folder, the measured RenderedView) of view 1 of a composed vanilla scene."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.scenes.compose import compose_scene
    from scene_gen.sensor.renderer import make_renderer
    from scene_gen.sensor.scan import scan_scene

    cfg = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=4"))
    scene = compose_scene("id0", 3, cfg.scene).scene
    views = list(scan_scene(scene, cfg.sensor, 3, make_renderer("raycast", scene)))
    view = views[1].measured
    root = tmp_path_factory.mktemp("frame") / "table"
    (root / "color").mkdir(parents=True)
    (root / "depth").mkdir()
    write_bytes_atomic(root / "color" / "000001.png", png_bytes(view.color))
    write_bytes_atomic(root / "depth" / "000001.png", png_bytes(encode_depth(view.depth, DEPTH_SCALE)))
    k = view.camera.intrinsics
    (root / "camera_intrinsic.json").write_text(json.dumps(
        {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
         "depth_scale": DEPTH_SCALE}))
    return root, view


def _segment(args: list[str]) -> int:
    from toolkit.cli.main import main

    return main(["segment", "--quiet", *args])


def _world_points(view, pixel: np.ndarray) -> np.ndarray:
    """The renderer's world points of the given flat pixels (its pose, its depth as written to 0.1 mm)."""
    k = view.camera.intrinsics
    depth = np.rint(view.depth.astype(np.float64) * DEPTH_SCALE).ravel()[pixel] / DEPTH_SCALE
    v, u = np.divmod(pixel, k.width)
    cam = np.stack([(u - k.cx) * depth / k.fx, (v - k.cy) * depth / k.fy, depth], axis=1)
    T = np.asarray(view.camera.T_world_from_camera, np.float64)
    return cam @ T[:3, :3].T + T[:3, 3]


def test_frame_folder_levelled_points_and_mask(frame, tmp_path):
    root, view = frame
    out = tmp_path / "pred"
    assert _segment([str(root), "--model", "geometric", "--out", str(out)]) == 0
    with np.load(out / "table.npz") as z:
        xyz, pixel, inst, sem = z["xyz"], z["pixel"], z["instance"], z["semantic"]
        scores = z["scores"]
    valid = np.flatnonzero(view.depth.ravel() > 0)
    assert np.array_equal(pixel, valid)  # every pixel with depth, in order
    world = _world_points(view, pixel)
    # levelled z is world z (floor at 0 in both) to a few mm; a rigid motion keeps distances
    dz = xyz[:, 2] - world[:, 2]
    assert abs(np.median(dz)) < 0.01 and np.percentile(np.abs(dz), 95) < 0.015, (np.median(dz), np.percentile(np.abs(dz), 95))
    rng = np.random.default_rng(0)
    a, b = rng.integers(0, len(xyz), (2, 2000))
    d_lev = np.linalg.norm(xyz[a] - xyz[b], axis=1)
    d_world = np.linalg.norm(world[a] - world[b], axis=1)
    assert np.max(np.abs(d_lev - d_world)) < 2e-4
    # the mask image is the per-point instances at their pixels, 0 elsewhere
    mask = np.asarray(Image.open(out / "table_instances.png"))
    assert mask.dtype == np.uint16 and mask.shape == view.depth.shape
    assert np.array_equal(mask.ravel()[pixel], inst)
    assert not mask.ravel()[np.setdiff1d(np.arange(mask.size), pixel)].any()
    assert len(scores) == inst.max() and set(np.unique(sem)) <= {1, 41}
    run = json.loads((out / "segment.json").read_text())
    assert run["method"] == "geometric" and run["scenes"][0]["frame"] is True
    # the baseline finds the rendered objects: each object of >= 300 visible pixels is an instance with IoU > 0.5
    gt = view.instance.ravel()[pixel]
    found = []
    for g in np.unique(gt[gt > 0]):
        m = gt == g
        if m.sum() < 300:
            continue
        best = max((np.sum(m & (inst == p)) / np.sum(m | (inst == p)) for p in range(1, inst.max() + 1)), default=0.0)
        found.append(best > 0.5)
    assert len(found) >= 2 and np.mean(found) >= 0.5, found


def test_three_files_same_as_folder_and_deterministic(frame, tmp_path):
    root, _ = frame
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["--color", str(root / "color" / "000001.png"), "--depth", str(root / "depth" / "000001.png"),
            "--intrinsics", str(root / "camera_intrinsic.json"), "--model", "geometric"]
    assert _segment([*args, "--out", str(a)]) == 0
    assert _segment([*args, "--out", str(b)]) == 0
    assert (a / "000001.npz").read_bytes() == (b / "000001.npz").read_bytes()
    assert (a / "000001_instances.png").read_bytes() == (b / "000001_instances.png").read_bytes()
    c = tmp_path / "c"
    assert _segment([str(root), "--model", "geometric", "--out", str(c)]) == 0
    with np.load(a / "000001.npz") as x, np.load(c / "table.npz") as y:
        assert all(np.array_equal(x[k], y[k]) for k in ("xyz", "instance", "pixel"))


def test_objects_model_on_a_frame(frame, tmp_path):
    """The shipped class-agnostic model runs on the frame's levelled points, combined with the geometric
    baseline as its checkpoint records: the instances are exactly `combine_instances` of the net's own
    (`--combine none`) and the baseline's (`--model geometric`) outputs on the same points, and object vs
    background is mostly right against the renderer's labels (a floor for it, not a tuned score)."""
    from training.inference.consensus import combine_instances
    from training.inference.segment import SceneOutput

    root, view = frame
    runs = {}
    for name, extra in (("o", []), ("net", ["--combine", "none"]), ("geo", None)):
        out = tmp_path / name
        model = ["--model", "geometric"] if extra is None else ["--model", "objects", "--device", "cpu", *extra]
        assert _segment([str(root), *model, "--out", str(out)]) == 0
        with np.load(out / "table.npz") as z:
            runs[name] = {k: z[k] for k in ("xyz", "pixel", "semantic", "instance", "scores")}
        runs[name]["run"] = json.loads((out / "segment.json").read_text())
    assert runs["o"]["run"]["combine"] == "geometric" and runs["net"]["run"]["combine"] == "none"
    o = runs["o"]
    assert all(np.array_equal(o[k], runs[r][k]) for r in ("net", "geo") for k in ("xyz", "pixel"))

    def output(r):
        return SceneOutput(semantic=r["semantic"], instance=r["instance"], scores=r["scores"],
                           classes=np.full(len(r["scores"]), 41), num_voxels=0)

    expect = combine_instances(o["xyz"], output(runs["net"]), output(runs["geo"]))
    assert np.array_equal(o["instance"], expect.instance) and np.allclose(o["scores"], expect.scores)
    assert np.array_equal(o["semantic"], expect.semantic)
    gt_obj = view.instance.ravel()[o["pixel"]] > 0
    acc = np.mean((o["semantic"] == 41) == gt_obj)
    assert acc > 0.8, acc
    mask = np.asarray(Image.open(tmp_path / "o" / "table_instances.png"))
    assert np.array_equal(mask.ravel()[o["pixel"]], o["instance"])


def test_bad_frame_inputs_are_one_line_errors(frame, tmp_path, capsys):
    root, _ = frame
    out = tmp_path / "x"
    assert _segment(["--color", str(root / "color" / "000001.png"), "--model", "geometric", "--out", str(out)]) == 2
    assert "--color, --depth and --intrinsics go together" in capsys.readouterr().err
    bad = tmp_path / "bad"
    (bad / "color").mkdir(parents=True)
    (bad / "depth").mkdir()
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(bad / "color" / "a.png")
    assert _segment([str(bad), "--model", "geometric", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "a" in err and "depth" in err
    # an 8-bit depth image names the file
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(bad / "depth" / "a.png")
    (bad / "camera_intrinsic.json").write_text(json.dumps({"width": 4, "height": 4, "fx": 2, "fy": 2, "cx": 1.5, "cy": 1.5}))
    assert _segment([str(bad), "--model", "geometric", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad / "depth" / "a.png") in err and "16-bit" in err
