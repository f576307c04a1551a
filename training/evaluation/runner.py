"""Evaluate a folder of prediction files against ground-truth scenes.

Ground truth (`--gt`): every layout `tabletop segment` reads (`training.scene_files`): a TO-Scene
`.npz` file, a Pointcept scene folder, or a folder searched recursively for both (a TO-Scene variant
folder such as `TO-crowd`, a split folder such as `TO-crowd/val`, a `convert --to pointcept` output),
skipping `meta_data/` and `sidecar/` folders and the prediction folder itself. Scenes are read with
`loaders.torch.dataset.load_sample`, the reader `segment` and `train` use (raw ids per point).

Pairing: the prediction of ground truth `<gt>/<rel>/<name>.npz` (or Pointcept folder
`<gt>/<rel>/<name>/`) is `<pred>/<rel>/<name>.npz` or, if that does not exist, `<pred>/<name>.npz`
(allowed only when scene names are unique). Scenes are evaluated in sorted relative-path order.

Unpaired files are named, never silently dropped:
    * ground truth without a prediction is an error (FormatError listing them), unless
      `allow_missing`: then they are left out, listed in `EvaluationResult.missing_predictions`, the
      report and a warning;
    * a prediction without ground truth (a `*.npz` under `<pred>` that no scene claimed, e.g. a scene
      of another split) is not an error -- predicting more scenes than are scored is normal -- but it
      is listed in `EvaluationResult.unmatched_predictions`, the report and a warning.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolkit.errors import FormatError
from training.evaluation.instance import (
    InstanceEvalConfig,
    InstanceReport,
    SceneMatches,
    evaluate_instances,
    match_scene,
)
from training.evaluation.predictions import read_prediction
from training.evaluation.semantic import SemanticAccumulator, SemanticScores
from training.scene_files import find_scene_paths, scene_name

_DEFAULT_CFG = InstanceEvalConfig()


def gt_scene_files(gt: str | os.PathLike[str], exclude: tuple[str | os.PathLike[str], ...] = ()) -> list[Path]:
    """Ground-truth scenes under `gt` (.npz files and Pointcept folders; see the module docstring), sorted."""
    gt = Path(gt)
    if not gt.exists():
        raise FormatError(f"ground truth {gt} does not exist (a .npz scene, a Pointcept scene folder or a "
                          "folder of them)")
    return find_scene_paths(gt, exclude=exclude)


def _names(items: list[str]) -> str:
    more = f" and {len(items) - 5} more" if len(items) > 5 else ""
    return f"{', '.join(items[:5])}{more}"


@dataclass(frozen=True)
class Pairing:
    """pairs: (ground truth, prediction file); missing: relative paths of ground truth without a
    prediction; unmatched: relative paths (under the prediction folder) of predictions without ground truth."""

    pairs: tuple[tuple[Path, Path], ...]
    missing: tuple[str, ...]
    unmatched: tuple[str, ...]


def pair_scenes(gt: Path, gt_files: list[Path], pred: Path, allow_missing: bool) -> Pairing:
    """Pair ground truth and predictions (see the module docstring); FormatError on missing predictions
    unless allowed, and when nothing pairs."""
    if not pred.is_dir():
        raise FormatError(f"prediction folder {pred} does not exist or is not a folder")
    base = gt if gt.is_dir() and not (len(gt_files) == 1 and gt_files[0] == gt) else gt.parent
    names = [scene_name(p) for p in gt_files]
    unique = len(set(names)) == len(names)
    pairs, missing = [], []
    for g, name in zip(gt_files, names, strict=True):
        rel = g.relative_to(base)
        rel_npz = rel if g.is_file() else rel.with_name(rel.name + ".npz")
        cand = [pred / rel_npz] + ([pred / f"{name}.npz"] if unique else [])
        hit = next((c for c in cand if c.is_file()), None)
        if hit is None:
            missing.append(str(rel))
        else:
            pairs.append((g, hit))
    if missing and not allow_missing:
        raise FormatError(
            f"{len(missing)} ground-truth scene(s) have no prediction in {pred}: {_names(missing)} "
            "(pass --allow-missing to evaluate only the predicted scenes)"
        )
    if not pairs:
        raise FormatError(f"no prediction in {pred} matches a ground-truth scene under {gt}")
    used = {p.resolve() for _, p in pairs}
    gt_root = gt.resolve()
    unmatched = sorted(
        str(q.relative_to(pred))
        for q in pred.rglob("*.npz")
        if q.is_file() and q.resolve() not in used and gt_root not in (q.resolve(), *q.resolve().parents)
    )
    return Pairing(tuple(pairs), tuple(missing), tuple(unmatched))


def pair_predictions(gt: Path, gt_files: list[Path], pred: Path, allow_missing: bool) -> list[tuple[Path, Path]]:
    """(gt, prediction file) pairs of `pair_scenes`."""
    return list(pair_scenes(gt, gt_files, pred, allow_missing).pairs)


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
    missing_predictions: ground truth left out for want of a prediction (only with allow_missing).
    unmatched_predictions: prediction files (relative to the prediction folder) without ground truth.
    overlapping_instances: scenes whose predicted instances were given as (possibly overlapping) masks.
    """

    semantic_52: SemanticScores
    semantic_bg: SemanticScores
    released: dict[str, float]
    confusion: np.ndarray
    instance: InstanceReport | None
    scenes: tuple[SceneSummary, ...]
    config: InstanceEvalConfig = field(default_factory=InstanceEvalConfig)
    missing_predictions: tuple[str, ...] = ()
    unmatched_predictions: tuple[str, ...] = ()
    overlapping_instances: int = 0


