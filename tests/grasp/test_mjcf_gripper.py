"""An MJCF gripper written here from scratch, through the spec-file adapter, passes the same physical checks."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from grasp_testdata import box_mesh, cylinder_mesh, rigid, single_world, table_world, top_down

from scene_gen.grasping.frames import grasp_pose
from scene_gen.grasping.gripper import measure_gripper
from scene_gen.grasping.mjcf_gripper import gripper_model_from_xml, load_gripper_spec
from scene_gen.grasping.planner import PlannerSettings, plan_scene
from scene_gen.grasping.trial import (
    DROPPED,
    INITIAL_COLLISION,
    MISSED,
    SLIPPED,
    SUCCESS,
    TrialSettings,
    run_trial,
)
from scene_gen.grasping.world import build_sim
from toolkit.errors import FormatError

# A different gripper from the parametric one: its own axes (fingers slide along its y, its z points from
# the fingertips back to a cylindrical housing), capsule fingers with box pads, one position servo on one
# finger with the other coupled by an equality, a 9 cm stroke and a 60 N servo limit.
TWO_FINGER_XML = """
<mujoco model="two_finger">
  <compiler angle="degree"/>
  <default>
    <geom friction="0.8 0.005 0.0001" density="0"/>
  </default>
  <worldbody>
    <body name="base" pos="0.3 -0.2 0.5" euler="10 0 30">
      <geom name="housing" type="cylinder" size="0.04 0.03" pos="0 0 0.075" mass="0.6"/>
      <site name="pinch" pos="0 0 0.0" size="0.005"/>
      <body name="finger_a">
        <joint name="slide_a" type="slide" axis="0 1 0" range="0 0.045" damping="400" armature="0.2"/>
        <geom name="link_a" type="capsule" fromto="0 0.011 0.012  0 0.011 0.045" size="0.006" mass="0.03"/>
        <geom name="pad_a" type="box" size="0.009 0.0025 0.012" pos="0 0.0025 0" mass="0.005"
              condim="4" priority="1" friction="1.0 0.01 0.0001" solref="0.004 1"/>
      </body>
      <body name="finger_b">
        <joint name="slide_b" type="slide" axis="0 -1 0" range="0 0.045" damping="400" armature="0.2"/>
        <geom name="link_b" type="capsule" fromto="0 -0.011 0.012  0 -0.011 0.045" size="0.006" mass="0.03"/>
        <geom name="pad_b" type="box" size="0.009 0.0025 0.012" pos="0 -0.0025 0" mass="0.005"
              condim="4" priority="1" friction="1.0 0.01 0.0001" solref="0.004 1"/>
      </body>
    </body>
  </worldbody>
  <contact><exclude body1="finger_a" body2="finger_b"/></contact>
  <equality><joint joint1="slide_b" joint2="slide_a"/></equality>
  <actuator>
    <position name="drive" joint="slide_a" kp="30000" ctrlrange="0 0.045" forcerange="-120 120"/>
  </actuator>
