"""MJCF grippers with the traits of MuJoCo Menagerie's Franka hand and Robotiq 2F-85, used unmodified.

The tests write the grippers themselves (no downloads): unnamed geoms, meshes and a texture in folders
named by the compiler's meshdir / texturedir, pads stacked along the approach axis (named by class) or
side by side (named by body), the gripper's own <option>, and a weak position servo (the Franka hand's
2.5 N class), then load them from another working directory with a spec file giving `squeeze_force`.
"""

from __future__ import annotations

import logging
import os
import shutil

import numpy as np
import pytest
import trimesh
import yaml
from grasp_testdata import box_mesh, single_world, top_down
from PIL import Image

from scene_gen.grasping.gripper import measure_gripper
from scene_gen.grasping.mjcf_gripper import gripper_model_from_xml, load_gripper_spec
from scene_gen.grasping.trial import SUCCESS, run_trial
from scene_gen.grasping.world import build_sim
from toolkit.errors import FormatError
from toolkit.seeding import make_rng

# Like Menagerie's franka_emika_panda/hand.xml: nothing but the bodies, joints and actuator named; two
# pad boxes per finger stacked along the approach axis (class "pad"); the servo's kp is 100 per metre of
# the tendon "split" (0.5 q1 + 0.5 q2), so it squeezes an object 4 cm wide with 100 x 0.02 x 0.5 = 1 N.
FRANKA_LIKE = """
<mujoco model="panda_hand_like">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>
  <option integrator="implicitfast" impratio="10"/>
  <default>
    <default class="panda">
      <joint armature="0.1" damping="1"/>
      <general dyntype="none" biastype="affine" ctrlrange="0 255" forcerange="-100 100"/>
      <default class="collision"><geom type="mesh" group="3"/>
        <default class="pad"><geom type="box" size="0.0085 0.004 0.0085" friction="1 0.005 0.0001"/></default>
      </default>
    </default>
  </default>
  <asset><mesh file="hand.stl"/></asset>
  <worldbody>
    <body name="hand" childclass="panda">
      <geom mesh="hand" class="collision" pos="0 0 0.03"/>
      <body name="left_finger" pos="0 0 0.0584">
        <joint name="finger_joint1" type="slide" axis="0 1 0" range="0 0.04"/>
        <geom type="box" size="0.01 0.004 0.02" pos="0 0.012 0.025" class="collision"/>
        <geom class="pad" pos="0 0.0055 0.0445"/>
        <geom class="pad" size="0.0085 0.004 0.004" pos="0 0.0055 0.031"/>
      </body>
      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1">
        <joint name="finger_joint2" type="slide" axis="0 1 0" range="0 0.04"/>
        <geom type="box" size="0.01 0.004 0.02" pos="0 0.012 0.025" class="collision"/>
        <geom class="pad" pos="0 0.0055 0.0445"/>
        <geom class="pad" size="0.0085 0.004 0.004" pos="0 0.0055 0.031"/>
      </body>
    </body>
  </worldbody>
  <contact><exclude body1="hand" body2="left_finger"/><exclude body1="hand" body2="right_finger"/></contact>
  <tendon><fixed name="split"><joint joint="finger_joint1" coef="0.5"/><joint joint="finger_joint2" coef="0.5"/></fixed></tendon>
  <equality><joint joint1="finger_joint1" joint2="finger_joint2" solimp="0.95 0.99 0.001" solref="0.005 1"/></equality>
  <actuator>
    <general class="panda" name="actuator8" tendon="split" gainprm="0.01568627451 0 0" biasprm="0 -100 -10"/>
  </actuator>
</mujoco>
"""
FRANKA_SPEC = {"mjcf": "hand.xml", "actuator": "actuator8", "ctrl_open": 255, "ctrl_close": 0, "tcp": {"body": "hand"},
               "grasp_frame": {"position": [0, 0, 0.1034], "axes": {"approach": "z", "closing": "y"}},
               "pads": {"classes": ["pad"]}, "squeeze_force": 70}

