"""Per-scene grasp labels (issue 19): `generate grasps.enabled=true` on a real 2-scene run, the files, the
card, determinism, and the replay of stored grasps with `tabletop grasp validate` (Done-when 2)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from tests.grasp.conftest import GRASP_SCENES

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.fixture(scope="module")
def labelled(tmp_path_factory) -> Path:
    """A 2-scene vanilla run (seed 11) with grasp labels."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    root = tmp_path_factory.mktemp("grasp_labels")
    cfg = resolve_generate_config("vanilla", None, (*GRASP_SCENES, "grasps.enabled=true"))
    generate_dataset(root, 2, seed=11, cfg=cfg, progress=False)
    return root


def _sides(root: Path) -> list[Path]:
    return sorted(root.glob("sidecar/TO-*/id*"))


def test_every_scene_gets_200_tried_grasps_with_5_per_object(labelled):
    from scene_gen.grasping.trial import REASONS

    sides = _sides(labelled)
    assert len(sides) == 2
    outcomes = set()
    for side in sides:
        rec = json.loads((side / "scene.json").read_text())
        with np.load(side / "grasps.npz", allow_pickle=False) as z:
            g = {k: z[k] for k in z.files}
        n = len(g["pose"])
        assert n >= 200 and g["pose"].shape == (n, 4, 4) and g["pose"].dtype == np.float32
        R = g["pose"][:, :3, :3].astype(np.float64)
        assert np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max() < 1e-5  # rigid poses
        ids = [o["instance_id"] for o in rec["objects"]]
        counts = {i: int((g["instance"] == i).sum()) for i in ids}
        assert min(counts.values()) >= 5, counts
        assert set(g["instance"].tolist()) <= set(ids)
        cls_of = {o["instance_id"]: o["class_id"] for o in rec["objects"]}
        assert all(cls_of[int(i)] == int(c) for i, c in zip(g["instance"], g["class_id"], strict=True))
        assert tuple(g["reason_names"].tolist()) == REASONS
        assert np.array_equal(g["success"], g["reason"] == REASONS.index("success"))
        outcomes |= set(g["success"].tolist())
        # scene.json lists the files (so the manifest hashes them) and summarises the outcomes
        assert rec["files"]["grasps"].endswith("grasps.npz") and rec["files"]["grasps_csv"].endswith("grasps.csv")
        assert rec["grasps"]["tried"] == n and rec["grasps"]["success"] == int(g["success"].sum())
    assert outcomes == {True, False}  # successes and failures
    manifest = [json.loads(line) for line in (labelled / "manifest.jsonl").read_text().splitlines()]
    assert all({"grasps", "grasps_csv"} <= set(m["files"]) for m in manifest)


def test_dataset_card_per_class_success_matches_the_files(labelled):
    from toolkit.taxonomy import class_name

    card = json.loads((labelled / "dataset_card.json").read_text())["grasps"]
    tried, ok = {}, {}
    for side in _sides(labelled):
        with np.load(side / "grasps.npz", allow_pickle=False) as z:
            for c, s in zip(z["class_id"].tolist(), z["success"].tolist(), strict=True):
                tried[class_name(c)] = tried.get(class_name(c), 0) + 1
                ok[class_name(c)] = ok.get(class_name(c), 0) + int(s)
    assert {c: v["tried"] for c, v in card["per_class"].items()} == tried
    assert {c: v["success"] for c, v in card["per_class"].items()} == ok
    assert card["tried"] == sum(tried.values()) and card["min_per_scene"] >= 200
    assert "Grasps (" in (labelled / "README.md").read_text()


def test_vgn_csv_agrees_with_the_npz(labelled):
    from scipy.spatial.transform import Rotation

    side = _sides(labelled)[0]
    rows = list(csv.DictReader((side / "grasps.csv").open()))
    assert list(rows[0]) == ["scene_id", "qx", "qy", "qz", "qw", "x", "y", "z", "width", "label"]
    with np.load(side / "grasps.npz", allow_pickle=False) as z:
        pose, success = z["pose"].astype(np.float64), z["success"]
    assert len(rows) == len(pose)
    for r, T, ok in zip(rows, pose, success, strict=True):
        R_vgn = Rotation.from_quat([float(r[k]) for k in ("qx", "qy", "qz", "qw")]).as_matrix()
        # VGN: fingers close along its y axis, approach along z: y_vgn = our x, z_vgn = our z
        assert np.allclose(R_vgn[:, 1], T[:3, 0], atol=1e-6) and np.allclose(R_vgn[:, 2], T[:3, 2], atol=1e-6)
        assert np.allclose([float(r[k]) for k in "xyz"], T[:3, 3], atol=1e-7)
        assert int(r["label"]) == int(ok)


