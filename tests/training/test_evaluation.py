"""Semantic and instance metrics against hand-computed cases, the prediction format, `tabletop evaluate`."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from toolkit.cli.main import main as tabletop
from toolkit.errors import FormatError
from toolkit.io import write_npz_atomic
from training.evaluation import (
    InstanceEvalConfig,
    SemanticAccumulator,
    average_precision,
    confusion_matrix,
    csr_from_instance_labels,
    evaluate_instances,
    match_scene,
    read_prediction,
    released_miou,
    scores_52,
    scores_with_background,
    write_prediction,
)
from training.evaluation.instance import AP_OVERLAPS

CUP, BOOK, PEN = 57, 62, 82  # tabletop raw ids (mug, book, pencil)
TABLE = 7


# -------------------------------------------------------------------------------- helpers


def layout(*blocks: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(semantic, instance) from blocks of (count, raw class, instance id) laid out one after another."""
    sem = np.concatenate([np.full(n, c) for n, c, _ in blocks]).astype(np.int64)
    inst = np.concatenate([np.full(n, i) for n, _, i in blocks]).astype(np.int64)
    return sem, inst


def span(start: int, stop: int) -> np.ndarray:
    return np.arange(start, stop, dtype=np.int64)


def evaluate(sem, inst, masks, classes, scores, cfg=None, scenes=1):
    """AP report of one scene (repeated `scenes` times) with predictions given as index arrays."""
    cfg = InstanceEvalConfig() if cfg is None else cfg
    idx = np.concatenate(masks) if masks else np.zeros(0, np.int64)
    off = np.concatenate([[0], np.cumsum([len(m) for m in masks])]).astype(np.int64)
    m = match_scene(sem, inst, idx, off, np.asarray(classes, np.int64), np.asarray(scores, float), cfg)
    return evaluate_instances([m] * scenes, cfg)


# 300 table points, a cup (200 points, id 1), a book (150, id 2), a second cup (120, id 3)
SEM, INST = layout((300, TABLE, 0), (200, CUP, 1), (150, BOOK, 2), (120, CUP, 3))
CUP1, BOOK2, CUP3 = span(300, 500), span(500, 650), span(650, 770)


# -------------------------------------------------------------------------------- AP


def test_perfect_prediction_has_ap_one_whatever_the_scores():
    r = evaluate(SEM, INST, [CUP1, BOOK2, CUP3], [CUP, BOOK, CUP], [0.1, 0.5, 0.9])
    assert (r.ap, r.ap50, r.ap25) == (1.0, 1.0, 1.0)
    assert r.per_class[CUP]["num_gt"] == 2 and r.per_class[BOOK]["num_gt"] == 1
    assert math.isnan(r.per_class[PEN]["ap"])  # no ground truth: NaN, left out of the mean


def test_empty_prediction_has_ap_zero():
    r = evaluate(SEM, INST, [], [], [])
    assert (r.ap, r.ap50, r.ap25) == (0.0, 0.0, 0.0)
    assert r.per_class[CUP]["ap"] == 0.0 and r.per_class[BOOK]["ap50"] == 0.0


def test_one_false_positive_golden_values():
    # a "cup" prediction lying on the book: a false positive of class cup (the book is not void)
    low = evaluate(SEM, INST, [CUP1, CUP3, BOOK2], [CUP, CUP, CUP], [0.9, 0.8, 0.5])
    assert low.per_class[CUP]["ap"] == 1.0  # ranked below both true positives: precision stays 1
    assert low.per_class[BOOK]["ap"] == 0.0  # the book itself was never predicted as a book
    # one gt, the false positive ranked first: ScanNet's curve gives (1 * 0 + 0.5 * 0.5 ...) = 0.25
    sem, inst = layout((300, TABLE, 0), (200, CUP, 1), (150, BOOK, 2))
    high = evaluate(sem, inst, [span(300, 500), span(500, 650)], [CUP, CUP], [0.9, 0.95])
    assert high.per_class[CUP]["ap"] == pytest.approx(0.25)


def test_false_positive_on_background_is_void_unless_strict():
    sem, inst = layout((300, TABLE, 0), (200, CUP, 1))
    masks, classes, scores = [span(300, 500), span(0, 150)], [CUP, CUP], [0.9, 0.95]
    assert evaluate(sem, inst, masks, classes, scores).ap == 1.0  # ScanNet: table points are void
    strict = InstanceEvalConfig(background_void=False)
    assert evaluate(sem, inst, masks, classes, scores, strict).ap == pytest.approx(0.25)


