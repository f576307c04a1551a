"""The analytic grasp check against closed-form thresholds, its record in every trial, the measured
squeeze, the blow-up speed scale and the ramped close (real MuJoCo physics)."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_testdata import box_mesh, franka_like, single_world, top_down

from scene_gen.grasping.analytic import check_grasp, patch
from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
from scene_gen.grasping.trial import SUCCESS, TrialSettings, run_trial
from scene_gen.grasping.world import build_sim

G = np.array([0.0, 0.0, -9.81])
PAD_Y, PAD_Z = (-0.0085, 0.0085), (-0.0085, 0.0085)


def _patches(half_width=0.025, tilt=0.0, offset=(0.0, 0.0), force=70.0):
    """Two patches on the grasp frame's x axis (grasp frame = world), normals tilted by `tilt` about y."""
    n = np.array([np.cos(tilt), 0.0, np.sin(tilt)])
    c = np.array([0.0, offset[0], offset[1]])
    left = patch([c + [half_width, 0, 0]], [-n * [1, 1, 1]], [force])
    right = patch([c - [half_width, 0, 0]], [n * [1, 1, -1]], [force])
    return left, right


def test_force_closure_switches_at_the_friction_cone():
    mu = 0.5
    limit = np.arctan(mu)
    for tilt, holds in ((limit - 0.01, True), (limit + 0.01, False)):
        left, right = _patches(tilt=tilt)
        r = check_grasp(left, right, mu, 0.01, 0.1, np.zeros(3), G, np.eye(4), PAD_Y, PAD_Z)
        assert r.cone_angle == pytest.approx(tilt, abs=1e-9) and r.cone_limit == pytest.approx(limit)
        assert r.holds is holds and r.reason == ("" if holds else "cone")


def test_a_patch_beyond_the_pad_is_off_pad():
    left, right = _patches(offset=(0.0, 0.006))
    r = check_grasp(left, right, 1.0, 0.01, 0.1, np.array([0, 0, 0.006]), G, np.eye(4), PAD_Y, PAD_Z)
    assert r.centring == pytest.approx(0.006 / 0.0085) and r.holds
    left, right = _patches(offset=(0.0, 0.0083))  # on the pad's edge (98 % of its half-size off centre)
    r = check_grasp(left, right, 1.0, 0.01, 0.1, np.array([0, 0, 0.0083]), G, np.eye(4), PAD_Y, PAD_Z, edge=0.95)
    assert r.reason == "off_pad"
    left, right = _patches(offset=(0.0, 0.010))
    r = check_grasp(left, right, 1.0, 0.01, 0.1, np.array([0, 0, 0.01]), G, np.eye(4), PAD_Y, PAD_Z)
    assert r.reason == "off_pad" and r.centring == pytest.approx(0.010 / 0.0085)


def test_the_load_bound_is_the_coulomb_limit_when_the_weight_is_on_the_axis():
    mu, mass = 0.6, 0.5
    f_star = mass * 9.81 / (2 * mu)  # two fingers, each mu F, carry the weight
    for f, holds in ((1.05 * f_star, True), (0.95 * f_star, False)):
        left, right = _patches(force=f)
        r = check_grasp(left, right, mu, 0.01, mass, np.zeros(3), G, np.eye(4), PAD_Y, PAD_Z)
        assert r.load == pytest.approx(f_star / f) and r.holds is holds
    # the same weight 2 cm off the axis along y: its torque about the closing axis needs torsional friction
    left, right = _patches(force=10.0)
    on_axis = check_grasp(left, right, mu, 0.005, mass, np.zeros(3), G, np.eye(4), PAD_Y, PAD_Z)
    r = check_grasp(left, right, mu, 0.005, mass, np.array([0.0, 0.02, 0.0]), G, np.eye(4), PAD_Y, PAD_Z)
    expected = mass * 9.81 / (2 * mu * 10) + mass * 9.81 * 0.02 / (2 * 0.005 * 10)
    assert on_axis.holds and r.load == pytest.approx(expected) and r.reason == "load"


def test_every_trial_that_closes_on_the_target_records_the_analytic_check():
    model, geo = franka_like()
    sim = build_sim(single_world(box_mesh((0.05, 0.07, 0.1))), model, geo)
    good = run_trial(sim, top_down(z=0.08), 0)
    assert good.reason == SUCCESS and good.analytic_holds is True and good.analytic_reason == ""
    assert good.cone_angle < 0.05 and good.centring < 0.2 and 0 < good.load < 0.2
    assert good.as_dict()["analytic_holds"] is True
    missed = run_trial(sim, top_down(x=0.15, z=0.08), 0)
    assert missed.analytic_holds is None  # nothing between the pads: nothing to judge
    # 5 kg in a 10 N grip: both say it does not hold, the analytic check because of the load
    weak = ParallelJawGripper(force_limit=10.0).model()
    heavy = build_sim(single_world(box_mesh(), mass=5.0), weak, measure_gripper(weak))
    r = run_trial(heavy, top_down(z=0.08), 0)
    assert r.reason != SUCCESS and r.analytic_holds is False and r.analytic_reason == "load"


@pytest.mark.parametrize("force", [30.0, 70.0])
def test_measured_squeeze_is_the_force_limit_of_the_parametric_gripper(force):
    # its actuator drives the gap tendon q_left + q_right, so each pad presses with the actuator's force
    geo = measure_gripper(ParallelJawGripper(force_limit=force).model())
    assert geo.squeeze == pytest.approx(force, rel=0.05)


def test_default_pads_are_the_franka_fingertip_pad():
    _, geo = franka_like()
    assert geo.pad_y[1] - geo.pad_y[0] == pytest.approx(0.017) and geo.pad_z[1] - geo.pad_z[0] == pytest.approx(0.017)
    assert geo.opening == pytest.approx(0.08, abs=1e-4)


def test_blow_up_speed_counts_the_surface_speed_of_rotating_bodies():
    model, geo = franka_like()
    size = (0.05, 0.07, 0.1)
    sim = build_sim(single_world(box_mesh(size)), model, geo)
    b = sim.obj_body[0]
    adr = sim.model.jnt_dofadr[sim.model.body_jntadr[b]]
    assert np.allclose(sim.dof_lever[adr:adr + 3], 1.0)
    # the box's centre of mass is its centre: its fastest point is a corner, half the diagonal away
    assert sim.dof_lever[adr + 3:adr + 6] == pytest.approx([0.5 * np.linalg.norm(size)] * 3, rel=0.02)


def test_the_ramped_close_holds_like_a_step_close_and_arrives_slower():
    model, geo = franka_like()
    sim = build_sim(single_world(box_mesh((0.05, 0.07, 0.1))), model, geo)
    step = run_trial(sim, top_down(z=0.08), 0, settings=TrialSettings(close_ramp_time=0.0))
    ramp = run_trial(sim, top_down(z=0.08), 0, settings=TrialSettings(close_ramp_time=0.6))
    assert step.reason == ramp.reason == SUCCESS
    assert ramp.closed_gap == pytest.approx(step.closed_gap, abs=5e-4)
    assert ramp.sim_time > step.sim_time  # the fingers followed the slower ramp
