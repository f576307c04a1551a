"""Noisy scans fused into clouds: accuracy, completeness, realistic labels, density, degenerate inputs."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import SceneJob, generate_dataset, make_scene, tsdf_settings_of
from scene_gen.fusion.density import DensityConfig, resample_density, voxel_representatives
from scene_gen.fusion.labelling import label_exact, label_from_masks
from scene_gen.fusion.quality import cloud_quality, label_agreement, surface_samples, views_seeing
from scene_gen.fusion.tsdf import TsdfFuser
from scene_gen.scenes.build import SceneFailed, build_scene
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import Camera
from toolkit.seeding import derive_seed

SCAN = ("sensor.distance=[0.5,0.9]", "physics.collision=convex")


def _scan(preset: str, seed: int, extra=()):
    cfg = resolve_generate_config(preset, None, SCAN + tuple(extra))
    scene = build_scene("id0", seed, cfg).scene
    renderer = make_renderer("raycast", scene)
    views = list(scan_scene(scene, cfg.sensor, seed, renderer))
    return cfg, scene, renderer, views


def _fuse(cfg, views):
    fuser = TsdfFuser(tsdf_settings_of(cfg))
    for v in views:
        fuser.integrate(v)
    return fuser.extract()


@pytest.fixture(scope="module")
def vanilla_d435():
    """One vanilla scene scanned at 848x480 with D435i noise from 0.5-0.9 m."""
    return _scan("vanilla", 123)


@pytest.mark.slow  # 848x480 fusion + quality metric twice: about a minute; `make check-full`
def test_noisy_scan_accuracy_and_completeness(vanilla_d435):
    """Acceptance 1: median accuracy <= 2 mm, completeness >= 90 % of the surface seen by >= 2 views."""
    cfg, scene, renderer, views = vanilla_d435
    assert cfg.sensor.noise.preset == "d435i" and cfg.fusion.voxel_size == 0.004
    assert (views[0].measured.camera.intrinsics.width, views[0].measured.camera.intrinsics.height) == (848, 480)
    cloud = label_exact(scene, _fuse(cfg, [v.measured for v in views]), geometry=renderer.geometry)
    q = cloud_quality(cloud, renderer.geometry, [v.clean for v in views], depth_max=cfg.fusion.depth_max)
    print(f"median {q.accuracy_median * 1e3:.2f} mm, p90 {q.accuracy_p90 * 1e3:.2f} mm, completeness {q.completeness:.3f}")
    assert q.accuracy_median <= 0.002
    assert q.completeness >= 0.90 and q.surface_samples_seen > 10_000
    # the objects themselves are much better than the far floor
    obj = cloud.instance >= 1
    assert np.median(cloud.distance[obj]) < 0.001


@pytest.mark.slow
def test_completeness_notices_missing_surface(vanilla_d435):
    """The metric is not vacuous: dropping every object point lowers it by the objects' share of the surface."""
    cfg, scene, renderer, views = vanilla_d435
    cloud = label_exact(scene, _fuse(cfg, [v.measured for v in views]), geometry=renderer.geometry)
    full = cloud_quality(cloud, renderer.geometry, [v.clean for v in views], depth_max=cfg.fusion.depth_max)
    moved = cloud.xyz.copy()
    moved[cloud.instance >= 1] += 1.0  # move the object points a metre away
    no_objects = dataclasses.replace(cloud, xyz=moved, distance=np.zeros(0, np.float32))
    cut = cloud_quality(no_objects, renderer.geometry, [v.clean for v in views], depth_max=cfg.fusion.depth_max)
    samples, owner = surface_samples(renderer.geometry, 0.004)
    seen = views_seeing(samples, [v.clean for v in views], 0.004, cfg.fusion.depth_max) >= 2
    object_share = np.mean(renderer.geometry.instance_ids[owner[seen]] >= 1)
    assert object_share > 0.02
    assert cut.completeness == pytest.approx(full.completeness - object_share, abs=0.02)


@pytest.mark.parametrize("seed", [123, 7])
def test_realistic_labels_agree_with_exact_ones(seed):
    """Acceptance 2: >= 97 % of object points agree; no instance loses more than 10 % of its points."""
    cfg, scene, renderer, views = _scan("crowd", seed, ("sensor.width=424", "sensor.height=240"))
    points = _fuse(cfg, [v.measured for v in views])
    exact = label_exact(scene, points, geometry=renderer.geometry)
    realistic = label_from_masks(points, [v.measured for v in views])
    agreement, losses = label_agreement(exact, realistic)
    print(f"{len(scene.objects)} objects: agreement {agreement:.4f}, worst loss {max(losses.values()):.3f}")
    assert len(scene.objects) >= 10
    assert agreement >= 0.97
    assert max(losses.values()) <= 0.10
    # artefacts no view agrees with are ignored, not given an object label
    assert np.all((realistic.instance == -1) == (realistic.semantic == -1))


