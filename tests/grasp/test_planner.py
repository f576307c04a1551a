"""Grasp planning from points: primitive fits, normals, antipodal pairs, collision filtering, ranking."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from grasp_testdata import (
    box_mesh,
    cylinder_mesh,
    franka_like,
    plane_points,
    rigid,
    surface_points,
    table_world,
)

from scene_gen.grasping import planner as P
from scene_gen.grasping.frames import invert, rotation_about
from scene_gen.grasping.trial import SUCCESS, run_trial
from scene_gen.grasping.world import build_sim
from toolkit.errors import ContractError

TOP = 0.75


def _yawed(mesh, yaw, at):
    T = rotation_about([0, 0, 1], yaw)
    T[:3, 3] = at
    return T


def test_box_fit_recovers_size_and_yaw():
    T = _yawed(None, 0.5, (0.1, -0.05, TOP))
    pts = surface_points(box_mesh((0.12, 0.06, 0.08)), 4000, T=T)
    fit = P.fit_box(pts)
    assert fit.size == pytest.approx([0.12, 0.06, 0.08], abs=0.004)
    long_axis = fit.axes[:, 0]
    assert abs(long_axis @ T[:3, 0]) > 0.995  # the long side follows the box's x axis
    assert fit.center[:2] == pytest.approx([0.1, -0.05], abs=0.003)
    assert fit.residual < 0.002


def test_cylinder_and_sphere_fits():
    pts = surface_points(cylinder_mesh(0.035, 0.15), 4000) + [0.0, 0.0, TOP]
    cyl = P.fit_upright_cylinder(pts)
    assert cyl.size[0] / 2 == pytest.approx(0.035, abs=0.002) and cyl.size[2] == pytest.approx(0.15, abs=0.003)
    assert not cyl.hollow
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.04)
    sph = P.fit_sphere(surface_points(ball, 3000, skip_bottom=False) + [0.2, 0.1, TOP + 0.04])
    assert sph.size[0] / 2 == pytest.approx(0.04, abs=0.001) and sph.center == pytest.approx([0.2, 0.1, TOP + 0.04], abs=0.002)
    # the best fit (smallest residual) names the right primitive
    fits = P.fit_primitives(pts)
    assert min(fits, key=lambda f: f.residual).kind == "cylinder"


def _cup(r_out=0.045, r_in=0.04, h=0.1, bottom=0.006):
    outer = cylinder_mesh(r_out, h, 48)
    inner = trimesh.creation.cylinder(radius=r_in, height=h, sections=48)
    inner.apply_translation([0, 0, bottom + h / 2])
    return outer.difference(inner)


def test_an_open_cup_is_hollow_with_its_rim_at_the_wall():
    cup = _cup()
    pts = surface_points(cup, 6000)
    fit = P.fit_upright_cylinder(pts)
    assert fit.hollow
    assert fit.rim_radius == pytest.approx(0.0425, abs=0.003)
    assert fit.size[0] / 2 == pytest.approx(0.045, abs=0.003)


def test_normals_point_outward_along_the_radius_of_a_sphere():
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    pts = surface_points(ball, 3000, skip_bottom=False)
    n = P.estimate_normals(pts, 16)
    radial = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    dots = np.einsum("ij,ij->i", n, radial)
    assert np.mean(dots > 0.98) > 0.97


def test_antipodal_pairs_on_a_box_close_along_its_face_normals():
    _, geo = franka_like()
    T = _yawed(None, 0.3, (0, 0, TOP))
    pts = P.voxel_downsample(surface_points(box_mesh((0.05, 0.06, 0.1)), 5000, T=T), 0.003)
    normals = P.estimate_normals(pts, 16)
    cands = P.antipodal_candidates(pts, normals, geo, P.PlannerSettings(), np.random.default_rng(0))
    assert len(cands) > 20
    axes = T[:3, :3]
    for pose, source in cands:
        x = pose[:3, 0]
        assert source == "antipodal"
        assert np.max(np.abs(axes.T @ x)) > np.cos(0.35)  # parallel to one of the box's face normals
        assert pose[2, 2] <= 0.05  # never approached from below


def _scene_points(meshes_and_poses, top=TOP, hole=True):
    """(points, instance labels) of objects standing on a table plane (instance 0)."""
    xyz, inst = [], []
    for k, (mesh, T) in enumerate(meshes_and_poses, start=1):
        p = surface_points(mesh, 5000, T=T)
        xyz.append(p)
        inst.append(np.full(len(p), k))
    table = plane_points(top, half=0.3)
    xyz.append(table)
    inst.append(np.zeros(len(table), int))
    return np.concatenate(xyz), np.concatenate(inst)


def _box_points_in_gripper(pose, pts, geo, clearance=0.0):
    local = (pts - pose[:3, 3]) @ pose[:3, :3]
    hit = np.zeros(len(pts), bool)
    for lo, hi in geo.boxes:
        hit |= np.all((local >= lo - clearance) & (local <= hi + clearance), axis=1)
    return hit


def test_planned_box_grasp_lifts_the_box_in_mujoco():
    model, geo = franka_like()
    mesh = box_mesh((0.05, 0.07, 0.1))
    T = _yawed(mesh, 0.4, (0.02, 0.03, TOP))
    xyz, inst = _scene_points([(mesh, T)])
    plans = P.plan_scene(xyz, inst, geo, P.PlannerSettings(seed=1), support_height=TOP)
    plan = plans[1]
    assert plan.best is not None and plan.best_fit == "box"
    assert [c.score for c in plan.candidates] == sorted((c.score for c in plan.candidates), reverse=True)
    assert all(0.0 <= c.score <= 1.0 for c in plan.candidates)
    obj = rigid(mesh)
    obj = type(obj)(obj.name, obj.hulls, T, obj.mass, obj.friction)
    sim = build_sim(table_world([obj], top=TOP), model, geo)
    for c in plan.candidates[:3]:
        r = run_trial(sim, c.pose, 0)
        assert r.reason == SUCCESS, (c.source, r.detail)


def test_candidates_avoid_obstacles_the_table_and_oversized_widths():
    model, geo = franka_like()
    target = box_mesh((0.05, 0.05, 0.1))
    wall = box_mesh((0.02, 0.2, 0.2))
    T_target = _yawed(target, 0.0, (0.0, 0.0, TOP))
    T_wall = _yawed(wall, 0.0, (0.05, 0.0, TOP))  # 1.5 cm beside the target's +x face
    xyz, inst = _scene_points([(target, T_target), (wall, T_wall)])
    plan = P.plan_scene(xyz, inst, geo, P.PlannerSettings(), support_height=TOP, instances=(1,))[1]
    assert plan.candidates, plan.rejected
    obstacles = xyz[inst != 1]
    obstacles = obstacles[obstacles[:, 2] > TOP + 0.004]
    for c in plan.candidates:
        assert _box_points_in_gripper(c.pose, obstacles, geo).sum() == 0  # independent re-check
        corners = np.array([[b[i, 0], b[j, 1], b[k, 2]] for b in geo.boxes for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        assert (corners @ c.pose[:3, :3].T + c.pose[:3, 3])[:, 2].min() >= TOP  # nothing below the table top
        assert abs(c.pose[:3, 0] @ [1, 0, 0]) < 0.9  # no closing axis through the wall side
    assert plan.rejected.get("collision", 0) > 0
    # an object wider than the opening in every direction gets no candidate
    wide = cylinder_mesh(0.05, 0.1, 48)
    xyz, inst = _scene_points([(wide, _yawed(wide, 0.0, (0, 0, TOP)))])
    plan = P.plan_scene(xyz, inst, geo, P.PlannerSettings(), support_height=TOP)[1]
    assert not plan.candidates and plan.rejected.get("width", 0) > 0


def test_planning_is_deterministic_for_a_seed():
    _, geo = franka_like()
    mesh = cylinder_mesh(0.03, 0.1)
    xyz, inst = _scene_points([(mesh, _yawed(mesh, 0.0, (0, 0, TOP)))])
    only = P.PlannerSettings(primitives=False, seed=5, antipodal_samples=60)
    a = P.plan_scene(xyz, inst, geo, only, support_height=TOP)[1]
    b = P.plan_scene(xyz, inst, geo, only, support_height=TOP)[1]
    c = P.plan_scene(xyz, inst, geo, P.PlannerSettings(primitives=False, seed=6, antipodal_samples=60),
                     support_height=TOP)[1]
    assert [x.pose.tobytes() for x in a.candidates] == [x.pose.tobytes() for x in b.candidates]
    assert [x.pose.tobytes() for x in a.candidates] != [x.pose.tobytes() for x in c.candidates]
    assert all(x.source == "antipodal" for x in a.candidates)


def test_support_height_is_estimated_from_the_points():
    mesh = box_mesh()
    xyz, inst = _scene_points([(mesh, _yawed(mesh, 0.0, (0, 0, TOP)))])
    est = P.estimate_support_height(xyz[inst == 1], xyz[inst == 0])
    assert est == pytest.approx(TOP, abs=1e-6)


def test_bad_input_is_refused():
    _, geo = franka_like()
    with pytest.raises(ContractError):
        P.plan_scene(np.zeros((5, 2)), np.zeros(5), geo)
    with pytest.raises(ContractError):
        P.PlannerSettings(primitives=False, antipodal=False)
    plan = P.plan_object(np.zeros((3, 3)), np.zeros((0, 3)), geo)
    assert plan.best is None and plan.rejected == {"too_few_points": 1}
    assert invert(np.eye(4)).shape == (4, 4)


def test_inside_primitive_sees_solids_and_a_cup_cavity():
    cup = P.fit_upright_cylinder(surface_points(_cup(), 6000))
    assert cup.hollow
    c = cup.center
    probes = np.array([[c[0], c[1], 0.06],  # in the cavity: outside the solid
                       [c[0] + 0.0425, c[1], 0.05],  # in the wall
                       [c[0] + 0.1, c[1], 0.05]])  # outside
    assert P.inside_primitive(probes, cup, 0.0).tolist() == [False, True, False]
    box = P.fit_box(surface_points(box_mesh((0.1, 0.06, 0.08)), 3000))
    assert P.inside_primitive(np.array([[0, 0, 0.04], [0.049, 0, 0.04]]), box, 0.004).tolist() == [True, False]


def test_a_squeeze_above_the_equator_of_a_lying_cylinder_is_a_wedge_and_fails_in_mujoco():
    model, geo = franka_like()
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.12, sections=48)
    T = rotation_about([1, 0, 0], np.pi / 2)  # lying along y
    T[:3, 3] = [0, 0, TOP + 0.03]
    xyz, inst = _scene_points([(mesh, T)])
    target, obstacles = xyz[inst == 1], xyz[inst == 0]
    obstacles = obstacles[obstacles[:, 2] > TOP + 0.006]
    from scipy.spatial import cKDTree

    normals = P.estimate_normals(target)
    settings = P.PlannerSettings()
    checks = {}
    for name, z in (("equator", TOP + 0.03), ("high", TOP + 0.055)):  # high: the pads span 1.5-3 cm above its axis
        pose = top_down_at(z)
        checks[name] = (pose, P.check_candidate(pose, target, normals, obstacles, cKDTree(target), cKDTree(obstacles),
                                                geo, settings, TOP, target.mean(axis=0), 0.12))
    assert checks["equator"][1].ok and checks["high"][1].reason == "wedge"
    obj = rigid(mesh)
    obj = type(obj)(obj.name, obj.hulls, T, 0.3, 0.3)  # pad friction sqrt(1 x 0.3) = 0.55 < tan(30 deg)
    sim = build_sim(table_world([obj], top=TOP), model, geo)
    assert run_trial(sim, checks["equator"][0], 0).reason == SUCCESS
    assert run_trial(sim, checks["high"][0], 0).reason != SUCCESS  # the squeeze pushes it down out of the pads


def top_down_at(z):
    from scene_gen.grasping.frames import grasp_pose

    return grasp_pose([0, 0, z], [0, 0, -1], [1, 0, 0])