def test_duplicate_prediction_is_a_false_positive():
    # duplicates of one object: the better-scored one is the true positive in either order
    for scores in ([0.9, 0.8], [0.8, 0.9]):
        r = evaluate(SEM, INST, [CUP1, CUP1], [CUP, CUP], scores)
        assert r.per_class[CUP]["ap"] == pytest.approx(0.5)  # cup 3 missed: precision 1 up to recall 0.5
    # two cups, a duplicate of cup 1 scored between them: y = [TP .9, FP .8, TP .7] -> AP 19/24
    r = evaluate(SEM, INST, [CUP1, CUP1, CUP3], [CUP, CUP, CUP], [0.9, 0.8, 0.7])
    assert r.per_class[CUP]["ap"] == pytest.approx(19 / 24)
    assert r.per_class[CUP]["ap50"] == pytest.approx(19 / 24)


def test_average_precision_golden_values():
    assert average_precision(np.array([1.0, 0.0, 1.0]), np.array([0.7, 0.8, 0.9]), 0) == pytest.approx(
        19 / 24
    )
    assert average_precision(np.array([1.0, 0.0]), np.array([0.9, 0.95]), 0) == pytest.approx(0.25)
    assert average_precision(np.array([1.0]), np.array([0.5]), 1) == pytest.approx(0.5)  # one of two found
    assert average_precision(np.array([]), np.array([]), 2) == 0.0
    # ties are one threshold: the order of tied entries does not matter
    a = average_precision(np.array([1.0, 0.0, 1.0]), np.array([0.5, 0.5, 0.9]), 0)
    b = average_precision(np.array([0.0, 1.0, 1.0]), np.array([0.5, 0.5, 0.9]), 0)
    assert a == b


def test_small_ground_truth_is_ignored_not_a_false_positive():
    sem, inst = layout((300, TABLE, 0), (200, CUP, 1), (60, CUP, 2))  # instance 2 has 60 < 100 points
    small = span(500, 560)
    r = evaluate(sem, inst, [span(300, 500), small], [CUP, CUP], [0.5, 0.9])
    assert r.ap == 1.0 and r.per_class[CUP]["num_gt"] == 1 and r.per_class[CUP]["num_ignored_gt"] == 1
    # with a 50-point limit it is ground truth and must be found
    r50 = evaluate(sem, inst, [span(300, 500)], [CUP], [0.5], InstanceEvalConfig(min_region_size=50))
    assert r50.per_class[CUP]["num_gt"] == 2 and r50.per_class[CUP]["ap"] == pytest.approx(0.5)


def test_ignored_region_and_tiny_predictions_do_not_count():
    sem, inst = layout((300, TABLE, 0), (200, CUP, 1), (150, CUP, -1))  # 150 points marked ignore (-1)
    masks = [span(300, 500), span(500, 650), span(0, 99)]  # on the ignore region; a 99-point mask
    r = evaluate(
        sem, inst, masks, [CUP, CUP, CUP], [0.5, 0.9, 0.99], InstanceEvalConfig(background_void=False)
    )
    assert r.ap == 1.0  # the ignore region is void; a mask under 100 points is skipped (ScanNet)


def test_iou_must_exceed_the_threshold_strictly():
    sem, inst = layout((300, TABLE, 0), (200, CUP, 1))
    r = evaluate(sem, inst, [span(300, 460)], [CUP], [0.5])  # IoU exactly 160/200 = 0.8
    # matched at 0.50 .. 0.75 (6 of 9 thresholds), not at 0.80 (not > 0.8), 0.85, 0.90
    assert r.ap == pytest.approx(6 / 9) and r.ap50 == 1.0 and r.ap25 == 1.0
    half = evaluate(sem, inst, [span(300, 400)], [CUP], [0.5])  # IoU exactly 0.5
    assert half.ap50 == 0.0 and half.ap25 == 1.0
    assert AP_OVERLAPS == (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9)


def test_wrong_class_is_a_miss():
    r = evaluate(SEM, INST, [CUP1, BOOK2, CUP3], [BOOK, BOOK, CUP], [0.9, 0.8, 0.7])
    assert r.per_class[CUP]["ap"] == pytest.approx(0.5)  # cup 1 labelled book: recall 1/2 at precision 1
    # as a book, the cup-1 mask overlaps no book and lies on (non-void) cup points: a false positive
    # ranked above the true book, y = [FP .9, TP .8] -> 0.25
    assert r.per_class[BOOK]["ap"] == pytest.approx(0.25)