def evaluate_folder(
    pred: str | os.PathLike[str],
    gt: str | os.PathLike[str],
    cfg: InstanceEvalConfig = _DEFAULT_CFG,
    allow_missing: bool = False,
    progress: Callable[[str, int], None] | None = None,
    warn: Callable[[str], None] | None = lambda text: print(text, file=sys.stderr),
) -> EvaluationResult:
    """Semantic and instance metrics of the predictions in `pred` against the scenes in `gt`.

    `progress(name, number of scenes)` is called after each scene; `warn(text)` (default: a line on stderr, None: silent)
    names the unpaired files (see the module docstring), which the result lists as well.
    """
    from loaders.torch.dataset import load_sample  # torch: imported when evaluating, not for `--help`

    gt, pred = Path(gt), Path(pred)
    pairing = pair_scenes(gt, gt_scene_files(gt, exclude=(pred,)), pred, allow_missing)
    if warn is not None and pairing.missing:
        warn(f"warning: {len(pairing.missing)} ground-truth scene(s) without a prediction left out (--allow-missing): "
             f"{_names(list(pairing.missing))}")
    if warn is not None and pairing.unmatched:
        warn(f"warning: {len(pairing.unmatched)} prediction file(s) in {pred} have no ground truth under {gt} "
             f"and are not scored: {_names(list(pairing.unmatched))}")
    acc = SemanticAccumulator()
    matches: list[SceneMatches] = []
    scenes: list[SceneSummary] = []
    with_instances: list[bool] = []
    overlapping = 0
    for gt_file, pred_file in pairing.pairs:
        sample = load_sample(gt_file, mmap=False)
        if "segment_raw" not in sample:
            raise FormatError(f"{gt_file}: a scene without labels (test split) cannot be evaluated")
        semantic, instance = sample["segment_raw"], sample["instance"]
        n_points = len(semantic)
        p = read_prediction(pred_file, num_points=n_points)
        conf = acc.add(semantic, p.semantic)
        rows = conf[:52]
        total = rows.sum()
        oa = float(np.trace(rows[:, :52]) / total) if total else None
        with_instances.append(p.has_instances)
        n_pred = 0
        if p.has_instances:
            idx, off = p.masks()
            overlapping += int(p.overlapping)
            m = match_scene(semantic, instance, idx, off, p.classes, p.scores, cfg, name=str(pred_file))
            matches.append(m)
            n_pred = len(p.scores)
        n_gt = int(len(np.unique(instance[instance > 0])))
        scenes.append(SceneSummary(scene_name(gt_file), n_points, n_gt, n_pred, oa))
        if progress is not None:
            progress(scene_name(gt_file), len(pairing.pairs))
    if any(with_instances) and not all(with_instances):
        without = [s.name for s, w in zip(scenes, with_instances, strict=True) if not w]
        raise FormatError(
            f"some prediction files hold instances and some do not (without: {_names(without)})"
        )
    report = evaluate_instances(matches, cfg) if all(with_instances) else None
    return EvaluationResult(
        acc.scores_52(), acc.scores_with_background(), acc.released_miou(), acc.confusion.copy(), report,
        tuple(scenes), cfg, pairing.missing, pairing.unmatched, overlapping
    )
