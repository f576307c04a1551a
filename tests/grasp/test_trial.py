"""One MuJoCo grasp trial: physical sanity of the protocol and its reason codes (real physics, no mocks)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from grasp_testdata import box_mesh, cylinder_mesh, franka_like, rigid, single_world, table_world, top_down

from scene_gen.grasping.frames import grasp_pose
from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
from scene_gen.grasping.trial import (
    DROPPED,
    INITIAL_COLLISION,
    MISSED,
    REASONS,
    SLIPPED,
    SUCCESS,
    UNSTABLE,
    TrialSettings,
    run_trial,
)
from scene_gen.grasping.world import GraspWorld, build_sim
from toolkit.errors import ContractError

SETTINGS = TrialSettings()


def _sim(world, gripper=None, settings=SETTINGS):
    model, geo = franka_like() if gripper is None else gripper
    return build_sim(world, model, geo, settings.sim)


def _gripper(**kw):
    model = ParallelJawGripper(**kw).model()
    return model, measure_gripper(model)


def test_a_good_top_down_grasp_on_a_box_lifts_it():
    sim = _sim(single_world(box_mesh((0.05, 0.07, 0.1))))
    r = run_trial(sim, top_down(z=0.08), target=0)
    assert r.reason == SUCCESS, r.detail
    assert r.lift == pytest.approx(SETTINGS.lift_height, abs=0.01)  # it rose with the gripper
    assert r.slip < 0.005 and r.turn < 0.05
    assert r.closed_gap == pytest.approx(0.05, abs=0.003)  # the pads rest on the 5 cm faces
    assert r.held == r.target == "obj"


def test_a_side_grasp_and_a_cylinder_grasp_lift_too():
    sim = _sim(single_world(box_mesh((0.05, 0.07, 0.1))))
    assert run_trial(sim, grasp_pose([0, 0, 0.05], [0, 1, 0], [1, 0, 0]), 0).reason == SUCCESS
    sim = _sim(single_world(cylinder_mesh(0.03, 0.12)))
    for yaw in (0.0, 0.7, 2.0):
        r = run_trial(sim, top_down(z=0.1, closing=(np.cos(yaw), np.sin(yaw), 0)), 0)
        assert r.reason == SUCCESS and r.closed_gap == pytest.approx(0.06, abs=0.004), r.detail


def test_a_grasp_beside_the_object_misses():
    sim = _sim(single_world(box_mesh()))
    r = run_trial(sim, top_down(x=0.15, z=0.08), target=0)
    assert r.reason == MISSED and "nothing" in r.detail
    assert r.closed_gap < 0.001


def test_a_gripper_inside_the_table_is_an_initial_collision():
    world = table_world([rigid(box_mesh(), at=(0.0, 0.0, 0.75))])
    sim = _sim(world)
    r = run_trial(sim, top_down(x=0.2, z=0.74), target=0)  # TCP 1 cm under the table top
    assert r.reason == INITIAL_COLLISION and "table" in r.detail
    assert r.steps == 0
    # the same grasp above the box's top is fine
    assert run_trial(sim, top_down(z=0.75 + 0.08), 0).reason == SUCCESS


def test_a_grasp_wider_than_the_opening_fails():
    sim = _sim(single_world(box_mesh((0.09, 0.05, 0.1))))  # 9 cm across the closing axis, 8 cm opening
    r = run_trial(sim, top_down(z=0.08, closing=(1, 0, 0)), 0)
    assert r.reason == INITIAL_COLLISION
    assert run_trial(sim, top_down(z=0.08, closing=(0, 1, 0)), 0).reason == SUCCESS  # 5 cm the other way


def test_zero_friction_slips_out():
    sim = _sim(single_world(box_mesh(), friction=0.0))
    r = run_trial(sim, top_down(z=0.08), 0)
    assert r.reason in (SLIPPED, DROPPED), r.detail
    assert r.lift < 0.02  # it stayed (nearly) on the ground


def test_a_heavy_object_needs_force():
    world = single_world(box_mesh(), mass=5.0)
    weak = run_trial(_sim(world, _gripper(force_limit=10.0)), top_down(z=0.08), 0)
    assert weak.reason in (SLIPPED, DROPPED) and weak.lift < 0.05, weak.detail
    strong = run_trial(_sim(world, _gripper(force_limit=200.0, closing_speed=0.4)), top_down(z=0.08), 0)
    assert strong.reason == SUCCESS, strong.detail


def test_closing_on_a_neighbour_is_a_miss_and_the_target_can_be_inferred():
    world = GraspWorld((rigid(box_mesh(), "a", at=(0, 0, 0)), rigid(box_mesh(), "b", at=(0.2, 0, 0))), ground_height=0.0)
    sim = _sim(world)
    r = run_trial(sim, top_down(x=0.2, z=0.08), target=0)
    assert r.reason == MISSED and "not on the target" in r.detail and r.held == "b"
    inferred = run_trial(sim, top_down(x=0.2, z=0.08), target=None)
    assert inferred.reason == SUCCESS and inferred.target == inferred.held == "b"


def test_trials_are_deterministic_and_independent_of_earlier_trials():
    world = GraspWorld((rigid(box_mesh(), "a"), rigid(cylinder_mesh(), "b", at=(0.15, 0, 0))), ground_height=0.0)
    sim = _sim(world)
    first = run_trial(sim, top_down(z=0.08), 0)
    other = run_trial(sim, top_down(x=0.15, z=0.1, closing=(0, 1, 0)), 1)
    again = run_trial(sim, top_down(z=0.08), 0)
    fresh = run_trial(_sim(world), top_down(z=0.08), 0)
    assert first == again == fresh
    assert other.reason == SUCCESS


def test_gravity_off_and_after_close_for_floating_objects():
    floating = single_world(box_mesh(), ground=False)
    off = TrialSettings(gravity="off")
    r = run_trial(_sim(floating, settings=off), top_down(z=0.08), 0, settings=off)
    assert r.reason == SUCCESS and r.lift == pytest.approx(off.lift_height, abs=0.01)
    late = TrialSettings(gravity="after_close")
    r = run_trial(_sim(floating, settings=late), top_down(z=0.08), 0, settings=late)
    assert r.reason == SUCCESS and r.lift == pytest.approx(late.lift_height, abs=0.01)
    # with gravity from the start a floating object falls before the fingers close
    on = TrialSettings(gravity="on")
    assert run_trial(_sim(floating, settings=on), top_down(z=0.08), 0, settings=on).reason == MISSED


def test_shaking_loses_a_weak_grasp_as_unstable():
    world = single_world(box_mesh(), mass=1.0)
    shake = TrialSettings(shake=True, shake_amplitude=0.03, shake_frequency=5.0, shake_cycles=2)
    weak = _sim(world, _gripper(force_limit=15.0), shake)
    static = run_trial(weak, top_down(z=0.08), 0, settings=replace(shake, shake=False))
    assert static.reason == SUCCESS, static.detail  # it holds the lift ...
    shaken = run_trial(weak, top_down(z=0.08), 0, settings=shake)
    assert shaken.reason == UNSTABLE and "shake" in shaken.detail  # ... but not the shake
    strong = run_trial(_sim(world, settings=shake), top_down(z=0.08), 0, settings=shake)
    assert strong.reason == SUCCESS and "shaken" in strong.detail


def test_result_fields_and_settings_checks():
    sim = _sim(single_world(box_mesh()))
    r = run_trial(sim, top_down(z=0.08), 0, index=7)
    d = r.as_dict()
    assert d["index"] == 7 and d["reason"] in REASONS and d["steps"] > 0 and d["sim_time"] > 0.5
    with pytest.raises(ContractError):
        run_trial(sim, top_down(), 3)
    with pytest.raises(ContractError):
        TrialSettings(lift_time=0)
    with pytest.raises(ContractError):
        run_trial(sim, top_down(), 0, settings=TrialSettings(sim=replace(SETTINGS.sim, timestep=0.001)))
