"""Levelling (scene_gen.fusion.level) on clouds whose planes are known exactly.

Synthetic rooms (floor, table top, walls, ceiling, noise) are built in the scene frame and moved into a
random trajectory frame; cameras orbit the table looking down at it, as a handheld scan does. The
recovered transform is checked against the known one and the plane against Open3D's own RANSAC.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scene_gen.fusion.level import (
    LevelError,
    LevelSettings,
    apply_level,
    find_level,
    smallest_rotation,
    up_cues,
)
from scene_gen.sensor.trajectory import look_at


def _patch(rng, n, lo, hi, z, noise=0.002):
    xy = rng.uniform(lo, hi, (n, 2))
    return np.c_[xy, z + rng.normal(0.0, noise, n)]


def room(rng, *, floor=True, table=True, walls=True, ceiling=True, table_z=0.74) -> np.ndarray:
    """Points of a 4 x 4 m room in the scene frame (z up, floor z = 0, table top 1 x 0.8 m at table_z)."""
    parts = []
    if floor:
        parts.append(_patch(rng, 120_000, -2.0, 2.0, 0.0))
    if table:
        parts.append(np.c_[rng.uniform(-0.5, 0.5, 40_000), rng.uniform(-0.4, 0.4, 40_000),
                           table_z + rng.normal(0.0, 0.002, 40_000)])
        # objects on it: boxes' sides and tops
        parts.append(np.c_[rng.uniform(-0.1, 0.1, 5000), rng.uniform(-0.1, 0.1, 5000), rng.uniform(table_z, table_z + 0.2, 5000)])
    if walls:
        for y in (-2.0, 2.0):
            parts.append(np.c_[rng.uniform(-2, 2, 80_000), np.full(80_000, y), rng.uniform(0, 2.6, 80_000)])
        parts.append(np.c_[np.full(80_000, 2.0), rng.uniform(-2, 2, 80_000), rng.uniform(0, 2.6, 80_000)])
    if ceiling:
        parts.append(_patch(rng, 100_000, -2.0, 2.0, 2.6))
    return np.vstack(parts)


def orbit(n=8, height=1.35, radius=1.1, target_z=0.74) -> np.ndarray:
    return np.stack([look_at(np.array([radius * np.cos(a), radius * np.sin(a), height]), np.array([0.0, 0.0, target_z]))
                     for a in np.linspace(0.0, 2 * np.pi, n, endpoint=False)])


def random_frame(seed: int) -> np.ndarray:
    """A T_trajectory_from_scene: any rotation, any translation."""
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = np.random.default_rng(seed).uniform(-2, 2, 3)
    return T


def to_frame(T, xyz=None, cams=None):
    out = []
    if xyz is not None:
        out.append(xyz @ T[:3, :3].T + T[:3, 3])
    if cams is not None:
        out.append(np.einsum("ij,njk->nik", T, cams))
    return out


def _z_after(level, T_traj_from_scene, z):
    """Where the scene-frame height z ends up (levelled z of a scene point at (0.3, -0.2, z))."""
    p = T_traj_from_scene @ [0.3, -0.2, z, 1.0]
    return float((level.T_world_from_trajectory @ p)[2])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_floor_goes_to_z0_with_normal_up_in_any_frame(seed):
    rng = np.random.default_rng(seed)
    T = random_frame(seed)
    xyz, cams = to_frame(T, room(rng), orbit())
    level = find_level(xyz, cams)
    M = level.T_world_from_trajectory @ T  # scene -> levelled: must be a turn about z only, no height change
    assert np.allclose(M[:3, :3] @ [0, 0, 1], [0, 0, 1], atol=np.radians(0.05))
    assert abs(M[2, 3]) < 0.001
    assert abs(_z_after(level, T, 0.74) - 0.74) < 0.001  # the table top keeps its height above the floor
    assert len(level.planes) == 2 and level.gap_above() == pytest.approx(0.74, abs=0.01)  # floor, table; no ceiling
    R = level.T_world_from_trajectory[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    assert level.rms < 0.003 and level.cue == "camera x axes"


def test_floor_beats_a_larger_table_top():
    # a big table top with ten times the floor's points: the floor (lowest) is still the support plane
    rng = np.random.default_rng(5)
    floor = _patch(rng, 12_000, -2.0, 2.0, 0.0)
    top = np.c_[rng.uniform(-0.8, 0.8, 120_000), rng.uniform(-0.8, 0.8, 120_000), 0.72 + rng.normal(0, 0.002, 120_000)]
    T = random_frame(9)
    xyz, cams = to_frame(T, np.vstack([floor, top]), orbit())
    level = find_level(xyz, cams)
    assert abs(_z_after(level, T, 0.0)) < 0.002 and abs(_z_after(level, T, 0.72) - 0.72) < 0.002


def test_only_a_table_top_visible_puts_it_at_plane_height():
    # decided behaviour: the table top is the only (so the lowest) horizontal plane -> z = plane_height
    rng = np.random.default_rng(6)
    T = random_frame(4)
    xyz, cams = to_frame(T, room(rng, floor=False, walls=False, ceiling=False), orbit())
    level = find_level(xyz, cams)
    assert len(level.planes) == 1 and level.gap_above() is None
    assert abs(_z_after(level, T, 0.74)) < 0.001
    lifted = find_level(xyz, cams, LevelSettings(plane_height=0.74))
    assert abs(_z_after(lifted, T, 0.74) - 0.74) < 0.001 and abs(_z_after(lifted, T, 0.0)) < 0.001


def test_top_down_scan():
    # cameras straight above the floor: their up axes are horizontal; the pitch-45 (or view) cue finds the floor
    rng = np.random.default_rng(7)
    cams = np.stack([look_at(np.array([0.2 * i, 0.0, 1.0]), np.array([0.2 * i, 0.0, 0.0]), up=(0.0, 1.0, 0.0))
                     for i in range(5)])
    T = random_frame(11)
    xyz, cams_t = to_frame(T, _patch(rng, 50_000, -1.0, 1.0, 0.0), cams)
    assert [name for name, _ in up_cues(cams_t)] == ["pitch 45", "camera up", "view"]
    level = find_level(xyz, cams_t)
    assert level.cue in ("pitch 45", "view") and abs(_z_after(level, T, 0.0)) < 0.001
    assert np.allclose((level.T_world_from_trajectory @ T)[:3, :3] @ [0, 0, 1], [0, 0, 1], atol=1e-3)


def test_noisy_floor_layers_are_one_surface():
    # a far floor fused from noisy depth comes out as parallel layers a centimetre or two apart; the
    # support plane is the dense true floor, not the lowest stray layer
    rng = np.random.default_rng(8)
    near = _patch(rng, 80_000, -1.0, 1.0, 0.0, noise=0.002)
    layers = [np.c_[rng.uniform(1.2, 2.0, (12_000, 2)), np.full(12_000, z)] for z in (-0.015, -0.03, 0.012)]
    T = random_frame(12)
    xyz, cams = to_frame(T, np.vstack([near, *layers, room(rng, floor=False, walls=False, ceiling=False)]), orbit())
    level = find_level(xyz, cams)
    assert abs(_z_after(level, T, 0.0)) < 0.003
    assert len(level.planes) == 2  # floor (one surface) and table


def test_plane_agrees_with_open3d_segment_plane():
    import open3d as o3d

    rng = np.random.default_rng(10)
    T = random_frame(2)
    xyz, cams = to_frame(T, np.vstack([_patch(rng, 20_000, -1.5, 1.5, 0.0, noise=0.003),
                                       room(rng, floor=False, walls=False, ceiling=False)[::10]]), orbit())
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    o3d.utility.random.seed(0)
    model, _ = pcd.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=500)
    n_o3d = np.asarray(model[:3]) / np.linalg.norm(model[:3])
    d_o3d = model[3] / np.linalg.norm(model[:3])
    level = find_level(xyz, cams)
    s = np.sign(n_o3d @ level.plane.normal)
    assert np.degrees(np.arccos(min(1.0, abs(n_o3d @ level.plane.normal)))) < 0.3
    assert abs(s * d_o3d - level.plane.d) < 0.002


def test_same_seed_same_transform_and_apply_level():
    rng = np.random.default_rng(3)
    T = random_frame(3)
    xyz, cams = to_frame(T, room(rng), orbit())
    a, b = find_level(xyz, cams), find_level(xyz, cams)
    assert a.T_world_from_trajectory.tobytes() == b.T_world_from_trajectory.tobytes()
    normals = np.tile([0.0, 0.0, 1.0], (len(xyz), 1)) @ T[:3, :3].T
    moved, n = apply_level(a.T_world_from_trajectory, xyz, normals)
    assert moved.dtype == np.float32 and n.dtype == np.float32
    assert np.allclose(n, [0, 0, 1], atol=1e-3)  # the scene's up normals point up again


def test_no_support_plane_is_a_level_error():
    rng = np.random.default_rng(4)
    # only walls (vertical) and a ceiling above the cameras: nothing to stand on
    T = random_frame(5)
    xyz, cams = to_frame(T, room(rng, floor=False, table=False), orbit())
    with pytest.raises(LevelError, match="found no support plane"):
        find_level(xyz, cams)


def test_smallest_rotation():
    rng = np.random.default_rng(0)
    for v in [*rng.normal(size=(20, 3)), np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0])]:
        R = smallest_rotation(v)
        assert np.allclose(R @ (v / np.linalg.norm(v)), [0, 0, 1], atol=1e-12)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
        if v[2] > -0.99:  # least angle: the rotation axis is normal to both vectors
            axis = Rotation.from_matrix(R).as_rotvec()
            assert abs(axis @ v) < 1e-9


def test_a_ceiling_alone_is_no_support_even_under_the_view_cue():
    # cameras looking up at a ceiling: the first cue finds it (cameras below: not a support plane) and
    # holds, so the view cue (which would call the ceiling a floor seen from above) is not tried
    rng = np.random.default_rng(13)
    cams = orbit(n=6, height=1.2, radius=1.0, target_z=2.6)
    T = random_frame(6)
    xyz, cams_t = to_frame(T, _patch(rng, 60_000, -2.0, 2.0, 2.6), cams)
    assert [name for name, _ in up_cues(cams_t)][0] == "camera x axes"
    with pytest.raises(LevelError, match="found no support plane"):
        find_level(xyz, cams_t)


def test_one_heading_steep_pitch_scan():
    # every camera faces the same way, pitched 60 degrees down: the -y cue is 60 degrees off (beyond the 45
    # degree gate, and 30 degrees from the objects' sides facing the cameras); the pitch-45 cue is 15 off
    rng = np.random.default_rng(14)
    cams = np.stack([look_at(np.array([-1.0, 0.2 * i - 0.4, 1.6]), np.array([-1.0 + 1.6 / np.tan(np.radians(60)),
                                                                             0.2 * i - 0.4, 0.0])) for i in range(5)])
    T = random_frame(7)
    xyz, cams_t = to_frame(T, room(rng, walls=False, ceiling=False), cams)
    cues = dict(up_cues(cams_t))
    assert "camera x axes" not in cues  # all x axes parallel
    up_scene = (np.linalg.inv(T)[:3, :3] @ cues["camera up"])
    assert np.degrees(np.arccos(up_scene[2])) == pytest.approx(60.0, abs=0.5)
    level = find_level(xyz, cams_t)
    assert level.cue == "pitch 45"
    assert abs(_z_after(level, T, 0.0)) < 0.001 and abs(_z_after(level, T, 0.74) - 0.74) < 0.001