</mujoco>
"""

SPEC = {
    "name": "two_finger",
    "mjcf": "two_finger.xml",
    "actuator": "drive",
    "ctrl_open": 0.045,
    "ctrl_close": 0.0,
    "tcp": {"site": "pinch"},
    "pads": ["pad_a", "pad_b"],
    "grasp_frame": {"position": [0, 0, 0], "axes": {"approach": "-z", "closing": "y"}},
}


@pytest.fixture(scope="module")
def two_finger(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gripper")
    (folder / "two_finger.xml").write_text(TWO_FINGER_XML)
    (folder / "two_finger.yaml").write_text(yaml.safe_dump(SPEC))
    model = load_gripper_spec(folder / "two_finger.yaml")
    return model, measure_gripper(model)


def test_spec_file_gives_the_gripper_in_our_grasp_frame(two_finger, tmp_path):
    model, geo = two_finger
    assert model.root_body == "base" and model.actuator == "drive"
    assert geo.opening == pytest.approx(0.09, abs=1e-3)  # 2 x 4.5 cm stroke
    assert geo.pad_z == pytest.approx((-0.012, 0.012), abs=1e-4)  # the pads' long side is our approach axis
    assert geo.pad_y == pytest.approx((-0.009, 0.009), abs=1e-4)
    palm = geo.boxes[[k == "palm" for k in geo.kinds]]
    assert palm[:, 1, 2].max() == pytest.approx(-0.045, abs=1e-4)  # the housing is behind the TCP
    assert geo.mass == pytest.approx(0.6 + 2 * 0.035, abs=1e-6)
    # the JSON form of the same spec gives the same model
    (tmp_path / "two_finger.xml").write_text(TWO_FINGER_XML)
    (tmp_path / "g.json").write_text(json.dumps(SPEC))
    again = load_gripper_spec(tmp_path / "g.json")
    assert np.allclose(again.T_root_from_grasp, model.T_root_from_grasp)


def test_mjcf_gripper_passes_the_physical_checks_on_a_box_and_a_cylinder(two_finger):
    model, geo = two_finger
    box = build_sim(single_world(box_mesh((0.05, 0.07, 0.1))), model, geo)
    good = run_trial(box, top_down(z=0.08), 0)
    assert good.reason == SUCCESS and good.lift == pytest.approx(0.15, abs=0.01), good.detail
    assert good.closed_gap == pytest.approx(0.05, abs=0.003)
    assert run_trial(box, grasp_pose([0, 0, 0.05], [0, 1, 0], [1, 0, 0]), 0).reason == SUCCESS
    assert run_trial(box, top_down(x=0.15, z=0.08), 0).reason == MISSED
    cyl = build_sim(single_world(cylinder_mesh(0.03, 0.12)), model, geo)
    for yaw in (0.0, 1.0):
        r = run_trial(cyl, top_down(z=0.1, closing=(np.cos(yaw), np.sin(yaw), 0)), 0)
        assert r.reason == SUCCESS, r.detail
    wide = build_sim(single_world(box_mesh((0.1, 0.05, 0.1))), model, geo)  # 10 cm > its 9 cm stroke
    assert run_trial(wide, top_down(z=0.08, closing=(1, 0, 0)), 0).reason == INITIAL_COLLISION
    table = build_sim(table_world([rigid(box_mesh(), at=(0, 0, 0.75))]), model, geo)
    assert run_trial(table, top_down(x=0.2, z=0.74), 0).reason == INITIAL_COLLISION
    slippery = build_sim(single_world(box_mesh(), friction=0.0), model, geo)
    assert run_trial(slippery, top_down(z=0.08), 0).reason in (SLIPPED, DROPPED)


def test_force_limit_override_makes_a_heavy_object_fall(two_finger):
    model, _ = two_finger
    weak = gripper_model_from_xml(TWO_FINGER_XML, {**{k: v for k, v in SPEC.items() if k != "mjcf"}, "force_limit": 8.0})
    geo = measure_gripper(weak)
    sim = build_sim(single_world(box_mesh(), mass=4.0), weak, geo)
    r = run_trial(sim, top_down(z=0.08), 0)
    assert r.reason in (SLIPPED, DROPPED) and r.lift < 0.05, r.detail
    hasty = run_trial(sim, top_down(z=0.08), 0, settings=TrialSettings(close_time=0.3))
    assert hasty.reason == MISSED and "still closing" in hasty.detail  # 8 N closes slowly (joint damping)
    strong = build_sim(single_world(box_mesh(), mass=4.0), model, measure_gripper(model))
    assert run_trial(strong, top_down(z=0.08), 0).reason == SUCCESS  # the 120 N original holds it


def test_the_planner_plans_for_the_mjcf_gripper(two_finger):
    from grasp_testdata import plane_points, surface_points

    model, geo = two_finger
    mesh = box_mesh((0.05, 0.08, 0.09))  # 8 cm: fits its 9 cm stroke
    pts = surface_points(mesh, 4000) + [0, 0, 0.75]
    table = plane_points(0.75, half=0.3)
    xyz = np.concatenate([pts, table])
    inst = np.concatenate([np.ones(len(pts), int), np.zeros(len(table), int)])
    plan = plan_scene(xyz, inst, geo, PlannerSettings(), support_height=0.75)[1]
    assert plan.best is not None
    sim = build_sim(table_world([rigid(mesh, at=(0, 0, 0.75))]), model, geo)
    assert run_trial(sim, plan.best.pose, 0).reason == SUCCESS


@pytest.mark.parametrize("change, message", [
    ({"actuator": "nope"}, "actuator"),
    ({"pads": ["pad_a"]}, "pads"),
    ({"pads": ["pad_a", "missing"]}, "missing"),
    ({"tcp": {"site": "missing"}}, "tcp"),
    ({"tcp": {"body": "finger_a"}}, "moves with a joint"),
    ({"ctrl_open": "wide"}, "ctrl_open"),
    ({"grasp_frame": {"axes": {"approach": "z", "closing": "z"}}}, "grasp_frame"),
    ({"colour": "red"}, "unknown field"),
    ({"squeeze_force": 50, "force_limit": 40}, "squeeze_force"),
    ({"squeeze_force": -5}, "squeeze_force"),
    ({"pads": {"colours": ["pad_a"]}}, "pads"),
    ({"pads": {"bodies": ["base"]}}, "at least two geoms"),
])
def test_bad_specs_name_the_field(change, message, tmp_path):
    (tmp_path / "two_finger.xml").write_text(TWO_FINGER_XML)
    spec = {**SPEC, **change}
    (tmp_path / "g.yaml").write_text(yaml.safe_dump(spec))
    with pytest.raises(FormatError, match=message):
        load_gripper_spec(tmp_path / "g.yaml")


def test_unreadable_files_are_named(tmp_path):
    with pytest.raises(FormatError, match="cannot read"):
        load_gripper_spec(tmp_path / "none.yaml")
    (tmp_path / "g.yaml").write_text(yaml.safe_dump({**SPEC, "mjcf": "absent.xml"}))
    with pytest.raises(FormatError, match="absent.xml"):
        load_gripper_spec(tmp_path / "g.yaml")
    (tmp_path / "bad.xml").write_text("<mujoco><worldbody><body name='b'><geom size='x'/></body></worldbody></mujoco>")
    (tmp_path / "h.yaml").write_text(yaml.safe_dump({**SPEC, "mjcf": "bad.xml"}))
    with pytest.raises(FormatError, match="MuJoCo cannot load"):
        load_gripper_spec(tmp_path / "h.yaml")