def test_ap_is_deterministic_and_independent_of_scene_order():
    rng = np.random.default_rng(0)
    scenes = []
    for _ in range(4):
        sem, inst = layout((200, TABLE, 0), (150, CUP, 1), (130, BOOK, 2), (170, CUP, 3), (110, PEN, 4))
        masks, classes, scores = [], [], []
        for _ in range(6):  # random contiguous masks of random classes
            a = int(rng.integers(0, len(sem) - 150))
            masks.append(span(a, a + int(rng.integers(100, 200))))
            classes.append(int(rng.choice([CUP, BOOK, PEN])))
            scores.append(float(rng.random()))
        idx = np.concatenate(masks)
        off = np.concatenate([[0], np.cumsum([len(m) for m in masks])])
        scenes.append(match_scene(sem, inst, idx, off, np.array(classes), np.array(scores)))
    a = evaluate_instances(scenes).to_dict()
    b = evaluate_instances(scenes[::-1]).to_dict()
    c = evaluate_instances(scenes).to_dict()
    assert a == b == c
    assert 0.0 <= a["ap"] <= a["ap50"] <= a["ap25"] <= 1.0


def test_csr_from_instance_labels():
    idx, off = csr_from_instance_labels(np.array([0, 2, 1, 2, 0, 1]), 3)
    assert off.tolist() == [0, 2, 4, 4]
    assert idx[off[0] : off[1]].tolist() == [2, 5] and idx[off[1] : off[2]].tolist() == [1, 3]


# -------------------------------------------------------------------------------- semantic

GT_RAW = np.array([41, 41, 41, 42, 42, 7, 7, 0])
PRED_RAW = np.array([41, 41, 42, 42, 7, 7, 41, 5])


def test_semantic_hand_computed_case():
    conf = confusion_matrix(GT_RAW, PRED_RAW)
    assert conf.sum() == 7  # the unannotated point is excluded
    assert conf[0, 0] == 2 and conf[0, 1] == 1 and conf[1, 1] == 1 and conf[1, 52] == 1
    assert conf[52, 52] == 1 and conf[52, 0] == 1
    s53 = scores_with_background(conf)
    assert (
        s53.iou[0] == pytest.approx(0.5)
        and s53.iou[1] == pytest.approx(1 / 3)
        and s53.iou[52] == pytest.approx(1 / 3)
    )
    assert s53.miou == pytest.approx((0.5 + 1 / 3 + 1 / 3) / 3)
    assert s53.macc == pytest.approx((2 / 3 + 0.5 + 0.5) / 3)
    assert s53.oa == pytest.approx(4 / 7)
    s52 = scores_52(conf)  # background ground truth ignored; the cup predicted as background is a miss
    assert s52.iou[0] == pytest.approx(2 / 3) and s52.iou[1] == pytest.approx(1 / 3)
    assert (
        s52.miou == pytest.approx(0.5)
        and s52.macc == pytest.approx(7 / 12)
        and s52.oa == pytest.approx(3 / 5)
    )
    assert math.isnan(s52.iou[5])  # a class with neither ground truth nor prediction is undefined
    # TO-Scene's released code: every one of the 52 (53 with the dead umbrella) classes in the mean, absent ones 0
    released = released_miou(conf)
    assert released["52"] == pytest.approx((2 / 3 + 1 / 3) / 52)
    assert released["53"] == pytest.approx((2 / 3 + 1 / 3) / 53)


def test_semantic_perfect_and_ignored_points():
    acc = SemanticAccumulator()
    acc.add(GT_RAW, np.where(GT_RAW == 0, 0, GT_RAW))
    for s in (acc.scores_52(), acc.scores_with_background()):
        assert (s.miou, s.macc, s.oa) == (1.0, 1.0, 1.0)
    # predictions at unannotated (0) and ignore (-1) ground truth do not matter
    gt = np.array([41, 0, -1, 42])
    a = confusion_matrix(gt, np.array([41, 41, 41, 42]))
    b = confusion_matrix(gt, np.array([41, 93, 7, 42]))
    assert np.array_equal(a, b) and a.sum() == 2


