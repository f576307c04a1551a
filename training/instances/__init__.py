"""Instances from per-point predictions: clustering, ScoreNet, NMS and the pipeline joining them."""

from training.instances.clustering import ClusterConfig, cluster_boundary, cluster_points, cluster_radius
from training.instances.nms import assign_points, mask_iou_matrix, mask_nms
from training.instances.pipeline import (
    InstanceConfig,
    object_classes_of,
    segment_from_outputs,
    segment_instances,
)
from training.instances.proposals import InstanceResult, Proposals
from training.instances.scorenet import (
    ScoreNet,
    ScoreNetConfig,
    best_gt_iou,
    scorenet_loss,
    soft_iou_target,
)
from training.instances.targets import instance_centres, offset_targets

__all__ = [
    "ClusterConfig",
    "InstanceConfig",
    "InstanceResult",
    "Proposals",
    "ScoreNet",
    "ScoreNetConfig",
    "assign_points",
    "best_gt_iou",
    "cluster_boundary",
    "cluster_points",
    "cluster_radius",
    "instance_centres",
    "mask_iou_matrix",
    "mask_nms",
    "object_classes_of",
    "offset_targets",
    "scorenet_loss",
    "segment_from_outputs",
    "segment_instances",
    "soft_iou_target",
]