def test_mask_votes_follow_the_masks():
    """Independent check: relabel one object in every view's mask and the votes follow."""
    cfg, scene, renderer, views = _scan("vanilla", 7, ("sensor.width=212", "sensor.height=120", "sensor.noise.preset=ideal"))
    points = _fuse(cfg, [v.measured for v in views])
    target = scene.objects[0].instance_id
    swapped = [dataclasses.replace(v.measured, instance=np.where(v.measured.instance == target, 99, v.measured.instance))
               for v in views]
    a = label_from_masks(points, [v.measured for v in views])
    b = label_from_masks(points, swapped)
    assert np.array_equal(b.instance == 99, a.instance == target) and np.any(a.instance == target)
    assert np.array_equal(a.semantic, b.semantic)


def test_density_objects_denser_than_background_and_capped(small_dataset):
    cfg = resolve_generate_config("vanilla", None, SCAN + ("sensor.width=424", "sensor.height=240", "density.background_voxel=0"))
    result = make_scene(SceneJob(0, derive_seed(11, "scene", 0), 0, "train"), cfg)
    full = result.cloud
    thin = resample_density(full, DensityConfig(background_voxel=0.012))
    assert np.array_equal(thin.instance[thin.instance >= 1].size, full.instance[full.instance >= 1].size)  # objects kept
    bg_full, bg_thin = np.sum(full.instance <= 0), np.sum(thin.instance <= 0)
    assert bg_thin < 0.3 * bg_full  # (4 mm / 12 mm)^2 of a surface, about 0.11
    keys = np.floor(thin.xyz[thin.instance <= 0] / 0.012).astype(np.int64)
    assert len(np.unique(keys, axis=0)) == bg_thin  # one point per background voxel
    capped = resample_density(full, DensityConfig(background_voxel=0.0, max_points=20_000, object_max_points=300))
    assert len(capped) <= 20_000
    counts = np.bincount(capped.instance[capped.instance >= 1])
    assert counts.max() <= 300
    again = resample_density(full, DensityConfig(background_voxel=0.0, max_points=20_000, object_max_points=300))
    assert np.array_equal(capped.xyz, again.xyz)
    assert np.all(np.diff(voxel_representatives(full.xyz, 0.01)) > 0)


def test_degenerate_views_give_a_valid_smaller_cloud_or_a_clear_failure(tmp_path):
    """Acceptance 5: an all-invalid view and a view looking away change nothing; one view gives a smaller cloud;
    a scan that measures nothing is a recorded failure with no file written."""
    # no room: the view looking up must see nothing (in a room it sees the ceiling)
    cfg, scene, renderer, views = _scan("vanilla", 7, ("sensor.width=212", "sensor.height=120", "scene.room=false"))
    measured = [v.measured for v in views]
    base = _fuse(cfg, measured)
    blank = dataclasses.replace(measured[0], depth=np.zeros_like(measured[0].depth))
    eye = np.array([0.0, 0.0, scene.table_top_height + 0.3])
    away_cam = Camera("away", measured[0].camera.intrinsics, look_at(eye, eye + np.array([0.0, 0.0, 1.0]), up=(0, 1, 0)))
    away = renderer.render(away_cam)
    assert not np.any(away.depth > 0)
    with_degenerate = _fuse(cfg, [blank, *measured, away])
    assert np.array_equal(with_degenerate.xyz, base.xyz)
    one = _fuse(cfg, measured[:1])
    assert 1000 < len(one.xyz) < len(base.xyz)
    # a scan that measures nothing: every depth beyond range
    nothing = resolve_generate_config("vanilla", None, SCAN + ("sensor.width=212", "sensor.height=120",
                                                                 "sensor.num_views=2", "sensor.noise.max_depth=0.05"))
    with pytest.raises(SceneFailed, match="fusion gave 0 points"):
        make_scene(SceneJob(0, 5, 0, "train"), nothing)
    summary = generate_dataset(tmp_path / "ds", 1, seed=3, cfg=nothing, progress=False)
    assert (summary.written, summary.failed) == (0, 1)
    assert not list((tmp_path / "ds").glob("TO-vanilla/*/*.npz"))
    record = json.loads((tmp_path / "ds" / "failures.jsonl").read_text().splitlines()[0])
    assert "fusion gave 0 points" in json.dumps(record)


def test_quality_report_is_written_with_the_scene(tmp_path):
    cfg = resolve_generate_config("vanilla", None, SCAN + ("sensor.width=424", "sensor.height=240", "output.quality_report=true"))
    generate_dataset(tmp_path, 1, seed=4, cfg=cfg, progress=False)
    side = tmp_path / "sidecar" / "TO-vanilla" / "id0"
    q = json.loads((side / "quality.json").read_text())
    assert q["accuracy_median"] < 0.005 and q["completeness"] > 0.85  # 424x240: twice the 848x480 noise
    assert q["label_agreement"] > 0.95 and q["worst_instance_loss"] <= 0.1
    record = json.loads((side / "scene.json").read_text())
    assert record["files"]["quality"] == "sidecar/TO-vanilla/id0/quality.json"
    assert q["points_per_instance"] and set(q["points_per_instance"]) <= {str(o["instance_id"]) for o in record["objects"]}
