"""`tabletop segment`: a trained checkpoint -> full-resolution predictions that `tabletop evaluate` scores."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import write_scenes

from loaders.convert import convert_scene
from loaders.label_maps import get_label_map
from loaders.torch.collate import collate_points
from loaders.torch.dataset import to_tensors
from loaders.torch.transforms import GridSample
from toolkit.cli.main import main as tabletop
from training.checkpoint import load_model
from training.config import load_train_config
from training.instances import ScoreNet
from training.instances.scorenet import load_scorenet, save_scorenet
from training.train import train

SMOKE = Path(__file__).resolve().parents[2] / "training" / "configs" / "smoke.yaml"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """Four synthetic scenes and a smoke-size model trained on them for 10 epochs (CPU, ~20 s)."""
    tmp = tmp_path_factory.mktemp("segment")
    scenes = write_scenes(tmp / "scenes", range(4))[0].parent
    cfg = load_train_config(
        SMOKE, [f"data.train=[{scenes}]", f"data.val=[{scenes}]", "train.threads=1", "train.epochs=10"]
    )
    train(cfg, tmp / "run")
    return {"tmp": tmp, "scenes": scenes, "ckpt": tmp / "run" / "checkpoints" / "last.pt"}


def segment(trained, out, *extra):
    return tabletop(
        [
            "segment",
            "--model",
            str(trained["ckpt"]),
            str(trained["scenes"]),
            "--out",
            str(out),
            "--device",
            "cpu",
            *extra,
        ]
    )


def test_predictions_are_the_networks_at_full_resolution_and_evaluate(trained, tmp_path, capsys):
    out = tmp_path / "pred"
    assert segment(trained, out) == 0
    model, cfg = load_model(trained["ckpt"])
    lm = get_label_map(cfg.data.label_map)
    for scene in sorted(trained["scenes"].glob("id*.npz")):
        d = np.load(scene)
        p = np.load(out / scene.name)
        n = len(d["xyz"])
        assert p["semantic"].shape == (n,) and p["instance"].shape == (n,)
        # independent path: grid-sample, run the network, take the argmax, map back through `inverse`
        vox = GridSample(cfg.data.voxel_size, return_inverse=True, random_point=False)(
            {"coord": d["xyz"], "color": d["color"].astype(np.float32)}, None
        )
        batch = collate_points([to_tensors({"coord": vox["coord"], "color": vox["color"]})])
        with torch.no_grad():
            logits = model(batch)["seg_logits"]
        expected = lm.decode(logits.argmax(1).numpy())[vox["inverse"]]
        assert np.array_equal(p["semantic"], expected)
        # every voxel's points share one instance; instances are ids 1..K with a score and a class each
        k = len(p["scores"])
        assert p["instance"].max() == k and np.all((p["scores"] > 0) & (p["scores"] <= 1))
        first = np.zeros(vox["inverse"].max() + 1, np.int64)
        first[vox["inverse"]] = p["instance"]
        assert np.array_equal(first[vox["inverse"]], p["instance"])
        for i in range(1, k + 1):  # an instance's points carry its class as their semantic id
            assert np.all(p["semantic"][p["instance"] == i] == p["classes"][i - 1])
    run = json.loads((out / "segment.json").read_text())
    assert [s["name"] for s in run["scenes"]] == ["id0", "id1", "id2", "id3"]
    capsys.readouterr()
    report = tmp_path / "report"
    assert (
        tabletop(["evaluate", "--pred", str(out), "--gt", str(trained["scenes"]), "--out", str(report)]) == 0
    )
    doc = json.loads((report / "evaluation.json").read_text())
    # the trained smoke model separates the three objects from the table
    assert doc["semantic"]["52_plus_background"]["miou"] >= 0.5 and doc["instance"]["ap50"] >= 0.5


def test_segment_is_deterministic_and_reads_pointcept_folders(trained, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert segment(trained, a) == 0 and segment(trained, b) == 0
    for f in sorted(a.glob("id*.npz")):
        assert f.read_bytes() == (b / f.name).read_bytes()
    folder = convert_scene(trained["scenes"] / "id1.npz", tmp_path / "pc" / "id1", to="pointcept")
    c = tmp_path / "c"
    assert (
        tabletop(
            ["segment", "--model", str(trained["ckpt"]), str(folder), "--out", str(c), "--device", "cpu"]
        )
        == 0
    )
    assert (c / "id1.npz").read_bytes() == (a / "id1.npz").read_bytes()


def test_scorenet_file_scores_the_instances(trained, tmp_path, capsys):
    width = load_model(trained["ckpt"])[1].model.widths[0]
    path = tmp_path / "scorenet.pt"
    save_scorenet(path, ScoreNet(width, seed=5))
    assert torch.equal(load_scorenet(path).head[0].weight, ScoreNet(width, seed=5).head[0].weight)
    plain, scored = tmp_path / "plain", tmp_path / "scored"
    assert segment(trained, plain) == 0 and segment(trained, scored, "--scorenet", str(path)) == 0
    a, b = np.load(plain / "id0.npz"), np.load(scored / "id0.npz")
    assert len(b["scores"]) > 0 and not np.allclose(np.sort(a["scores"]), np.sort(b["scores"]))
    assert json.loads((scored / "segment.json").read_text())["scorenet"] == str(path)
    save_scorenet(path, ScoreNet(width + 1, seed=5))
    capsys.readouterr()
    assert segment(trained, tmp_path / "bad", "--scorenet", str(path)) == 2
    assert f"expects {width + 1}-wide features" in capsys.readouterr().err


def test_bad_inputs_are_one_line_errors(trained, tmp_path, capsys):
    ckpt = str(trained["ckpt"])
    cases = [
        (
            [
                "segment",
                "--model",
                str(tmp_path / "none.pt"),
                str(trained["scenes"]),
                "--out",
                str(tmp_path / "o"),
            ],
            "no such checkpoint",
        ),
        (["segment", "--model", ckpt, str(tmp_path / "missing"), "--out", str(tmp_path / "o")], "missing"),
        (
            [
                "segment",
                "--model",
                ckpt,
                str(trained["scenes"] / "id0.npz"),
                str(tmp_path),
                "--out",
                str(tmp_path / "o"),
            ],
            "holds no TO-Scene",
        ),
        (
            [
                "segment",
                "--model",
                ckpt,
                str(trained["scenes"]),
                "--out",
                str(tmp_path / "o"),
                "--nms-iou",
                "2",
            ],
            "--nms-iou",
        ),
    ]
    for argv, message in cases:
        assert tabletop(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    dup = tmp_path / "dup" / "x"
    dup.mkdir(parents=True)
    (dup / "id0.npz").write_bytes((trained["scenes"] / "id0.npz").read_bytes())
    assert (
        tabletop(["segment", "--model", ckpt, str(trained["scenes"]), str(dup), "--out", str(tmp_path / "o")])
        == 2
    )
    assert "share the name 'id0'" in capsys.readouterr().err


def test_save_records_each_scene_with_its_predictions(trained, tmp_path):
    from rrd_readback import read_rrd, vecs

    out, rrd = tmp_path / "pred", tmp_path / "seg.rrd"
    assert segment(trained, out, "--save", str(rrd)) == 0
    entities = read_rrd(rrd)
    names = sorted(p.stem for p in out.glob("*.npz"))
    assert names
    for name in names:
        pred = np.load(out / f"{name}.npz")
        for part in ("rgb", "class", "instance"):
            assert f"/world/{name}/prediction/{part}" in entities, sorted(entities)
        logged = entities[f"/world/{name}/prediction/instance"]
        ids = np.asarray(logged["Points3D:class_ids"]) if "Points3D:class_ids" in logged else None
        assert ids is not None and np.array_equal(ids, pred["instance"])
        assert len(vecs(logged["Points3D:positions"], 3)) == len(pred["semantic"])
    assert json.loads((out / "segment.json").read_text())["recording"] == str(rrd)


def test_segment_and_evaluate_follow_the_progress_policy(trained, tmp_path, capsys):
    """Off a terminal: per-scene lines and a final progress line on stderr; --quiet: nothing at all, the
    result files still written (and the same)."""
    capsys.readouterr()
    assert segment(trained, tmp_path / "loud") == 0
    cap = capsys.readouterr()
    lines = cap.err.splitlines()
    assert [ln.split(":")[0] for ln in lines[:4]] == ["id0", "id1", "id2", "id3"]
    assert lines[-1].startswith("segment: 4/4 scene (100 %), done in") and "\r" not in cap.err
    assert cap.out.startswith("segmented 4 scene(s)")
    assert segment(trained, tmp_path / "quiet", "--quiet") == 0
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err == ""
    for name in ("id0.npz", "id3.npz"):
        assert (tmp_path / "quiet" / name).read_bytes() == (tmp_path / "loud" / name).read_bytes()
    args = ["evaluate", "--pred", str(tmp_path / "loud"), "--gt", str(trained["scenes"])]
    assert tabletop([*args, "--out", str(tmp_path / "r1")]) == 0
    cap = capsys.readouterr()
    assert "evaluate: 4/4 scene (100 %), done in" in cap.err and "mIoU" in cap.out
    assert tabletop([*args, "--out", str(tmp_path / "r2"), "--quiet"]) == 0
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err == ""
    assert (tmp_path / "r2" / "evaluation.json").read_bytes() == (tmp_path / "r1" / "evaluation.json").read_bytes()


@pytest.fixture(scope="module")
def trained_objects(trained):
    """A smoke-size class-agnostic model (the `objects` label map) on the same scenes, 3 epochs."""
    cfg = load_train_config(SMOKE, [f"data.train=[{trained['scenes']}]", f"data.val=[{trained['scenes']}]",
                                    "data.label_map=training/configs/objects_map.yaml", "train.threads=1",
                                    "train.epochs=3"])
    train(cfg, trained["tmp"] / "run_objects")
    return trained["tmp"] / "run_objects" / "checkpoints" / "last.pt"


def test_a_checkpoints_inference_record_sets_clustering_and_combination(trained, trained_objects, tmp_path, capsys):
    """`provenance.inference` (written by slim_checkpoint): its clustering settings replace the scaled
    defaults, its `combine` wraps the model with the geometric baseline unless `--combine` says otherwise,
    the command line's --method still wins, and an unknown key is one line naming the file and the key."""
    from training.inference.consensus import ConsensusSegmenter, with_combine
    from training.inference.segment import Segmenter
    from training.models_zoo import slim_checkpoint

    plain = Segmenter.from_checkpoint(trained_objects, device="cpu")
    rec = slim_checkpoint(trained_objects, tmp_path / "rec.pt",
                          {"inference": {"clustering": {"boundary_scale": 3.5}, "combine": "geometric"}})
    seg = Segmenter.from_checkpoint(rec, device="cpu")
    assert seg.instances.clustering.boundary_scale == 3.5 != plain.instances.clustering.boundary_scale
    assert seg.instances.clustering.radius_max == plain.instances.clustering.radius_max  # the rest stays scaled
    assert isinstance(with_combine(seg), ConsensusSegmenter) and with_combine(plain) is plain
    runs = {}
    for name, extra in (("model", []), ("none", ["--combine", "none"]), ("dual", ["--method", "dual"])):
        out = tmp_path / name
        argv = ["segment", "--model", str(rec), str(trained["scenes"]), "--out", str(out), "--device", "cpu", *extra]
        assert tabletop(argv) == 0
        runs[name] = json.loads((out / "segment.json").read_text())
    assert runs["model"]["combine"] == "geometric" and runs["none"]["combine"] == "none"
    assert runs["model"]["clustering"]["boundary_scale"] == 3.5 and runs["model"]["method"] == "boundary"
    assert runs["dual"]["method"] == "dual" and runs["dual"]["clustering"]["boundary_scale"] == 3.5
    named = slim_checkpoint(trained["ckpt"], tmp_path / "named.pt", {"inference": {"combine": "geometric"}})
    capsys.readouterr()
    assert tabletop(["segment", "--model", str(named), str(trained["scenes"]), "--out", str(tmp_path / "n")]) == 2
    assert "class-agnostic models" in capsys.readouterr().err  # a 52-class model is not relabelled "object"
    assert not (tmp_path / "n").exists()
    bad = slim_checkpoint(trained["ckpt"], tmp_path / "bad.pt", {"inference": {"clusters": {}}})
    capsys.readouterr()
    assert tabletop(["segment", "--model", str(bad), str(trained["scenes"]), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert str(bad) in err and "clusters" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "b").exists()
