"""`tabletop evaluate` against every ground-truth layout `segment` reads, unpaired files named, and the
version-2 prediction format with overlapping instance masks (AP checked against an independent count)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_evaluation import BOOK, CUP, INST, SEM, TABLE, layout, scannet_reference, span

from loaders.pointcept import write_scene_folder
from toolkit.cli.main import main as tabletop
from toolkit.errors import FormatError
from toolkit.io import write_npz_atomic
from training.evaluation import InstanceEvalConfig, read_prediction, write_prediction
from training.evaluation.runner import evaluate_folder, gt_scene_files
from training.inference.cli import scene_inputs


def put(path, arrays):
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_npz_atomic(path, arrays)


def gt_arrays(sem, inst, seed=0):
    rng = np.random.default_rng(seed)
    n = len(sem)
    return {
        "xyz": rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32),
        "color": rng.integers(0, 256, (n, 3)).astype(np.uint8),
        "semantic_label": sem.astype(np.int32),
        "instance_label": inst.astype(np.int32),
        "bbox": np.zeros((0, 7), np.float32),
    }


SEM2, INST2 = layout((100, TABLE, 0), (180, BOOK, 1), (0, 0, 0))


def predictions(pred):
    """Scene id0 perfect; id1: the book at IoU 0.9 plus a cup false positive on the table."""
    pred.mkdir(parents=True, exist_ok=True)
    write_prediction(pred / "id0.npz", SEM, np.where(INST == 3, 3, INST), [0.9, 0.8, 0.7], [CUP, BOOK, CUP])
    inst_p = np.zeros(len(SEM2), np.int64)
    inst_p[100:262] = 1
    inst_p[0:100] = 2
    write_prediction(pred / "id1.npz", SEM2, inst_p, [0.6, 0.99], [BOOK, CUP])


def run(capsys, *args):
    code = tabletop(["evaluate", *map(str, args)])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_pointcept_and_mixed_ground_truth_score_as_the_npz_files(tmp_path, capsys):
    npz, pc, mixed, pred = tmp_path / "npz", tmp_path / "pointcept", tmp_path / "mixed", tmp_path / "pred"
    predictions(pred)
    for name, (sem, inst, seed) in {"id0": (SEM, INST, 0), "id1": (SEM2, INST2, 1)}.items():
        arrays = gt_arrays(sem, inst, seed)
        npz.mkdir(exist_ok=True)
        put(npz / f"{name}.npz", arrays)
        write_scene_folder(pc / "val" / name, arrays, name=name)
    # a mixed tree: one scene as a .npz two levels down, the other as a Pointcept folder; plus
    # metadata files that are not scenes
    put(mixed / "TO-crowd" / "val" / "id0.npz", gt_arrays(SEM, INST, 0))
    write_scene_folder(mixed / "other" / "id1", gt_arrays(SEM2, INST2, 1), name="id1")
    put(mixed / "TO-crowd" / "meta_data" / "stats.npz", {"x": np.zeros(3)})
    docs = {}
    for key, gt in {"npz": npz, "pointcept": pc, "mixed": mixed}.items():
        code, out, err = run(capsys, "--pred", pred, "--gt", gt, "--out", tmp_path / f"r_{key}")
        assert code == 0, err
        assert "warning" not in err
        doc = json.loads((tmp_path / f"r_{key}" / "evaluation.json").read_text())
        docs[key] = doc
    assert docs["npz"]["instance"]["per_class"][str(BOOK)]["ap"] == pytest.approx(8.5 / 9)  # as test_evaluation
    for key in ("pointcept", "mixed"):
        assert docs[key]["semantic"] == docs["npz"]["semantic"]
        assert docs[key]["instance"] == docs["npz"]["instance"]
        assert sorted(s["name"] for s in docs[key]["scenes"]) == ["id0", "id1"]
    # one Pointcept scene folder on its own
    code, out, err = run(capsys, "--pred", pred, "--gt", pc / "val" / "id1")
    assert code == 0 and "scenes: 1," in out and "id0.npz" in err  # id0's prediction has no ground truth here


def test_segment_and_evaluate_find_the_same_scenes(tmp_path):
    root = tmp_path / "data"
    put(root / "a" / "id0.npz", gt_arrays(SEM, INST))
    write_scene_folder(root / "b" / "id1", gt_arrays(SEM2, INST2), name="id1")
    put(root / "b" / "id1" / "not_a_scene.npz", {"x": np.zeros(2)})  # inside a scene folder
    put(root / "sidecar" / "id2.npz", {"x": np.zeros(2)})
    found = gt_scene_files(root)
    assert [p for _, p in scene_inputs([str(root)])] == found == [root / "a" / "id0.npz", root / "b" / "id1"]


def test_unpaired_files_are_named(tmp_path, capsys):
    gt, pred = tmp_path / "gt", tmp_path / "pred"
    put(gt / "id0.npz", gt_arrays(SEM, INST))
    put(gt / "id1.npz", gt_arrays(SEM2, INST2, 1))
    predictions(pred)
    (pred / "train").mkdir()
    write_prediction(pred / "train" / "id7.npz", SEM)  # a scene of another split: no ground truth here
    code, out, err = run(capsys, "--pred", pred, "--gt", gt, "--out", tmp_path / "r")
    assert code == 0
    assert "1 prediction file(s)" in err and "train/id7.npz" in err
    assert "predictions without ground truth, not scored: 1: train/id7.npz" in out
    doc = json.loads((tmp_path / "r" / "evaluation.json").read_text())
    assert doc["unpaired"] == {"missing_predictions": [], "unmatched_predictions": ["train/id7.npz"]}
    assert [s["name"] for s in doc["scenes"]] == ["id0", "id1"]
    # ground truth without a prediction: an error naming it, or with --allow-missing a warning + report field
    (pred / "id1.npz").unlink()
    code, out, err = run(capsys, "--pred", pred, "--gt", gt)
    assert code == 2 and "id1.npz" in err and "--allow-missing" in err
    code, out, err = run(capsys, "--pred", pred, "--gt", gt, "--allow-missing", "--out", tmp_path / "r")
    assert code == 0 and "without a prediction left out" in err and "id1.npz" in err
    doc = json.loads((tmp_path / "r" / "evaluation.json").read_text())
    assert doc["unpaired"]["missing_predictions"] == ["id1.npz"] and [s["name"] for s in doc["scenes"]] == ["id0"]
    # a prediction folder inside the ground-truth folder is not taken for ground truth
    inner = gt / "pred"
    predictions(inner)
    code, out, err = run(capsys, "--pred", inner, "--gt", gt)
    assert code == 0 and "scenes: 2," in out and "warning" not in err


# -------------------------------------------------------------------------------- overlapping masks

# two cups side by side: A = points 0..199, B = 200..349; table 350..649
OSEM, OINST = layout((200, CUP, 1), (150, CUP, 2), (300, TABLE, 0))
PRED_A = span(0, 260)  # cup A and the first 60 points of cup B: IoU 200/260 = 0.769 with A
PRED_B = span(200, 350)  # all of cup B: IoU 1 -- its first 60 points are also in PRED_A
OSCORES = [0.9, 0.8]


def hand_ap():
    """At t = 0.50..0.75 both masks match (AP 1); at 0.80..0.90 mask A (0.9) is a false positive
    above the true positive B (0.8) and cup A is missed: precision/recall (0.5, 0.5) and (0, 0) plus
    (1, 0): ScanNet's half-step area 0.5 * 0.25 + 0 * 0.25 = 0.125. Mean: (6 + 3 * 0.125) / 9."""
    return (6 * 1.0 + 3 * 0.125) / 9