# Like a Robotiq 2F-85 in Menagerie: a textured base mesh (meshdir "meshes", texturedir "textures"),
# pads that are bodies holding two boxes side by side, its own cone / impratio (and a gravity the trial
# world must not take), one weak servo on one finger and the other coupled by an equality.
ROBOTIQ_LIKE = """
<mujoco model="two_f_like">
  <compiler angle="radian" meshdir="meshes" texturedir="textures"/>
  <option cone="elliptic" impratio="10" gravity="0 0 -5"/>
  <asset>
    <texture name="grey" type="2d" file="grey.png"/>
    <material name="metal" texture="grey"/>
    <mesh name="base_mesh" file="base.obj"/>
  </asset>
  <worldbody>
    <body name="base">
      <geom type="mesh" mesh="base_mesh" material="metal" pos="0 0 -0.06"/>
      <site name="pinch" pos="0 0 0.1"/>
      <body name="left_driver" pos="0 0 0.1">
        <joint name="left_slide" type="slide" axis="1 0 0" range="0 0.0425" damping="2" armature="0.05"/>
        <geom type="box" size="0.006 0.012 0.025" pos="0.012 0 -0.005"/>
        <body name="left_pad">
          <geom type="box" size="0.003 0.0055 0.011" pos="0.003 -0.006 0" friction="1 0.005 0.0001"/>
          <geom type="box" size="0.003 0.0055 0.011" pos="0.003 0.006 0" friction="1 0.005 0.0001"/>
        </body>
      </body>
      <body name="right_driver" pos="0 0 0.1">
        <joint name="right_slide" type="slide" axis="-1 0 0" range="0 0.0425" damping="2" armature="0.05"/>
        <geom type="box" size="0.006 0.012 0.025" pos="-0.012 0 -0.005"/>
        <body name="right_pad">
          <geom type="box" size="0.003 0.0055 0.011" pos="-0.003 -0.006 0" friction="1 0.005 0.0001"/>
          <geom type="box" size="0.003 0.0055 0.011" pos="-0.003 0.006 0" friction="1 0.005 0.0001"/>
        </body>
      </body>
    </body>
  </worldbody>
  <contact><exclude body1="left_driver" body2="right_driver"/><exclude body1="left_pad" body2="right_pad"/></contact>
  <equality><joint joint1="right_slide" joint2="left_slide"/></equality>
  <actuator>
    <position name="fingers" joint="left_slide" kp="60" kv="2" ctrlrange="0 0.0425" forcerange="-5 5"/>
  </actuator>
</mujoco>
"""
ROBOTIQ_SPEC = {"mjcf": "2f_like.xml", "actuator": "fingers", "ctrl_open": 0.0425, "ctrl_close": 0.0,
                "tcp": {"site": "pinch"}, "pads": {"bodies": ["left_pad", "right_pad"]}, "squeeze_force": 60}


def _write(folder, xml, xml_name, spec):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / xml_name).write_text(xml)
    (folder / "spec.yaml").write_text(yaml.safe_dump(spec))
    return folder / "spec.yaml"


@pytest.fixture(scope="module")
def grippers(tmp_path_factory):
    root = tmp_path_factory.mktemp("menagerie_like")
    (root / "franka" / "assets").mkdir(parents=True)
    trimesh.creation.box((0.2, 0.06, 0.06)).export(root / "franka" / "assets" / "hand.stl")
    franka = _write(root / "franka", FRANKA_LIKE, "hand.xml", FRANKA_SPEC)
    (root / "robotiq" / "meshes").mkdir(parents=True)
    (root / "robotiq" / "textures").mkdir(parents=True)
    trimesh.creation.cylinder(radius=0.04, height=0.08).export(root / "robotiq" / "meshes" / "base.obj")
    Image.fromarray(np.full((8, 8, 3), 128, np.uint8)).save(root / "robotiq" / "textures" / "grey.png")
    robotiq = _write(root / "robotiq", ROBOTIQ_LIKE, "2f_like.xml", ROBOTIQ_SPEC)
    return {"franka": franka, "robotiq": robotiq}


@pytest.fixture(scope="module")
def loaded(grippers, tmp_path_factory):
    """Each gripper loaded with another working directory, then its files deleted (the bytes travel)."""
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    cwd = os.getcwd()
    os.chdir(elsewhere)
    try:
        out = {}
        for name, spec in grippers.items():
            model = load_gripper_spec(os.path.relpath(spec, elsewhere))
            out[name] = (model, measure_gripper(model))
    finally:
        os.chdir(cwd)
    return out


def test_unnamed_geoms_become_pads_by_class_and_by_body(loaded):
    franka, _ = loaded["franka"]
    robotiq, _ = loaded["robotiq"]
    assert len(franka.pad_geoms) == 4 and all(g.startswith("geom") for g in franka.pad_geoms)
    assert len(robotiq.pad_geoms) == 4
    # naming the same geoms one by one gives the same gripper
    xml = FRANKA_LIKE.replace('meshdir="assets"', 'meshdir="assets"')
    assets = dict(franka.assets)
    by_name = gripper_model_from_xml(xml, {**{k: v for k, v in FRANKA_SPEC.items() if k not in ("mjcf", "squeeze_force")},
                                           "pads": list(franka.pad_geoms)}, assets=assets)
    assert by_name.pad_geoms == franka.pad_geoms
    with pytest.raises(FormatError, match="pads.classes"):
        gripper_model_from_xml(xml, {**FRANKA_SPEC, "pads": {"classes": ["nope"]}}, assets=assets)
    with pytest.raises(FormatError, match="pads.bodies"):
        gripper_model_from_xml(xml, {**FRANKA_SPEC, "pads": {"bodies": ["nope"]}}, assets=assets)


