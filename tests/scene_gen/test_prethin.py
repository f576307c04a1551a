"""Thinning the far background before labelling gives the same cloud as labelling every fused point."""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import tsdf_settings_of
from scene_gen.fusion.crop import crop_to_table
from scene_gen.fusion.density import DensityConfig, resample_density, voxel_representatives
from scene_gen.fusion.labelling import label_exact
from scene_gen.fusion.prethin import far_cells, thin_far_background
from scene_gen.fusion.tsdf import TsdfFuser
from scene_gen.scenes.compose import compose_scene
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.scan import scan_scene


def _fused(overrides: tuple[str, ...], seed: int):
    cfg = resolve_generate_config("vanilla", None, ("sensor.width=320", "sensor.height=180", "sensor.num_views=5",
                                                    *overrides))
    scene = compose_scene(f"id{seed}", seed, cfg.scene).scene
    renderer = make_renderer(cfg.sensor.renderer, scene)
    fuser = TsdfFuser(tsdf_settings_of(cfg))
    for view in scan_scene(scene, cfg.sensor, seed, renderer):
        fuser.integrate(view.measured)
    return cfg, scene, renderer, fuser.extract()


@pytest.mark.parametrize("overrides,seed", [(("scene.room=true",), 3), (("scene.room=false", "density.crop_margin=0"), 5),
                                            (("scene.room=true", "density.background_voxel=0.02"), 7)])
def test_prethinned_labelling_equals_labelling_everything(overrides, seed):
    cfg, scene, renderer, points = _fused(overrides, seed)
    d = cfg.density

    def finish(pts):
        cloud = label_exact(scene, pts, cfg.labels.max_distance, geometry=renderer.geometry)
        return resample_density(crop_to_table(cloud, scene, d.crop_margin), d, seed)

    reference = finish(points)
    thinned = thin_far_background(points, scene, cfg.labels.max_distance, d.background_voxel, d.crop_margin)
    assert len(thinned.xyz) < 0.8 * len(points.xyz)  # it saves work: most of the background goes
    fast = finish(thinned)
    for name in ("xyz", "color", "normal", "semantic", "instance", "distance"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(reference, name), err_msg=name)
    assert (reference.instance >= 1).sum() > 100  # the scene has objects, so "near" cells matter


def test_far_cells_are_judged_per_cell_not_per_point():
    voxel = 0.01
    boxes = np.array([[[0.0, 0.0, 0.0], [0.1, 0.1, 0.1]]])
    # two points in the cell [0.11, 0.12): the cell touches the box grown by 1 cm, so both are near
    xyz = np.array([[0.111, 0.05, 0.05], [0.119, 0.05, 0.05], [0.135, 0.05, 0.05], [0.5, 0.5, 0.5]], np.float32)
    np.testing.assert_array_equal(far_cells(xyz, voxel, boxes, 0.01), [False, False, True, True])


def test_no_background_voxel_means_nothing_is_thinned():
    cfg, scene, _, points = _fused(("scene.room=false",), 2)
    same = thin_far_background(points, scene, 0.01, 0.0, DensityConfig().crop_margin)
    assert same is points


def _representatives_by_lexsort(xyz: np.ndarray, voxel: float) -> np.ndarray:
    """The definition: per cell the point nearest its centre, ties to the earlier point."""
    p = xyz.astype(np.float64) / voxel
    cells = np.floor(p).astype(np.int64)
    off = np.sum((p - cells - 0.5) ** 2, axis=1)
    order = np.lexsort((off, cells[:, 2], cells[:, 1], cells[:, 0]))
    c = cells[order]
    first = np.ones(len(order), bool)
    first[1:] = np.any(c[1:] != c[:-1], axis=1)
    return np.sort(order[first])


@pytest.mark.parametrize("n", [1, 7, 5000])
def test_voxel_representatives_match_their_definition_ties_included(n):
    rng = np.random.default_rng(n)
    xyz = (rng.random((n, 3)) * [2, 2, 1.5] - [1, 1, 0]).astype(np.float32)
    xyz[: n // 2] = np.round(xyz[: n // 2] * 250) / 250  # on the grid: many equal offsets
    xyz = np.concatenate([xyz, xyz[: n // 3]])  # exact duplicates: the earlier copy wins
    np.testing.assert_array_equal(voxel_representatives(xyz, 0.008), _representatives_by_lexsort(xyz, 0.008))