def test_overlapping_masks_are_scored_as_given(tmp_path):
    gt, pred = tmp_path / "gt", tmp_path / "pred"
    put(gt / "id0.npz", gt_arrays(OSEM, OINST))
    pred.mkdir()
    path = write_prediction(pred / "id0.npz", OSEM, masks=[PRED_A, PRED_B], scores=OSCORES, classes=[CUP, CUP])
    p = read_prediction(path, num_points=len(OSEM))
    assert p.version == 2 and p.overlapping and p.instance is None
    idx, off = p.masks()
    assert [idx[off[k]:off[k + 1]].tolist() for k in range(2)] == [PRED_A.tolist(), PRED_B.tolist()]
    res = evaluate_folder(pred, gt, warn=None)
    assert res.overlapping_instances == 1
    ap = res.instance.per_class[CUP]["ap"]
    # the independent loop-by-loop ScanNet rendering over boolean masks
    masks = [np.isin(np.arange(len(OSEM)), m) for m in (PRED_A, PRED_B)]
    ref = scannet_reference([(OSEM, OINST, masks, [CUP, CUP], OSCORES)], (CUP,))[CUP]
    assert ap == pytest.approx(ref, abs=1e-12) == pytest.approx(hand_ap(), abs=1e-12)
    assert res.instance.per_class[CUP]["ap50"] == 1.0
    # the same masks squeezed into one label per point (what a version-1 file can say; the shared
    # points go to A) lose B's first 60 points: IoU 0.6, a different answer
    flat = np.zeros(len(OSEM), np.int64)
    flat[PRED_B] = 2
    flat[PRED_A] = 1
    write_prediction(pred / "id0.npz", OSEM, flat, OSCORES, [CUP, CUP])
    squeezed = evaluate_folder(pred, gt, warn=None).instance.per_class[CUP]["ap"]
    ref_flat = scannet_reference([(OSEM, OINST, [flat == 1, flat == 2], [CUP, CUP], OSCORES)], (CUP,))[CUP]
    assert squeezed == pytest.approx(ref_flat, abs=1e-12) and squeezed < ap - 0.1


