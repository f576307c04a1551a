"""`tabletop grasp plan | validate` end to end on generated scenes and on a mesh file."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import trimesh

from scene_gen.grasping.frames import grasp_pose
from toolkit.cli.main import main


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(["grasp", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_plan_then_validate_a_scene_with_any_worker_count(grasp_dataset, tmp_path, capsys):
    plan = tmp_path / "plan.json"
    code, out, _ = _run(capsys, "plan", "--scene", grasp_dataset / "id0", "--out", plan, "--top", "3")
    assert code == 0 and "grasps for" in out
    record = json.loads(plan.read_text())
    assert record["format"] == "tabletop.grasp_plan" and record["instances"] == "ground_truth"
    grasps = [g for o in record["objects"] for g in o["grasps"]]
    assert grasps and all(len(o["grasps"]) <= 3 for o in record["objects"])
    rows = list(csv.DictReader(plan.with_suffix(".csv").open()))
    assert len(rows) == len(grasps)
    for g in grasps:
        T = np.asarray(g["pose"])
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-6)
    r1, r2 = tmp_path / "r1.json", tmp_path / "r2.json"
    code, out, _ = _run(capsys, "validate", "--scene", grasp_dataset / "id0", "--grasps", plan, "--out", r1, "--workers", "1")
    assert code == 0 and "all" in out
    code, _, _ = _run(capsys, "validate", "--scene", grasp_dataset / "id0", "--grasps", plan, "--out", r2, "--workers", "2")
    assert code == 0
    assert r1.read_bytes() == r2.read_bytes() and r1.with_suffix(".csv").read_bytes() == r2.with_suffix(".csv").read_bytes()
    res = json.loads(r1.read_text())
    assert res["summary"]["total"] == len(grasps) == len(res["trials"])
    # every trial of a ground-truth plan targets the instance it was planned for
    by_instance = {t["instance"] for t in res["trials"]}
    assert by_instance <= {o["instance"] for o in record["objects"]}
    assert all(t["target"] == f"obj{t['instance']}" for t in res["trials"])


def test_validate_plans_by_itself_and_the_dataset_mode(grasp_dataset, tmp_path, capsys):
    code, out, _ = _run(capsys, "validate", "--scene", grasp_dataset / "id1", "--top", "2", "--out", tmp_path / "a.json")
    assert code == 0
    res = json.loads((tmp_path / "a.json").read_text())
    assert res["trials"] and {t["rank"] for t in res["trials"]} <= {0, 1}
    code, out, _ = _run(capsys, "validate", "--dataset", grasp_dataset, "--classes", "all", "--out", tmp_path / "d.json")
    assert code == 0 and "lifted" in out and "box-like" in out
    ev = json.loads((tmp_path / "d.json").read_text())
    assert ev["format"] == "tabletop.grasp_evaluation" and ev["meta"]["scenes"] == 3
    assert 0.0 <= ev["lifted"] <= 1.0 and len(ev["objects"]) == len(list(csv.DictReader((tmp_path / "d.csv").open())))


def test_save_records_the_cloud_and_each_grasp_at_its_pose(grasp_dataset, tmp_path, capsys):
    from rrd_readback import read_rrd, vecs

    plan, rrd_plan, rrd_val = tmp_path / "plan.json", tmp_path / "plan.rrd", tmp_path / "val.rrd"
    code, _, _ = _run(capsys, "plan", "--scene", grasp_dataset / "id0", "--out", plan, "--top", "2", "--save", rrd_plan)
    assert code == 0
    grasps = [g for o in json.loads(plan.read_text())["objects"] for g in o["grasps"]]
    entities = read_rrd(rrd_plan)
    assert "/world/cloud/instance" in entities
    for k, g in enumerate(grasps):
        pose = entities[f"/world/grasps/g{k}"]
        T = np.asarray(g["pose"])
        assert np.allclose(vecs(pose["Transform3D:translation"], 3)[0], T[:3, 3], atol=1e-6)
        assert np.allclose(vecs(pose["Transform3D:mat3x3"], 9)[0].reshape(3, 3, order="F"), T[:3, :3], atol=1e-6)
        assert "Boxes3D:half_sizes" in entities[f"/world/grasps/g{k}/gripper"]
    assert f"/world/grasps/g{len(grasps)}" not in entities
    code, _, _ = _run(capsys, "validate", "--scene", grasp_dataset / "id0", "--grasps", plan, "--save", rrd_val,
                      "--out", tmp_path / "val.json")
    assert code == 0
    from toolkit.vis.rerun_log import GRASP_FAILURE, GRASP_SUCCESS

    packed = lambda c: (c[0] << 24) | (c[1] << 16) | (c[2] << 8) | 255  # noqa: E731 (rerun's RGBA u32)
    trials = json.loads((tmp_path / "val.json").read_text())["trials"]
    logged = read_rrd(rrd_val)
    for k, t in enumerate(trials):
        colour = int(np.asarray(logged[f"/world/grasps/g{k}/gripper"]["Boxes3D:colors"])[0])
        assert colour == packed(GRASP_SUCCESS if t["reason"] == "success" else GRASP_FAILURE)
    code, _, err = _run(capsys, "validate", "--dataset", grasp_dataset, "--save", tmp_path / "x.rrd")
    assert code == 2 and "needs --scene" in err and not (tmp_path / "x.rrd").exists()


def test_validate_a_mesh_file(tmp_path, capsys):
    box = trimesh.creation.box([0.05, 0.07, 0.1])  # centred at the origin of its file's frame
    mesh = tmp_path / "box.stl"
    box.export(mesh)
    down = (0, 0, -1)
    poses = np.stack([grasp_pose([0, 0, 0.03], down, [1, 0, 0]),  # 2 cm below the top, in the mesh frame
                      grasp_pose([0.15, 0, 0.03], down, [1, 0, 0]),  # beside it
                      grasp_pose([0, 0, -0.06], down, [1, 0, 0])])  # under the ground
    np.save(tmp_path / "g.npy", poses)
    out = tmp_path / "r.json"
    code, text, _ = _run(capsys, "validate", "--mesh", mesh, "--grasps", tmp_path / "g.npy", "--out", out, "--mass", "0.3")
    assert code == 0
    res = json.loads(out.read_text())
    assert [t["reason"] for t in res["trials"]] == ["success", "missed", "initial_collision"]
    assert res["meta"]["T_world_from_mesh"][2][3] == pytest.approx(0.05)
    # floating without gravity
    code, _, _ = _run(capsys, "validate", "--mesh", mesh, "--grasps", tmp_path / "g.npy", "--out", out, "--no-support",
                      "--gravity", "off")
    assert code == 0 and json.loads(out.read_text())["trials"][0]["reason"] == "success"


@pytest.mark.parametrize("argv, message", [
    (["validate", "--mesh", "missing.stl", "--grasps", "g.npy"], "missing.stl"),
    (["validate", "--mesh", "x.stl"], "--grasps"),
    (["validate"], "exactly one of"),
    (["plan", "--scene", "nowhere/id0", "--out", "p.txt"], ".json"),
    (["validate", "--scene", "nowhere/id3"], "no scene"),
    (["validate", "--mesh", "x.stl", "--grasps", "g.npy", "--workers", "0"], "--workers"),
    (["plan", "--scene", "nowhere/id0", "--out", "p.json", "--planner", "bogus=1"], "bogus"),
])
def test_errors_are_one_line_with_exit_status_2(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, *argv)
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1


def test_bad_grasp_files_are_refused(tmp_path, capsys):
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    box.export(tmp_path / "b.stl")
    np.save(tmp_path / "bad.npy", np.zeros((2, 3, 3)))
    code, _, err = _run(capsys, "validate", "--mesh", tmp_path / "b.stl", "--grasps", tmp_path / "bad.npy")
    assert code == 2 and "bad.npy" in err and "(M, 4, 4)" in err
    (tmp_path / "p.json").write_text(json.dumps({"format": "something else"}))
    code, _, err = _run(capsys, "validate", "--mesh", tmp_path / "b.stl", "--grasps", tmp_path / "p.json")
    assert code == 2 and "not a grasp plan" in err


def test_a_scene_summary_counts_objects_without_a_grasp_as_not_lifted(grasp_dataset, tmp_path, capsys):
    """`validate --scene`: one row per visible object; the headline is lifted objects over all objects,
    so an object that got no grasp (a narrow gripper cannot plan for the wide ones) lowers it."""
    from scene_gen.grasping.scene_model import load_cloud, resolve_scene

    out = tmp_path / "r.json"
    code, text, err = _run(capsys, "validate", "--scene", grasp_dataset / "id0", "--out", out, "--workers", "1",
                           "--gripper-opt", "max_opening=0.045")
    assert code == 0, err
    res = json.loads(out.read_text())
    visible = set(np.unique(load_cloud(resolve_scene(grasp_dataset / "id0").cloud).instance).tolist()) - {0, -1}
    assert {o["instance"] for o in res["objects"]} <= visible and len(res["objects"]) >= 2
    succeeded = {t["target"] for t in res["trials"] if t["reason"] == "success"}
    targeted = {t["target"] for t in res["trials"]}
    for o in res["objects"]:  # agrees with the trials, recounted here
        assert o["lifted"] == (f"obj{o['instance']}" in succeeded)
        assert (o["reason"] == "no_grasp") == (f"obj{o['instance']}" not in targeted)
    lifted, n = sum(o["lifted"] for o in res["objects"]), len(res["objects"])
    assert any(o["reason"] == "no_grasp" for o in res["objects"]), "the narrow gripper should leave an object ungrasped"
    assert res["summary"]["objects_lifted"] == lifted and res["summary"]["objects"] == n
    assert f"lifted {lifted} of {n} objects" in text


def test_predicted_instances_get_class_names(grasp_dataset, tmp_path, capsys):
    """With --instances the trials' class column names the class of the object each segment covers."""
    from scene_gen.grasping.scene_model import load_cloud, load_scene_world, resolve_scene

    files = resolve_scene(grasp_dataset / "id1")
    gt = load_cloud(files.cloud).instance
    pred = np.where(gt > 0, gt + 100, 0)  # the truth under other ids, as a segmenter would number them
    np.savez(tmp_path / "pred.npz", instance=pred.astype(np.int32))
    out = tmp_path / "r.json"
    code, _, _ = _run(capsys, "validate", "--scene", files.scene.parent, "--instances", tmp_path / "pred.npz",
                      "--out", out, "--workers", "1")
    assert code == 0
    labels = {o.instance_id: o.label for o in load_scene_world(files).world.objects}
    trials = json.loads(out.read_text())["trials"]
    assert trials and all(t["class"] == labels[t["instance"] - 100] for t in trials)


def test_validate_draws_the_grasps_as_a_png(grasp_dataset, tmp_path, capsys):
    """`validate --scene --png`: a picture with the outcome colours of the trials that ran (and a refused
    path writes nothing)."""
    from PIL import Image

    from toolkit.vis.pictures import OUTCOME_COLORS

    png, out = tmp_path / "g.png", tmp_path / "r.json"
    code, _, err = _run(capsys, "validate", "--scene", grasp_dataset / "id0", "--out", out, "--png", png,
                        "--workers", "1")
    assert code == 0, err
    pixels = np.asarray(Image.open(png).convert("RGB")).reshape(-1, 3)
    reasons = [t["reason"] for t in json.loads(out.read_text())["trials"]]
    for outcome, present in (("success", "success" in reasons), ("failure", any(r != "success" for r in reasons))):
        seen = np.all(pixels == np.asarray(OUTCOME_COLORS[outcome], np.uint8), axis=1).sum()
        assert (seen > 20) == present, (outcome, seen, reasons)
    code, _, err = _run(capsys, "validate", "--scene", grasp_dataset / "id0", "--png", tmp_path / "g.jpg")
    assert code == 2 and "expected a .png" in err and not (tmp_path / "g.jpg").exists()
