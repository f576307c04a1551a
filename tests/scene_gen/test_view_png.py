"""`tabletop view --png` and the dataset card's thumbnails.png, checked against independent readings:
the views `scan_scene` renders from the recorded config and seed, and the clouds read with the TO-Scene
reader."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from loaders.toscene import read_scene
from scene_gen.dataset.view_cli import load_inputs, locate_source, sensor_config_of
from scene_gen.dataset.view_png import render_views, spread_indices
from scene_gen.sensor.scan import scan_scene
from toolkit.cli.main import main
from toolkit.vis import pictures as pc
from toolkit.vis import sheet
from toolkit.vis.rerun_log import instance_color

SCENE = "id0"


def png(path: Path) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(path.read_bytes())).convert("RGB"))


@pytest.fixture(scope="module")
def inputs(small_dataset):
    return load_inputs(locate_source(small_dataset, SCENE))


@pytest.fixture(scope="module")
def sheet_png(small_dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("png") / "nested" / "id0.png"
    assert main(["view", str(small_dataset), "--scene", SCENE, "--png", str(out)]) == 0
    return out


def test_spread_indices():
    assert spread_indices(8, 3) == [0, 4, 7]
    assert spread_indices(6, 3) == [0, 2, 5]
    assert spread_indices(2, 5) == [0, 1] and spread_indices(6, 1) == [0] and spread_indices(6, 0) == []


def test_views_are_the_ones_the_generator_fused(inputs):
    cfg = sensor_config_of(inputs.record)
    scanned = list(scan_scene(inputs.scene, cfg, inputs.record["seed"]))
    picked = render_views(inputs, [1, 4])
    for got, i in zip(picked, (1, 4), strict=True):
        want = scanned[i]
        assert got.name == want.clean.camera.name
        assert np.array_equal(got.depth, want.measured.depth) and np.array_equal(got.rgb, want.measured.color)
        assert np.array_equal(got.instance, want.clean.instance)


def test_png_sheet_shows_the_views_and_the_cloud(sheet_png, inputs, small_dataset):
    img = png(sheet_png)
    cfg = sensor_config_of(inputs.record)
    n = len(inputs.record["cameras"])
    views = [v for v in scan_scene(inputs.scene, cfg, inputs.record["seed"]) if v.index in spread_indices(n, 3)]
    assert len(views) == 3
    # the first panel is view 0's reported colour, box-filtered to the panel width
    first = sheet.resize(views[0].measured.color, 320)
    y0 = 8 + sheet.TITLE_PX + 8 + sheet.TITLE_PX + 6
    assert np.array_equal(img[y0:y0 + first.shape[0], 8:8 + 320], first)
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    # every instance seen by a shown view has its colour on the sheet (instance panels and cloud)
    seen = set(np.unique(np.concatenate([v.clean.instance.ravel() for v in views])).tolist()) - {-1}
    assert seen and {instance_color(k) for k in seen} <= colours
    # the depth panel of view 0 is the noisy depth through the shared colour scale
    lo, hi = pc.depth_range([v.measured.depth for v in views])
    depth_panel = sheet.resize(pc.depth_colors(views[0].measured.depth, lo, hi), 320, nearest=True)
    x1 = 8 + 320 + sheet.GAP
    assert np.array_equal(img[y0:y0 + depth_panel.shape[0], x1:x1 + 320], depth_panel)
    # the cloud row is the fused cloud's rendering, as toolkit.vis.pictures draws it
    c = read_scene(next(small_dataset.glob(f"TO-*/*/{SCENE}.npz")))
    cloud = pc.CloudArrays(c.xyz, c.color, c.semantic, c.instance)
    expected = pc.scene_sheet([pc.ViewImages(f"view{i:03d}", v.measured.color, v.measured.depth, v.clean.instance)
                               for i, v in zip(spread_indices(n, 3), views, strict=True)], cloud)
    assert np.array_equal(img[-expected.shape[0] // 3:], expected[-expected.shape[0] // 3:])


def test_same_scene_same_bytes_and_view_options(sheet_png, small_dataset, tmp_path, capsys):
    again = tmp_path / "again.png"
    side = next(small_dataset.glob(f"sidecar/TO-*/{SCENE}"))
    assert main(["view", str(side), "--png", str(again)]) == 0  # the sidecar folder form
    assert again.read_bytes() == sheet_png.read_bytes()
    one = tmp_path / "one.png"
    assert main(["view", str(small_dataset), "--scene", SCENE, "--png", str(one), "--max-views", "1"]) == 0
    none = tmp_path / "none.png"
    assert main(["view", str(small_dataset), "--scene", SCENE, "--png", str(none), "--no-views"]) == 0
    h_full, h_one, h_none = png(sheet_png).shape[0], png(one).shape[0], png(none).shape[0]
    assert h_full > h_one > h_none
    row = (h_full - h_one) / 2  # each view row is as tall as the others
    assert h_one - h_none == pytest.approx(row, abs=1)
    out = capsys.readouterr().out
    assert "3 views and the cloud" in out and "1 views and the cloud" in out


def test_a_cloud_only_file_gives_the_cloud_row(small_dataset, tmp_path):
    npz = next(small_dataset.glob(f"TO-*/*/{SCENE}.npz"))
    out = tmp_path / "cloud.png"
    assert main(["view", str(npz), "--png", str(out)]) == 0
    c = read_scene(npz)
    expected = pc.scene_sheet([], pc.CloudArrays(c.xyz, c.color, c.semantic, c.instance), title=f"scene {SCENE}")
    assert np.array_equal(png(out), expected)


@pytest.mark.parametrize("name, message", [("sheet.jpg", "expected a .png file name"),
                                           ("folder.png", "is a folder")])
def test_a_bad_png_path_is_a_one_line_error_and_nothing_is_written(small_dataset, tmp_path, capsys, name, message):
    (tmp_path / "folder.png").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["view", str(small_dataset), "--scene", SCENE, "--png", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_the_dataset_card_links_thumbnails_of_its_first_scenes(small_dataset):
    readme = (small_dataset / "README.md").read_text()
    assert "![the first scenes: fused clouds](thumbnails.png)" in readme
    card = json.loads((small_dataset / "dataset_card.json").read_text())
    assert card["thumbnails"] == "thumbnails.png"
    manifest = [json.loads(ln) for ln in (small_dataset / "manifest.jsonl").read_text().splitlines()]
    done = [m for m in manifest if m["status"] == "done"][:8]
    items = []
    for m in done:
        c = read_scene(small_dataset / m["files"]["cloud"]["path"])
        items.append((f"{m['scene_id']} ({m['split']})", pc.CloudArrays(c.xyz, c.color, c.semantic, c.instance)))
    expected = pc.thumbnail_grid(items, title=f"the first {len(items)} scenes (fused clouds)")
    assert (small_dataset / "thumbnails.png").read_bytes() == sheet.png_bytes(expected)


def test_png_and_save_together_write_both(small_dataset, tmp_path, capsys):
    pic, rrd = tmp_path / "s.png", tmp_path / "s.rrd"
    assert main(["view", str(small_dataset), "--scene", SCENE, "--png", str(pic), "--save", str(rrd), "--no-views"]) == 0
    assert pic.is_file() and rrd.is_file() and rrd.stat().st_size > 0
    out = capsys.readouterr().out
    assert f"wrote {pic}" in out and f"wrote {rrd}" in out
