"""Evaluation: semantic confusion/mIoU/mAcc/OA (52 and 53 classes), ScanNet instance AP, reports."""

from training.evaluation.instance import (
    AP_OVERLAPS,
    InstanceEvalConfig,
    InstanceReport,
    average_precision,
    csr_from_instance_labels,
    evaluate_instances,
    match_scene,
)
from training.evaluation.predictions import ScenePrediction, read_prediction, write_prediction
from training.evaluation.semantic import (
    SemanticAccumulator,
    SemanticScores,
    confusion_matrix,
    released_miou,
    scores_52,
    scores_with_background,
)

__all__ = [
    "AP_OVERLAPS",
    "InstanceEvalConfig",
    "InstanceReport",
    "ScenePrediction",
    "SemanticAccumulator",
    "SemanticScores",
    "average_precision",
    "confusion_matrix",
    "csr_from_instance_labels",
    "evaluate_instances",
    "match_scene",
    "read_prediction",
    "scores_52",
    "released_miou",
    "scores_with_background",
    "write_prediction",
]
