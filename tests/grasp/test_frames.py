"""The grasp frame convention and pose helpers (scene_gen.grasping.frames), and the measured gripper geometry."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_testdata import franka_like

from scene_gen.grasping import frames as F
from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
from toolkit.errors import ContractError


def test_grasp_pose_axes_follow_the_convention():
    T = F.grasp_pose([0.1, 0.2, 0.3], approach=[0, 0, -2.0], closing=[1.0, 0.0, 0.5])
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(F.approach_axis(T), [0, 0, -1])
    assert np.allclose(F.closing_axis(T), [1, 0, 0])  # the component along the approach is removed
    assert np.allclose(T[:3, 1], np.cross(T[:3, 2], T[:3, 0]))  # y = z x x (right-handed)
    assert np.allclose(T[:3, 3], [0.1, 0.2, 0.3])


def test_grasp_pose_refuses_degenerate_axes():
    with pytest.raises(ContractError):
        F.grasp_pose([0, 0, 0], [0, 0, 1], [0, 0, 3])
    with pytest.raises(ContractError):
        F.grasp_pose([0, 0, 0], [0, 0, 0], [1, 0, 0])


def test_pregrasp_is_back_along_the_approach_and_flip_swaps_fingers():
    T = F.grasp_pose([0, 0, 0.1], [0, 0, -1], [0, 1, 0])
    P = F.pregrasp(T, 0.06)
    assert np.allclose(P[:3, 3], [0, 0, 0.16]) and np.allclose(P[:3, :3], T[:3, :3])
    G = F.flip(T)
    assert np.allclose(F.closing_axis(G), -F.closing_axis(T)) and np.allclose(F.approach_axis(G), F.approach_axis(T))
    assert F.pose_distance(T, G) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert F.pose_distance(T, G, symmetric=False)[1] == pytest.approx(np.pi)


def test_invert_is_an_inverse_for_batches():
    rng = np.random.default_rng(0)
    Ts = np.stack([F.rotation_about(rng.normal(size=3), rng.uniform(-3, 3)) @ F.translation(rng.normal(size=3))
                   for _ in range(5)])
    assert np.allclose(F.invert(Ts) @ Ts, np.eye(4), atol=1e-12)


def test_conversion_from_another_convention():
    # a convention with approach +z and closing +y: ours is theirs turned by +90 degrees about z
    C = F.T_theirs_from_ours("z", "y")
    assert np.allclose(C[:3, 0], [0, 1, 0]) and np.allclose(C[:3, 2], [0, 0, 1])
    assert np.allclose(C[:3, :3], F.rotation_about([0, 0, 1], np.pi / 2)[:3, :3])
    theirs = F.grasp_pose([0, 0, 0], [1, 0, 0], [0, 0, 1])  # any pose in *our* axes, reinterpreted
    ours = theirs @ C
    assert np.allclose(F.closing_axis(ours), theirs[:3, 1]) and np.allclose(F.approach_axis(ours), theirs[:3, 2])
    with pytest.raises(ContractError):
        F.T_theirs_from_ours("z", "-z")


def test_quaternions_agree_with_mujoco():
    import mujoco

    rng = np.random.default_rng(3)
    for _ in range(20):
        R = F.rotation_about(rng.normal(size=3), rng.uniform(-np.pi, np.pi))[:3, :3]
        q = F.quat_wxyz(R)
        ref = np.empty(4)
        mujoco.mju_mat2Quat(ref, R.reshape(-1))
        ref = ref if ref[0] >= 0 else -ref
        assert np.allclose(q, ref, atol=1e-9)
        assert np.allclose(F.rotation_from_quat(q), R, atol=1e-9)


def test_check_grasp_poses_names_the_problem():
    good = np.stack([np.eye(4)] * 3)
    assert F.check_grasp_poses(good).shape == (3, 4, 4)
    assert F.check_grasp_poses(np.eye(4)).shape == (1, 4, 4)
    with pytest.raises(ContractError, match="shape"):
        F.check_grasp_poses(np.zeros((2, 3, 4)), "g.npy")
    bad = good.copy()
    bad[1, :3, :3] *= 2
    with pytest.raises(ContractError, match="pose 1"):
        F.check_grasp_poses(bad)
    mirror = good.copy()
    mirror[2, 0, 0] = -1
    with pytest.raises(ContractError, match="pose 2"):
        F.check_grasp_poses(mirror)
    nan = good.copy()
    nan[0, 0, 3] = np.nan
    with pytest.raises(ContractError, match="NaN"):
        F.check_grasp_poses(nan)


def test_measured_geometry_of_the_parametric_gripper_matches_its_parameters():
    g = ParallelJawGripper()
    model, geo = franka_like()
    assert geo.opening == pytest.approx(g.max_opening, abs=1e-4)
    assert geo.closed_gap == pytest.approx(0.0, abs=1e-4)
    assert geo.pad_z == pytest.approx((-g.pad_length / 2, g.pad_length / 2), abs=1e-6)
    assert geo.pad_y == pytest.approx((-g.pad_width / 2, g.pad_width / 2), abs=1e-6)
    assert geo.pad_x == pytest.approx((-g.max_opening / 2, g.max_opening / 2), abs=1e-4)
    assert geo.mass == pytest.approx(g.mass)
    palm = geo.boxes[list(geo.kinds).index("palm")]
    assert palm[1, 2] == pytest.approx(g.palm_z) and palm[0, 2] == pytest.approx(g.palm_z - g.palm_size[2])
    tips = geo.boxes[[k == "finger" for k in geo.kinds]]
    assert tips[:, 1, 2].max() == pytest.approx(g.pad_length / 2 + g.tip_length)
    # the pads' centres are one pad thickness apart when closed on nothing
    assert geo.centre_gap_closed == pytest.approx(g.pad_thickness, abs=1e-4)
    assert geo.centre_gap_open - geo.centre_gap_closed == pytest.approx(geo.opening - geo.closed_gap, abs=1e-6)


def test_a_wider_parametric_gripper_measures_wider():
    geo = measure_gripper(ParallelJawGripper(max_opening=0.12, palm_size=(0.26, 0.06, 0.06)).model())
    assert geo.opening == pytest.approx(0.12, abs=1e-4)


def test_parametric_gripper_rejects_nonsense():
    with pytest.raises(ContractError, match="max_opening"):
        ParallelJawGripper(max_opening=0.0)
    with pytest.raises(ContractError, match="palm_size"):
        ParallelJawGripper(max_opening=0.3)