def test_confusion_matrix_matches_a_direct_count():
    rng = np.random.default_rng(3)
    ids = np.array([0, 2, 7, 40, 41, 45, 57, 93, 92])
    gt, pred = rng.choice(ids, 5000), rng.choice(np.r_[ids, 91, 200], 5000)
    conf = confusion_matrix(gt, pred)
    from toolkit.taxonomy import is_tabletop_id, tabletop_class

    def idx(r):
        return tabletop_class(int(r)).train_index if is_tabletop_id(int(r)) else 52

    direct = np.zeros((53, 53), np.int64)
    for g, p in zip(gt, pred, strict=True):
        if g != 0:
            direct[idx(g), idx(p)] += 1
    assert np.array_equal(conf, direct)


# -------------------------------------------------------------------------------- files + CLI


def write_gt(folder, name, sem, inst, seed=0):
    rng = np.random.default_rng(seed)
    n = len(sem)
    write_npz_atomic(
        folder / f"{name}.npz",
        {
            "xyz": rng.uniform(-0.5, 0.5, (n, 3)).astype(np.float32),
            "color": np.zeros((n, 3), np.uint8),
            "semantic_label": sem.astype(np.int32),
            "instance_label": inst.astype(np.int32),
            "bbox": np.zeros((0, 7), np.float32),
        },
    )


def test_prediction_round_trip_and_bad_files(tmp_path):
    inst = np.where(INST == 3, 2, np.where(INST == 1, 1, 0))
    path = write_prediction(tmp_path / "id0.npz", SEM, inst, [0.9, 0.4], [CUP, CUP])
    p = read_prediction(path, num_points=len(SEM))
    assert np.array_equal(p.semantic, SEM) and np.array_equal(p.instance, inst)
    assert p.scores.tolist() == pytest.approx([0.9, 0.4]) and p.classes.tolist() == [CUP, CUP]
    bad = {
        "missing semantic": {"instance": inst},
        "wrong length": {"semantic": SEM[:-1]},
        "partial instance keys": {"semantic": SEM, "instance": inst},
        "instance out of range": {
            "semantic": SEM,
            "instance": inst + 5,
            "scores": np.ones(2),
            "classes": np.ones(2),
        },
        "nan score": {
            "semantic": SEM,
            "instance": inst,
            "scores": np.array([np.nan, 1.0]),
            "classes": np.ones(2),
        },
    }
    for what, arrays in bad.items():
        f = tmp_path / f"{what.replace(' ', '_')}.npz"
        write_npz_atomic(f, arrays)
        with pytest.raises(FormatError, match=str(f.name)):
            read_prediction(f, num_points=len(SEM))


def test_evaluate_cli_end_to_end(tmp_path, capsys):
    gt, pred = tmp_path / "TO-crowd" / "val", tmp_path / "pred"
    gt.mkdir(parents=True)
    pred.mkdir()
    write_gt(gt, "id0", SEM, INST)
    sem2, inst2 = layout((100, TABLE, 0), (180, BOOK, 1), (0, 0, 0))
    write_gt(gt, "id1", sem2, inst2, seed=1)
    # scene 0 perfect, scene 1: the book found at IoU 0.9 plus a cup false positive on the table
    write_prediction(pred / "id0.npz", SEM, np.where(INST == 3, 3, INST), [0.9, 0.8, 0.7], [CUP, BOOK, CUP])
    inst_p = np.zeros(len(sem2), np.int64)
    inst_p[100:262] = 1
    inst_p[0:100] = 2
    sem_p = sem2.copy()
    write_prediction(pred / "id1.npz", sem_p, inst_p, [0.6, 0.99], [BOOK, CUP])
    out = tmp_path / "report"
    assert (
        tabletop(["evaluate", "--pred", str(pred), "--gt", str(tmp_path / "TO-crowd"), "--out", str(out)])
        == 0
    )
    text = capsys.readouterr().out
    assert "AP50 100.0" in text and "52 classes" in text
    doc = json.loads((out / "evaluation.json").read_text())
    assert doc["instance"]["ap50"] == 1.0 and doc["semantic"]["52_plus_background"]["miou"] == 1.0
    # the scene-1 book at IoU 162/180 = 0.9: matched up to 0.85; at 0.90 it is a false negative plus a
    # false positive (0.6) below the scene-0 book (0.8) -> AP 0.5 there; AP(book) = (8 + 0.5) / 9
    assert doc["instance"]["per_class"][str(BOOK)]["ap"] == pytest.approx(8.5 / 9)
    assert [s["name"] for s in doc["scenes"]] == ["id0", "id1"]
    rows = (out / "confusion_53.csv").read_text().splitlines()
    assert len(rows) == 54 and rows[0].startswith("gt\\pred,bag,")
    assert (out / "summary.txt").read_text() == text.split("report written")[0]
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    assert (
        tabletop(["evaluate", "--pred", str(pred), "--gt", str(tmp_path / "TO-crowd"), "--out", str(out)])
        == 0
    )
    assert {p.name: p.read_bytes() for p in out.iterdir()} == first  # byte-deterministic (PNG too)
    assert doc["confusion_png"] in (
        "matplotlib",
        "pillow (no labels: row/column order as in confusion_53.csv)",
    ) or doc["confusion_png"].startswith("skipped")
    # strict background: the cup on the table becomes a false positive above the scene-0 cups
    assert (
        tabletop(["evaluate", "--pred", str(pred), "--gt", str(gt), "--out", str(out), "--strict-background"])
        == 0
    )
    strict = json.loads((out / "evaluation.json").read_text())
    assert strict["instance"]["per_class"][str(CUP)]["ap"] < 1.0


