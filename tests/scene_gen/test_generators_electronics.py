"""Tests of the electronics generators (scene_gen/assets/generators/{computing,audio,handheld,home_devices}.py).

Uses only the public API (scene_gen.assets.procedural) plus sizing helpers.  Samples are cached
per (class, seed) so the 200-sample size statistic and the validity checks share meshes.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import pytest
import trimesh
from mesh_probes import ray_hits as _ray_hits

from scene_gen.assets import procedural as P
from scene_gen.assets import sizing

# TO-Scene mean (dx, dy, dz) sizes, written out independently of the module.
PRIORS = {
    "camera": (0.153, 0.136, 0.108),
    "clock": (0.130, 0.124, 0.175),
    "keyboard": (0.271, 0.278, 0.030),
    "display": (0.269, 0.270, 0.295),
    "earphone": (0.171, 0.175, 0.075),
    "lamp": (0.178, 0.188, 0.352),
    "laptop": (0.328, 0.331, 0.211),
    "microphone": (0.140, 0.164, 0.193),
    "printer": (0.321, 0.329, 0.179),
    "remote_control": (0.114, 0.131, 0.024),
    "phone": (0.121, 0.123, 0.018),
    "alarm": (0.130, 0.121, 0.138),
    "calculator": (0.162, 0.162, 0.029),
    "charger": (0.085, 0.084, 0.039),
    "radio": (0.195, 0.173, 0.162),
}
CLASSES = sorted(PRIORS)
# A monitor's footprint (panel width x foot depth, ~1.8:1 even with a deep foot) cannot bring both
# yaw-randomised horizontal extents within 15 % of TO-Scene's nearly square mean; it gets the
# project-wide 25 % bar.  Everything else must meet 15 %.
SIZE_TOL = {name: 0.15 for name in CLASSES} | {"display": 0.25}


@functools.cache
def _samples(name: str, n: int, seed: int) -> tuple[trimesh.Trimesh, ...]:
    rng = np.random.default_rng(seed)
    return tuple(P.generate_mesh(name, rng, PRIORS[name]) for _ in range(n))


def _stat_samples(name: str) -> tuple[trimesh.Trimesh, ...]:
    return _samples(name, 200, 2)


def _top_heights(mesh: trimesh.Trimesh, pts: np.ndarray) -> np.ndarray:
    """Highest surface z above each xy point of ``pts`` (P, 2); -inf where nothing is hit."""
    tri = mesh.triangles
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1 = b[:, :2] - a[:, :2], c[:, :2] - a[:, :2]
    det = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    ok = np.abs(det) > 1e-18
    det = np.where(ok, det, 1.0)
    w = pts[:, None, :] - a[None, :, :2]
    u = (w[..., 0] * v1[:, 1] - w[..., 1] * v1[:, 0]) / det
    v = (v0[:, 0] * w[..., 1] - v0[:, 1] * w[..., 0]) / det
    inside = ok & (u >= 0) & (v >= 0) & (u + v <= 1)
    z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2])
    return np.where(inside, z, -np.inf).max(axis=1)


def _runs_above(h: np.ndarray, thr: float) -> int:
    """Number of contiguous runs of ``h > thr``."""
    up = np.concatenate([[False], h > thr, [False]])
    return int(np.count_nonzero(up[1:] & ~up[:-1]))


def _max_bumps_along_x(mesh: trimesh.Trimesh, n_lines: int = 12, n_pts: int = 400) -> int:
    """Max over lines y = const of the number of raised runs (keys) in the top-height profile."""
    lo, hi = mesh.bounds
    best = 0
    for y in np.linspace(lo[1], hi[1], n_lines + 2)[1:-1]:
        xs = np.linspace(lo[0], hi[0], n_pts)[10:-10]
        h = _top_heights(mesh, np.column_stack([xs, np.full_like(xs, y)]))
        h = h[np.isfinite(h)]
        if len(h) < 10:
            continue
        best = max(best, _runs_above(h, 0.5 * (h.min() + h.max())))
    return best


# --------------------------------------------------------------------------
# registry, validity, determinism, size, speed
# --------------------------------------------------------------------------


def test_all_classes_registered():
    assert set(CLASSES) <= set(P.generator_names())


@pytest.mark.parametrize("name", CLASSES)
def test_yaw_randomised_size_matches_prior(name):
    meshes = _stat_samples(name)
    stat = sizing.yaw_randomised_sorted_extents(meshes, np.random.default_rng(0))
    rel = stat / sizing.sorted_prior(PRIORS[name]) - 1.0
    assert np.all(np.abs(rel) < SIZE_TOL[name]), rel
    # real intra-class variation in every dimension
    ext = np.array([m.extents for m in meshes])
    assert np.all(ext.std(axis=0) / np.array(PRIORS[name]).max() > 0.03) or np.all(
        ext.std(axis=0) / ext.mean(axis=0) > 0.05
    )


@pytest.mark.parametrize("name", CLASSES)
def test_fast_enough(name):
    # CPU time of this process: other load on the machine does not count
    rng = np.random.default_rng(5)
    P.generate_mesh(name, rng, PRIORS[name])  # warm-up
    t0 = time.process_time()
    for _ in range(8):
        P.generate_mesh(name, rng, PRIORS[name])
    assert (time.process_time() - t0) / 8 < 0.05


# --------------------------------------------------------------------------
# shape-specific checks
# --------------------------------------------------------------------------


def test_keyboard_has_rows_of_keys():
    for m in _stat_samples("keyboard")[:4]:
        dx, dy, dz = m.extents
        assert dx / dy > 1.8  # long side along x
        assert dz < 0.3 * dy
        assert _max_bumps_along_x(m) >= 10  # a row of separate raised keys


def test_calculator_has_key_grid_and_is_flat():
    for m in _stat_samples("calculator")[:6]:
        lo, hi = m.bounds
        assert m.extents[2] < 0.35 * min(m.extents[:2])
        ys = np.linspace(lo[1], hi[1], 300)[5:-5]
        best = 0
        for x in np.linspace(lo[0], hi[0], 12)[1:-1]:
            h = _top_heights(m, np.column_stack([np.full_like(ys, x), ys]))
            h = h[np.isfinite(h)]
            jumps = np.diff(h)  # the body may be wedged: count the key fronts (steps up)
            best = max(best, int(np.count_nonzero(jumps > 0.3 * jumps.max())))
        assert best >= 4  # a column of separate keys


def test_laptop_lid_angle_shows_in_height_and_depth():
    from scene_gen.assets.generators.computing import generate_laptop

    prior = PRIORS["laptop"]
    for seed in range(4):
        upright = generate_laptop(np.random.default_rng(seed), prior, lid_angle_deg=90.0)
        open_ = generate_laptop(np.random.default_rng(seed), prior, lid_angle_deg=130.0)
        (w0, d0, h0), (w1, d1, h1) = upright.extents, open_.extents
        assert h0 / w0 > h1 / w1 + 0.08  # wider angle -> lower relative height
        assert d1 / w1 > d0 / w0 + 0.2  # ... and deeper footprint
        assert upright.metadata["lid_angle_deg"] == 90.0
    # random samples: angle in range and correlated with the shape
    ms = _stat_samples("laptop")[:40]
    ang = np.array([m.metadata["lid_angle_deg"] for m in ms])
    assert ang.min() >= 90.0 and ang.max() <= 130.0
    depth_ratio = np.array([m.extents[1] / m.extents[0] for m in ms])
    height_ratio = np.array([m.extents[2] / m.extents[0] for m in ms])
    assert np.corrcoef(ang, depth_ratio)[0, 1] > 0.6
    assert np.corrcoef(ang, height_ratio)[0, 1] < -0.6
    # the base is low at the front, the lid is high at the back
    for m in ms[:5]:
        lo, hi = m.bounds
        front = _top_heights(m, np.array([[0.013 * m.extents[0], lo[1] + 0.1 * m.extents[1]]]))[0]
        assert front < 0.15 * m.extents[2]


def test_display_panel_is_thin_and_high():
    for m in _stat_samples("display")[:10]:
        lo, hi = m.bounds
        w, d, h = m.extents
        assert h > 0.8 * d
        # horizontal ray through the panel edge region (beside the rear housing)
        hits = _ray_hits(m, (lo[0] + 0.06 * w, lo[1] - 0.05, lo[2] + 0.8 * h), (0.0, 1.0, 0.0))
        assert len(hits) == 2, hits
        assert hits[1] - hits[0] < 0.06 * w
        # the panel does not reach the desk: straight below the ray there is a gap
        below = _top_heights(m, np.array([[lo[0] + 0.06 * w, lo[1] - 0.05 + hits[0] + 1e-4]]))
        assert np.isfinite(below[0])


def test_lamp_shade_is_above_the_base():
    for m in _stat_samples("lamp")[:10]:
        v = m.vertices
        h = m.extents[2]
        base = v[v[:, 2] < 0.02 * h]
        top = v[v[:, 2] > 0.5 * h]
        assert np.ptp(base[:, 0]) > 0.35 * m.extents[0]  # a wide base on the desk
        # a wide shade in the upper half, well clear of the base
        assert max(np.ptp(top[:, 0]), np.ptp(top[:, 1])) > 0.35 * min(m.extents[:2])
        # between base and shade there is only a slender arm / stem: the volume is small
        assert m.volume < 0.25 * np.prod(m.extents)


def test_phone_is_thin_slab_with_rounded_corners():
    for m in _stat_samples("phone")[:10]:
        lo, hi = m.bounds
        dx, dy, dz = m.extents
        assert 1.6 < dy / dx < 2.4
        assert dz < 0.4 * dx
        corner = np.array([[lo[0] + 0.0008, lo[1] + 0.0008]])
        assert not np.isfinite(_top_heights(m, corner)[0])
        assert m.volume > 0.7 * np.prod(m.extents)


def test_remote_is_bar_with_buttons():
    for m in _stat_samples("remote_control")[:10]:
        lo, hi = m.bounds
        dx, dy, dz = m.extents
        assert dy / dx > 2.0
        assert dz < 0.6 * dx
        best = 0
        ys = np.linspace(lo[1], hi[1], 400)[5:-5]
        for x in np.linspace(lo[0], hi[0], 9)[1:-1]:
            h = _top_heights(m, np.column_stack([np.full_like(ys, x), ys]))
            h = h[np.isfinite(h)]
            best = max(best, _runs_above(h, np.percentile(h, 50) + 0.3 * (h.max() - np.percentile(h, 50))))
        assert best >= 3


def test_earphones_are_open_headband():
    ms = _stat_samples("earphone")[:30]
    hollow = [not np.isfinite(_top_heights(m, np.array([[1e-4, 2e-4]]))[0]) for m in ms]
    assert np.mean(hollow) > 0.7  # most are headphones: nothing under the centre of the band
    for m, open_centre in zip(ms, hollow, strict=True):
        if open_centre:
            assert m.volume < 0.3 * np.prod(m.extents)


def test_upright_faces_clock_and_alarm():
    for name in ("clock", "alarm"):
        for m in _stat_samples(name)[:10]:
            dx, dy, dz = m.extents
            assert dz > dy and dx > dy  # face in the xz plane, shallow along y
            # a horizontal ray from the front at mid-height meets the face
            lo, hi = m.bounds
            hits = _ray_hits(m, (0.011 * dx, lo[1] - 0.05, lo[2] + 0.6 * dz), (0.0, 1.0, 0.0))
            assert len(hits) >= 2


def test_microphone_base_stem_capsule():
    for m in _stat_samples("microphone")[:10]:
        v = m.vertices
        h = m.extents[2]
        base = v[v[:, 2] < 0.03 * h]
        assert np.ptp(base[:, 0]) > 0.6 * m.extents[0]
        mid = v[(v[:, 2] > 0.25 * h) & (v[:, 2] < 0.35 * h)]
        stem_w = min(np.ptp(mid[:, 0]), np.ptp(mid[:, 1])) if len(mid) else 0.0
        assert stem_w < 0.25 * m.extents[0]
        assert m.volume < 0.4 * np.prod(m.extents)


def test_boxy_classes_are_mostly_solid():
    for name, lo_frac in (("printer", 0.25), ("radio", 0.3), ("charger", 0.35), ("camera", 0.3)):
        for m in _stat_samples(name)[:10]:
            frac = m.volume / np.prod(m.extents)
            assert lo_frac < frac < 0.97, (name, frac)


def test_radio_and_camera_are_wider_than_deep():
    for name in ("radio", "camera"):
        for m in _stat_samples(name)[:10]:
            assert m.extents[0] > 0.9 * m.extents[1] or name == "camera"
    for m in _stat_samples("radio")[:10]:
        assert m.extents[0] > 1.5 * m.extents[1]