def test_version_1_files_still_read_and_bad_masks_are_named(tmp_path):
    inst = np.where(INST == 3, 2, np.where(INST == 1, 1, 0))
    v1 = tmp_path / "id0.npz"  # as the previous writer wrote it: no version key
    put(v1, {"semantic": SEM.astype(np.int32), "instance": inst.astype(np.int32),
                          "scores": np.array([0.9, 0.4], np.float32), "classes": np.array([CUP, CUP], np.int32)})
    p = read_prediction(v1, num_points=len(SEM))
    assert p.version == 1 and not p.overlapping and np.array_equal(p.instance, inst)
    idx, off = p.masks()
    assert np.array_equal(np.sort(idx[off[0]:off[1]]), np.flatnonzero(inst == 1))
    v2 = read_prediction(write_prediction(tmp_path / "id0b.npz", SEM, inst, [0.9, 0.4], [CUP, CUP]), len(SEM))
    assert v2.version == 2 and np.array_equal(v2.instance, p.instance) and np.allclose(v2.scores, p.scores)
    n = len(SEM)
    ok = {"version": np.int32(2), "semantic": SEM, "scores": np.ones(2), "classes": np.full(2, CUP)}
    bad = {
        "newer version": ({**ok, "version": np.int32(3)}, "newer than this reader"),
        "masks in a v1 file": ({k: v for k, v in ok.items() if k != "version"} | {
            "instance_indices": np.arange(4), "instance_offsets": np.array([0, 2, 4])}, "need 'version' 2"),
        "both forms": ({**ok, "instance": inst, "instance_indices": np.arange(4),
                        "instance_offsets": np.array([0, 2, 4])}, "one form"),
        "offsets length": ({**ok, "instance_indices": np.arange(4), "instance_offsets": np.array([0, 4])},
                           "'instance_offsets' must be \\(3,\\)"),
        "offsets decrease": ({**ok, "instance_indices": np.arange(4), "instance_offsets": np.array([0, 3, 2])},
                             "never decrease"),
        "index out of range": ({**ok, "instance_indices": np.array([0, n]), "instance_offsets": np.array([0, 1, 2])},
                               f"0..{n - 1}"),
        "repeated point": ({**ok, "instance_indices": np.array([5, 1, 1]), "instance_offsets": np.array([0, 1, 3])},
                           "instance 2 lists a point more than once"),
        "masks without scores": ({"version": np.int32(2), "semantic": SEM, "instance_indices": np.arange(4),
                                  "instance_offsets": np.array([0, 2, 4])}, "need all of"),
    }
    for what, (arrays, message) in bad.items():
        f = tmp_path / f"{what.replace(' ', '_')}.npz"
        put(f, arrays)
        with pytest.raises(FormatError, match=message) as info:
            read_prediction(f, num_points=n)
        assert f.name in str(info.value), what
    with pytest.raises(ValueError, match="not both"):
        write_prediction(tmp_path / "x.npz", SEM, inst, [1.0], [CUP], masks=[np.arange(3)])


