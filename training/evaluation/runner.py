"""Evaluate a folder of prediction files against a folder of TO-Scene ground-truth files.

Ground truth: every `*.npz` below the given folder (a TO-Scene variant folder such as `TO-crowd`, a
split folder such as `TO-crowd/val`, or one file), except files inside `meta_data/` or `sidecar/`
folders. The prediction for ground truth `<gt>/<rel>/<name>.npz` is `<pred>/<rel>/<name>.npz` or,
if that does not exist, `<pred>/<name>.npz` (allowed only when scene names are unique).
Scenes are evaluated in sorted relative-path order.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from loaders.toscene import read_scene
from toolkit.errors import FormatError
from training.evaluation.instance import (
    InstanceEvalConfig,
    InstanceReport,
    SceneMatches,
    csr_from_instance_labels,
    evaluate_instances,
    match_scene,
)
from training.evaluation.predictions import read_prediction
from training.evaluation.semantic import SemanticAccumulator, SemanticScores

_SKIP_DIRS = {"meta_data", "sidecar"}
_DEFAULT_CFG = InstanceEvalConfig()


def gt_scene_files(gt: str | os.PathLike[str]) -> list[Path]:
    """Ground-truth scene files under `gt` (see the module docstring), sorted."""
    gt = Path(gt)
    if gt.is_file():
        return [gt]
    if not gt.is_dir():
        raise FormatError(f"ground truth {gt} is neither a folder nor a .npz file")
    files = sorted(
        p
        for p in gt.rglob("*.npz")
        if not (_SKIP_DIRS & {q.lower() for q in p.relative_to(gt).parts[:-1]}) and p.is_file()
    )
    if not files:
        raise FormatError(f"ground truth folder {gt} holds no .npz scene files")
    return files


def pair_predictions(
    gt: Path, gt_files: list[Path], pred: Path, allow_missing: bool
) -> list[tuple[Path, Path]]:
    """(gt file, prediction file) pairs; FormatError listing missing predictions unless allowed."""
    if not pred.is_dir():
        raise FormatError(f"prediction folder {pred} does not exist or is not a folder")
    base = gt if gt.is_dir() else gt.parent
    stems = [p.stem for p in gt_files]
    unique = len(set(stems)) == len(stems)
    pairs, missing = [], []
    for g in gt_files:
        rel = g.relative_to(base)
        cand = [pred / rel] + ([pred / g.name] if unique else [])
        hit = next((c for c in cand if c.is_file()), None)
        if hit is None:
            missing.append(str(rel))
        else:
            pairs.append((g, hit))
    if missing and not allow_missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise FormatError(
            f"{len(missing)} ground-truth scene(s) have no prediction in {pred}: "
            f"{', '.join(missing[:5])}{more} "
            "(pass --allow-missing to evaluate only the predicted scenes)"
        )
    if not pairs:
        raise FormatError(f"no prediction in {pred} matches a ground-truth scene under {gt}")
    return pairs


@dataclass(frozen=True)
class SceneSummary:
    name: str
    num_points: int
    num_gt_instances: int
    num_pred_instances: int
    oa_52: float | None


@dataclass(frozen=True, eq=False)
class EvaluationResult:
    """Attributes:
    semantic_52: the 52-class metrics; semantic_bg: 52 classes + background (see semantic.py).
    released: mIoU "52" / "53" as TO-Scene's released code computes them (dead class 91 counts 0).
    confusion: (53, 53) int64 summed confusion matrix.
    instance: AP report, or None when the predictions hold no instances.
    scenes: per-scene summaries in evaluation order.
    config: the instance-evaluation settings used.
    """

    semantic_52: SemanticScores
    semantic_bg: SemanticScores
    released: dict[str, float]
    confusion: np.ndarray
    instance: InstanceReport | None
    scenes: tuple[SceneSummary, ...]
    config: InstanceEvalConfig = field(default_factory=InstanceEvalConfig)


def evaluate_folder(
    pred: str | os.PathLike[str],
    gt: str | os.PathLike[str],
    cfg: InstanceEvalConfig = _DEFAULT_CFG,
    allow_missing: bool = False,
    progress: Callable[[str], None] | None = None,
) -> EvaluationResult:
    """Semantic and instance metrics of the predictions in `pred` against the scenes in `gt`."""
    gt, pred = Path(gt), Path(pred)
    pairs = pair_predictions(gt, gt_scene_files(gt), pred, allow_missing)
    acc = SemanticAccumulator()
    matches: list[SceneMatches] = []
    scenes: list[SceneSummary] = []
    with_instances: list[bool] = []
    for gt_file, pred_file in pairs:
        if progress is not None:
            progress(gt_file.name)
        scene = read_scene(gt_file, bbox_check="off")
        if not scene.has_labels:
            raise FormatError(f"{gt_file}: a test-split file without labels cannot be evaluated")
        p = read_prediction(pred_file, num_points=scene.num_points)
        conf = acc.add(scene.semantic, p.semantic)
        rows = conf[:52]
        total = rows.sum()
        oa = float(np.trace(rows[:, :52]) / total) if total else None
        with_instances.append(p.has_instances)
        n_pred = 0
        if p.has_instances:
            idx, off = csr_from_instance_labels(p.instance, len(p.scores))
            m = match_scene(
                scene.semantic, scene.instance, idx, off, p.classes, p.scores, cfg, name=str(pred_file)
            )
            matches.append(m)
            n_pred = len(p.scores)
        n_gt = int(len(np.unique(scene.instance[scene.instance > 0])))
        scenes.append(SceneSummary(gt_file.stem, scene.num_points, n_gt, n_pred, oa))
    if any(with_instances) and not all(with_instances):
        without = [s.name for s, w in zip(scenes, with_instances, strict=True) if not w]
        raise FormatError(
            f"some prediction files hold instances and some do not (without: {', '.join(without[:5])})"
        )
    report = evaluate_instances(matches, cfg) if all(with_instances) else None
    return EvaluationResult(
        acc.scores_52(), acc.scores_with_background(), acc.released_miou(), acc.confusion.copy(), report,
        tuple(scenes), cfg
    )