def test_evaluate_cli_reports_missing_predictions(tmp_path, capsys):
    gt, pred = tmp_path / "gt", tmp_path / "pred"
    gt.mkdir()
    pred.mkdir()
    write_gt(gt, "id0", SEM, INST)
    write_gt(gt, "id1", SEM, INST)
    write_prediction(pred / "id0.npz", SEM)
    assert tabletop(["evaluate", "--pred", str(pred), "--gt", str(gt)]) == 2
    assert "id1.npz" in capsys.readouterr().err
    assert tabletop(["evaluate", "--pred", str(pred), "--gt", str(gt), "--allow-missing"]) == 0
    out = capsys.readouterr().out
    assert "AP50" not in out and "52 classes" in out  # semantic-only predictions: no AP section
    write_npz_atomic(pred / "id1.npz", {"semantic": SEM[:10]})
    assert tabletop(["evaluate", "--pred", str(pred), "--gt", str(gt)]) == 2
    assert "'semantic' must be" in capsys.readouterr().err


# -------------------------------------------------------------------------------- reference


def scannet_reference(scenes, classes, min_size=100, thresholds=AP_OVERLAPS):
    """A direct, loop-by-loop rendering of ScanNet's evaluate_semantic_instance.py data flow (gt2pred /
    pred2gt dictionaries, greedy `visited` marks, the void / small-instance ignore rule, the half-step
    recall integration), written independently of training.evaluation.instance. Returns {class: mean AP}."""
    valid = set(classes)
    gt2pred, pred2gt = [], []
    for scene_no, (sem, inst, masks, pcls, pscore) in enumerate(scenes):
        gts = {c: [] for c in classes}
        for gid in sorted(set(inst[inst > 0].tolist())):
            vals, cnt = np.unique(sem[inst == gid], return_counts=True)
            label = int(vals[np.argmax(cnt)])
            if label in valid:
                gts[label].append({"id": gid, "count": int((inst == gid).sum()), "matched_pred": []})
        void = (inst < 0) | ~np.isin(sem, list(valid))
        preds = {c: [] for c in classes}
        for uid, (mask, c, conf) in enumerate(zip(masks, pcls, pscore, strict=True)):
            if c not in valid or mask.sum() < min_size:
                continue
            p = {
                "uid": (scene_no, uid),
                "count": int(mask.sum()),
                "conf": float(conf),
                "void": int((mask & void).sum()),
                "matched_gt": [],
            }
            for g in gts[c]:
                inter = int((mask & (inst == g["id"])).sum())
                if inter > 0:
                    g["matched_pred"].append({**p, "inter": inter})
                    p["matched_gt"].append({**g, "inter": inter})
            preds[c].append(p)
        gt2pred.append(gts)
        pred2gt.append(preds)
    out = {}
    for c in classes:
        aps = []
        for th in thresholds:
            y_true, y_score, hard_fn, has_gt, has_pred = [], [], 0, False, False
            visited = set()
            for gts, preds in zip(gt2pred, pred2gt, strict=True):
                big = [g for g in gts[c] if g["count"] >= min_size]
                has_gt |= bool(big)
                has_pred |= bool(preds[c])
                scene_true, scene_score, matched = [1.0] * len(big), [-np.inf] * len(big), [False] * len(big)
                for gi, g in enumerate(big):
                    found = False
                    for p in g["matched_pred"]:
                        if p["uid"] in visited:
                            continue
                        if p["inter"] / (g["count"] + p["count"] - p["inter"]) > th:
                            if matched[gi]:
                                lo, hi = sorted([scene_score[gi], p["conf"]])
                                scene_score[gi] = hi
                                scene_true.append(0.0)
                                scene_score.append(lo)
                                matched.append(True)
                            else:
                                found, matched[gi], scene_score[gi] = True, True, p["conf"]
                                visited.add(p["uid"])
                    hard_fn += 0 if found else 1
                scene_true = [t for t, m in zip(scene_true, matched, strict=True) if m]
                scene_score = [s for s, m in zip(scene_score, matched, strict=True) if m]
                for p in preds[c]:
                    if any(g["inter"] / (g["count"] + p["count"] - g["inter"]) > th for g in p["matched_gt"]):
                        continue
                    ignored = p["void"] + sum(g["inter"] for g in p["matched_gt"] if g["count"] < min_size)
                    if ignored / p["count"] <= th:
                        scene_true.append(0.0)
                        scene_score.append(p["conf"])
                y_true += scene_true
                y_score += scene_score
            if not has_gt:
                aps.append(np.nan)
                continue
            if not has_pred:
                aps.append(0.0)
                continue
            order = np.argsort(y_score)
            ys, yt = np.asarray(y_score)[order], np.asarray(y_true)[order]
            cum = np.append(np.cumsum(yt), 0)
            _, first = np.unique(ys, return_index=True)
            total = cum[-2] if len(yt) else 0
            prec, rec = np.zeros(len(first) + 1), np.zeros(len(first) + 1)
            for r, i in enumerate(first):
                tp = total - cum[i - 1]
                fp = len(ys) - i - tp
                prec[r], rec[r] = tp / (tp + fp), tp / (tp + cum[i - 1] + hard_fn)
            prec[-1], rec[-1] = 1.0, 0.0
            widths = np.convolve(np.r_[rec[0], rec, 0.0], [-0.5, 0, 0.5], "valid")
            aps.append(float(np.dot(prec, widths)))
        out[c] = float(np.mean(aps))
    return out