def test_contact_indices_are_the_cloud_points_between_the_pads(labelled):
    from scene_gen.grasping.labels import gripper_of
    from scene_gen.grasping.scene_model import load_cloud

    _, geo = gripper_of("")
    lo = np.array([geo.pad_x[0], geo.pad_y[0], geo.pad_z[0]])
    hi = np.array([geo.pad_x[1], geo.pad_y[1], geo.pad_z[1]])
    side = _sides(labelled)[0]
    rec = json.loads((side / "scene.json").read_text())
    cloud = load_cloud(labelled / rec["files"]["cloud"])
    with np.load(side / "grasps.npz", allow_pickle=False) as z:
        pose, idx, off = z["pose"].astype(np.float64), z["contact_indices"], z["contact_offsets"]
        inst, success = z["instance"], z["success"]
    hits = []
    for k in range(0, len(pose), 7):  # brute force over every point of the written cloud
        Ti = np.linalg.inv(pose[k])
        local = cloud.xyz @ Ti[:3, :3].T + Ti[:3, 3]
        expect = np.flatnonzero(np.all((local >= lo) & (local <= hi), axis=1))
        assert np.array_equal(idx[off[k]:off[k + 1]], expect)
    for k in np.flatnonzero(success):
        hits.append((cloud.instance[idx[off[k]:off[k + 1]]] == inst[k]).any())
    assert np.mean(hits) >= 0.9  # a lifted object was between the pads, and the cloud saw it there


def test_relabelling_a_saved_scene_gives_the_same_bytes(labelled):
    """Same seed -> same bytes: the labeller run again on the scene and cloud read back from disk."""
    from scene_gen.grasping.labels import LabelSettings, label_scene
    from scene_gen.grasping.scene_model import load_cloud
    from toolkit.contracts import Scene, load
    from toolkit.io import npz_bytes

    side = _sides(labelled)[1]
    rec = json.loads((side / "scene.json").read_text())
    scene = load(Scene, side / "scene.npz")
    again = label_scene(scene, load_cloud(labelled / rec["files"]["cloud"]), LabelSettings(), rec["seed"],
                        collision=rec["config"]["physics"]["collision"])
    assert npz_bytes(again.arrays()) == (side / "grasps.npz").read_bytes()


def test_replaying_50_stored_grasps_reproduces_every_outcome(labelled, tmp_path, capsys):
    """Done-when 2: `tabletop grasp validate --scene DIR/idN --grasps grasps.npz` gives the stored outcomes."""
    from scene_gen.grasping.labels import scalar
    from toolkit.cli.main import main
    from toolkit.io import write_npz_atomic

    side = _sides(labelled)[0]
    with np.load(side / "grasps.npz", allow_pickle=False) as z:
        g = {k: z[k] for k in z.files}
    # 50 stored grasps spread over the file (both outcomes): a grasps.npz of those rows only
    pick = np.linspace(0, len(g["pose"]) - 1, 50).round().astype(int)
    assert len(set(pick.tolist())) == 50 and len(set(g["success"][pick].tolist())) == 2
    sub = dict(g)
    for key in ("pose", "width", "instance", "class_id", "success", "reason", "source", "score"):
        sub[key] = g[key][pick]
    lengths = np.diff(g["contact_offsets"])[pick]
    sub["contact_indices"] = np.concatenate([g["contact_indices"][g["contact_offsets"][k]:g["contact_offsets"][k + 1]]
                                             for k in pick])
    sub["contact_offsets"] = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    write_npz_atomic(tmp_path / "some.npz", sub)
    out = tmp_path / "replay.json"
    code = main(["grasp", "validate", "--scene", str(labelled / side.name), "--grasps", str(tmp_path / "some.npz"),
                 "--out", str(out)])
    assert code == 0
    res = json.loads(out.read_text())
    names = g["reason_names"].tolist()
    assert [t["reason"] for t in res["trials"]] == [names[r] for r in g["reason"][pick]]
    assert res["meta"]["seed"] == scalar(g["trial_seed"]) and res["meta"]["gripper_hash"] == scalar(g["gripper_hash"])
    assert {o["instance"] for o in res["meta"]["objects"]} >= set(g["instance"][pick].tolist())
    rows = list(csv.DictReader(out.with_suffix(".csv").open()))
    assert [r["success"] == "true" for r in rows] == g["success"][pick].tolist()
    assert "other trial settings" not in capsys.readouterr().err
    # other trial settings than the stored ones: replayed, with a note naming the file and the field
    code = main(["grasp", "validate", "--scene", str(labelled / side.name), "--grasps", str(tmp_path / "some.npz"),
                 "--trial", "hold_time=0.1"])
    err = capsys.readouterr().err
    assert code == 0 and "some.npz was labelled with other trial settings (field 'trial')" in err


def test_replay_with_another_gripper_is_refused(labelled, capsys):
    from toolkit.cli.main import main

    side = _sides(labelled)[0]
    code = main(["grasp", "validate", "--scene", str(labelled / side.name), "--grasps", str(side / "grasps.npz"),
                 "--gripper-opt", "force_limit=10"])
    err = capsys.readouterr().err
    assert code != 0 and "gripper_hash" in err and "grasps.npz" in err