def test_overlapping_masks_agree_with_the_reference_on_random_cases():
    """Random overlapping masks through the file format: every class's AP equals the reference's."""
    from training.evaluation import evaluate_instances, match_scene

    rng = np.random.default_rng(3)
    sem, inst = layout((150, TABLE, 0), (180, CUP, 1), (160, CUP, 2), (140, BOOK, 3), (120, BOOK, 4))
    n = len(sem)
    masks, cls, sc = [], [], []
    for _ in range(14):
        a = int(rng.integers(0, n - 150))
        m = np.zeros(n, bool)
        m[a:a + int(rng.integers(100, 260))] = True
        masks.append(m)
        cls.append(int(rng.choice([CUP, BOOK])))
        sc.append(float(rng.random()))
    cfg = InstanceEvalConfig(classes=(CUP, BOOK))
    idx = np.concatenate([np.flatnonzero(m) for m in masks])
    off = np.r_[0, np.cumsum([m.sum() for m in masks])]
    assert len(np.unique(idx)) < len(idx)  # the masks do overlap
    ours = evaluate_instances([match_scene(sem, inst, idx, off, np.array(cls), np.array(sc), cfg)], cfg)
    ref = scannet_reference([(sem, inst, masks, cls, sc)], (CUP, BOOK))
    for c in (CUP, BOOK):
        assert ours.per_class[c]["ap"] == pytest.approx(ref[c], abs=1e-12)


@pytest.mark.parametrize("label_map", ["toscene52", "toscene53", "raw"])
def test_evaluate_reads_a_convert_to_pointcept_dataset_as_its_source(tmp_path, capsys, label_map):
    """`tabletop convert --to pointcept` of a TO-Scene layout, under every label map, scores exactly as the
    TO-Scene files it came from (the labels are read back as raw ids)."""
    from conftest import scene_arrays

    root = tmp_path / "root"
    pred = tmp_path / "pred"
    pred.mkdir()
    rng = np.random.default_rng(0)
    for s in range(2):
        arrays = scene_arrays(s, points=1200)
        put(root / "TO-crowd" / "val" / f"id{s}.npz", arrays)
        sem = arrays["semantic_label"].astype(np.int64)
        inst = arrays["instance_label"].astype(np.int64)
        wrong = rng.random(len(sem)) < 0.1  # some points predicted as the table
        write_prediction(pred / f"id{s}.npz", np.where(wrong, TABLE, sem), inst, [0.9, 0.7, 0.5],
                         [int(np.bincount(sem[inst == k]).argmax()) for k in (1, 2, 3)])
    dst = tmp_path / f"pc_{label_map}"
    assert tabletop(["convert", str(root), str(dst), "--to", "pointcept", "--label-map", label_map, "--quiet"]) == 0
    assert sorted(p.parent.name for p in dst.rglob("coord.npy")) == ["id0", "id1"]
    capsys.readouterr()
    docs = []
    for gt in (root, dst):
        code, out, err = run(capsys, "--pred", pred, "--gt", gt, "--out", tmp_path / f"r_{gt.name}")
        assert code == 0, err
        docs.append(json.loads((tmp_path / f"r_{gt.name}" / "evaluation.json").read_text()))
    assert docs[0]["semantic"]["52"]["miou"] is not None and docs[0]["instance"]["ap50"] is not None
    for key in ("semantic", "instance", "scenes", "unpaired"):
        assert docs[1][key] == docs[0][key], key