@pytest.mark.parametrize("seed", range(8))
def test_ap_agrees_with_a_scannet_style_reference(seed):
    rng = np.random.default_rng(seed)
    classes = (CUP, BOOK, PEN)
    scenes, matches = [], []
    for _ in range(3):
        blocks = [(int(rng.integers(100, 300)), TABLE, 0)]
        for i in range(1, int(rng.integers(2, 7))):
            blocks.append((int(rng.integers(40, 260)), int(rng.choice(classes)), i))  # some under 100 points
        blocks.append((int(rng.integers(0, 60)), CUP, -1))  # an ignore region
        sem, inst = layout(*blocks)
        n = len(sem)
        starts = np.r_[0, np.cumsum([b[0] for b in blocks])]
        masks, pcls, score = [], [], []
        for _ in range(int(rng.integers(0, 12))):  # overlapping masks, duplicates, table hits, misses
            m = np.zeros(n, bool)
            if rng.random() < 0.6:  # an instance with its ends moved by up to 40 points, mostly its class
                i = int(rng.integers(1, len(blocks) - 1))
                a = max(0, int(starts[i] + rng.integers(-40, 41)))
                m[a : max(a + 1, int(starts[i + 1] + rng.integers(-40, 41)))] = True
                pcls.append(blocks[i][1] if rng.random() < 0.8 else int(rng.choice(classes)))
            else:
                a = int(rng.integers(0, n - 50))
                m[a : a + int(rng.integers(50, 300))] = True
                pcls.append(int(rng.choice(classes)))
            masks.append(m)
            score.append(float(rng.choice([0.2, 0.5, 0.7, rng.random()])))  # ties included
        scenes.append((sem, inst, masks, pcls, score))
        idx = np.concatenate([np.flatnonzero(m) for m in masks]) if masks else np.zeros(0, np.int64)
        off = np.r_[0, np.cumsum([m.sum() for m in masks])]
        matches.append(
            match_scene(
                sem,
                inst,
                idx,
                off,
                np.array(pcls, np.int64),
                np.array(score),
                InstanceEvalConfig(classes=classes),
            )
        )
    ours = evaluate_instances(matches, InstanceEvalConfig(classes=classes))
    ref = scannet_reference(scenes, classes)
    for c in classes:
        a, b = ours.per_class[c]["ap"], ref[c]
        assert (np.isnan(a) and np.isnan(b)) or a == pytest.approx(b, abs=1e-12), (c, a, b)