def test_a_broken_grasps_file_names_the_file_and_field(tmp_path, labelled):
    from scene_gen.grasping.labels import read_scene_grasps
    from toolkit.errors import FormatError
    from toolkit.io import write_npz_atomic

    with np.load(_sides(labelled)[0] / "grasps.npz", allow_pickle=False) as z:
        g = {k: z[k] for k in z.files}
    bad = {k: v for k, v in g.items() if k != "instance"}
    write_npz_atomic(tmp_path / "bad.npz", bad)
    with pytest.raises(FormatError, match=r"bad\.npz: missing field 'instance'"):
        read_scene_grasps(tmp_path / "bad.npz")
    g["contact_offsets"] = g["contact_offsets"][::-1].copy()
    write_npz_atomic(tmp_path / "off.npz", g)
    with pytest.raises(FormatError, match=r"off\.npz: field 'contact_offsets'"):
        read_scene_grasps(tmp_path / "off.npz")


@pytest.mark.slow  # worker-count independence of generate is also checked in test_generate_runs
def test_a_second_run_with_two_workers_writes_the_same_bytes(labelled, tmp_path):
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    cfg = resolve_generate_config("vanilla", None, (*GRASP_SCENES, "grasps.enabled=true"))
    generate_dataset(tmp_path, 2, seed=11, cfg=cfg, progress=False, workers=2)
    for side in _sides(labelled):
        other = tmp_path / side.relative_to(labelled)
        for name in ("grasps.npz", "grasps.csv", "scene.json"):
            assert (other / name).read_bytes() == (side / name).read_bytes(), name


def test_default_run_writes_no_grasps(grasp_dataset):
    assert not list(grasp_dataset.glob("sidecar/*/*/grasps.*"))
    assert all("grasps" not in json.loads(p.read_text()) for p in grasp_dataset.glob("sidecar/*/*/scene.json"))
    assert "grasps" not in json.loads((grasp_dataset / "dataset_card.json").read_text())


def test_mesh_results_record_the_mass_friction_gripper_and_trial_used(tmp_path):
    import trimesh

    from scene_gen.grasping.frames import grasp_pose
    from scene_gen.grasping.labels import gripper_hash, gripper_of
    from toolkit.cli.main import main

    box = trimesh.creation.box((0.05, 0.05, 0.1))
    box.export(tmp_path / "box.obj")
    np.save(tmp_path / "g.npy", np.stack([grasp_pose([0, 0, 0.07], (0, 0, -1), (1, 0, 0))]))
    out = tmp_path / "r.json"
    code = main(["grasp", "validate", "--mesh", str(tmp_path / "box.obj"), "--grasps", str(tmp_path / "g.npy"),
                 "--mass", "0.45", "--friction", "0.35", "--trial", "lift_height=0.1", "--out", str(out)])
    assert code == 0
    meta = json.loads(out.read_text())["meta"]
    assert [(o["mass"], o["friction"]) for o in meta["objects"]] == [(0.45, 0.35)]
    assert meta["gripper"] == "parallel_jaw" and meta["gripper_hash"] == gripper_hash(gripper_of("")[0])
    assert meta["trial"]["lift_height"] == 0.1 and meta["seed"] == 0
    rows = list(csv.DictReader(out.with_suffix(".csv").open()))
    assert rows[0]["success"] == ("true" if rows[0]["reason"] == "success" else "false")


def test_the_labels_record_their_protocol_and_full_is_the_validators(labelled):
    """grasps.npz's `trial` is the protocol the labels were tried with (the shorter "label" one by default),
    `grasps.protocol=full` asks for the validator's default, and a bad value is one line naming the setting."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.grasping.labels import LabelSettings, label_settings_of, label_trial, scalar, trial_json
    from scene_gen.grasping.trial import TrialSettings
    from toolkit.errors import ConfigError

    side = _sides(labelled)[0]
    with np.load(side / "grasps.npz", allow_pickle=False) as z:
        stored = json.loads(str(scalar(z["trial"])))
    assert stored == json.loads(trial_json(label_trial("label")))
    assert stored["lift_height"] == 0.10 and stored["hold_time"] == 0.1 and stored["lift_time"] == 0.25
    full = label_trial("full")
    assert full == TrialSettings()
    # the label protocol changes only the observation after closing
    differ = {k for k, v in json.loads(trial_json(full)).items() if stored[k] != v}
    assert differ == {"lift_height", "lift_time", "hold_time"}
    cfg = resolve_generate_config("vanilla", None, ("grasps.enabled=true", "grasps.protocol=full"))
    assert label_settings_of(cfg).protocol == "full"
    with pytest.raises(ConfigError, match="protocol"):
        resolve_generate_config("vanilla", None, ("grasps.protocol=fast",))
    with pytest.raises(ConfigError, match="grasps.protocol"):
        LabelSettings(protocol="fast")