def test_pad_region_is_the_union_per_finger_intersected_across(loaded):
    _, fg = loaded["franka"]
    # stacked pads: z from the lower pad's bottom (0.031 - 0.004) to the upper pad's top (0.0445 + 0.0085)
    # in the finger frame, the finger at 0.0584 and the TCP at 0.1034 above the hand
    lo, hi = 0.0584 + 0.027 - 0.1034, 0.0584 + 0.053 - 0.1034
    assert fg.pad_z == pytest.approx((lo, hi), abs=1e-6) and fg.pad_z[1] - fg.pad_z[0] == pytest.approx(0.026)
    assert fg.pad_y == pytest.approx((-0.0085, 0.0085), abs=1e-6)
    _, rg = loaded["robotiq"]
    assert rg.pad_y == pytest.approx((-0.0115, 0.0115), abs=1e-6)  # two 11 mm boxes 1 mm apart: one 23 mm pad
    assert rg.pad_z == pytest.approx((-0.011, 0.011), abs=1e-6)


def test_squeeze_force_is_what_the_pads_press_with(loaded):
    for name, spec in (("franka", FRANKA_SPEC), ("robotiq", ROBOTIQ_SPEC)):
        model, geo = loaded[name]
        assert geo.squeeze == pytest.approx(spec["squeeze_force"], rel=0.05), name
    # the unmodified servo: kp 100 on the tendon 0.5 (q1 + q2) pulls each finger with 0.5 x 100 x L,
    # L the tendon length when the pads touch the probe (opening / 4 from the centre, face 1.5 mm off the joint)
    franka, fg = loaded["franka"]
    weak = gripper_model_from_xml(FRANKA_LIKE, {k: v for k, v in FRANKA_SPEC.items() if k != "squeeze_force"},
                                  assets=dict(franka.assets))
    L = fg.opening / 4 - 0.0015
    assert measure_gripper(weak).squeeze == pytest.approx(0.5 * 100 * L, rel=0.1)


def test_the_grippers_own_options_are_kept_or_the_conflict_reported(loaded):
    world = single_world(box_mesh((0.05, 0.05, 0.1)))
    franka, fg = loaded["franka"]
    sim = build_sim(world, franka, fg)
    assert sim.model.opt.impratio == 10 and any(n.startswith("impratio") for n in sim.option_notes)
    robotiq, rg = loaded["robotiq"]
    sim = build_sim(world, robotiq, rg)
    assert sim.model.opt.impratio == 10
    assert any("gravity" in n and "conflict" in n for n in sim.option_notes)
    assert sim.model.opt.gravity[2] == pytest.approx(-9.81)


def test_no_mujoco_log_in_the_working_directory(loaded, tmp_path, monkeypatch, caplog):
    import mujoco

    monkeypatch.chdir(tmp_path)
    franka, fg = loaded["franka"]
    sim = build_sim(single_world(box_mesh()), franka, fg)
    sim.data.qpos[:] = np.nan  # MuJoCo warns: "Nan, Inf or huge value in QPOS"
    with caplog.at_level(logging.WARNING, logger="mujoco"):
        mujoco.mj_step(sim.model, sim.data)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert any("QPOS" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("name", ["franka", "robotiq"])
def test_each_lifts_a_300_g_box_in_nine_of_ten_top_grasps(loaded, grippers, name, tmp_path, monkeypatch):
    model, geo = loaded[name]
    monkeypatch.chdir(tmp_path)
    gone = tmp_path / "moved"
    shutil.move(str(grippers[name].parent), gone)  # the files are gone: the model carries their bytes
    try:
        rng = make_rng(19, "menagerie_like", name)
        ok, n = 0, 20
        for _ in range(n):
            size = (rng.uniform(0.03, 0.06), rng.uniform(0.03, 0.06), rng.uniform(0.08, 0.12))
            sim = build_sim(single_world(box_mesh(size), mass=0.3), model, geo)
            yaw = rng.uniform(-0.15, 0.15)
            T = top_down(x=rng.uniform(-0.004, 0.004), y=rng.uniform(-0.004, 0.004), z=size[2] - 0.02,
                         closing=(np.cos(yaw), np.sin(yaw), 0.0))
            r = run_trial(sim, T, 0)
            assert r.reason != "unstable", r.detail
            ok += r.reason == SUCCESS
        assert ok >= 0.9 * n, f"{name}: {ok}/{n}"
    finally:
        shutil.move(str(gone), grippers[name].parent)


def test_the_unmodified_weak_servo_drops_the_box(loaded):
    franka, _ = loaded["franka"]
    weak = gripper_model_from_xml(FRANKA_LIKE, {k: v for k, v in FRANKA_SPEC.items() if k != "squeeze_force"},
                                  assets=dict(franka.assets))
    sim = build_sim(single_world(box_mesh((0.05, 0.05, 0.1)), mass=0.3), weak, measure_gripper(weak))
    r = run_trial(sim, top_down(z=0.08), 0)
    assert r.reason in ("slipped", "dropped") and r.lift < 0.05, r.detail
    assert r.analytic_holds is False and r.analytic_reason == "load"  # 1 N x mu 0.77 x 2 < 0.3 kg x g
