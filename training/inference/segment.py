"""Full-stack inference of one scene: voxelise -> network -> instances -> full-resolution predictions.

    sample (coord (N, 3) m, color (N, 3) 0-255)
      -> GridSample(voxel_size of the checkpoint, first point per voxel, with `inverse`)
      -> model(batch) -> seg_logits (V, C), offset (V, 3), feat (V, D)        [training.models]
      -> segment_from_outputs: clustering + ScoreNet (or mean confidence) + NMS  [training.instances]
      -> every original point takes its voxel's prediction (pred_full = pred_voxel[inverse])
      -> raw TO-Scene ids through the checkpoint's label map

The result is what `training.evaluation.predictions` writes and `tabletop evaluate` reads.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from loaders.label_maps import LoaderLabelMap, get_label_map
from loaders.torch.collate import collate_points
from loaders.torch.dataset import to_tensors
from loaders.torch.transforms import GridSample
from toolkit.config import config_from_dict, config_to_dict
from toolkit.errors import ConfigError, ContractError
from training.devices import resolve_device as _resolve_device
from training.instances.clustering import ClusterConfig
from training.instances.pipeline import (
    InstanceConfig,
    instance_config_for,
    object_classes_of,
    segment_from_outputs,
)
from training.instances.scorenet import ScoreNet


@dataclass(frozen=True, eq=False)
class SceneOutput:
    """Full-resolution predictions of one scene (raw TO-Scene ids).

    Attributes:
        semantic: (N,) int64 raw id per point.
        instance: (N,) int64 instance per point, 0 = none, 1..K.
        scores: (K,) float32 per instance.
        classes: (K,) int64 raw class id per instance.
        num_voxels: points the network saw.
    """

    semantic: np.ndarray
    instance: np.ndarray
    scores: np.ndarray
    classes: np.ndarray
    num_voxels: int


def resolve_device(spec: str) -> torch.device:
    return _resolve_device(spec, "--device")


@dataclass(frozen=True, eq=False)
class Segmenter:
    """A trained network plus the instance stage, ready to segment scenes.

    Attributes:
        model: network whose forward(batch) returns seg_logits, offset and feat.
        label_map: the map the network was trained with (training index -> raw id).
        voxel_size: grid-sampling size in metres (the training data's).
        device: where the network runs.
        scorenet: optional proposal scorer (its feat_dim must equal the network's feature width).
        instances: clustering / NMS settings.
        inference: the checkpoint's inference settings (`training.checkpoint.INFERENCE_KEYS`), {} for none;
            `instances` already holds its clustering ones.
    """

    model: nn.Module
    label_map: LoaderLabelMap
    voxel_size: float
    device: torch.device
    scorenet: ScoreNet | None = None
    instances: InstanceConfig = field(default_factory=InstanceConfig)
    inference: dict = field(default_factory=dict)

    @classmethod
    def from_checkpoint(
        cls,
        path: str | os.PathLike[str],
        device: str = "auto",
        scorenet: str | os.PathLike[str] | None = None,
        instances: InstanceConfig | None = None,
    ) -> Segmenter:
        """Load a training checkpoint (training.checkpoint.load_model) and optionally a ScoreNet file.

        `instances` defaults to the instance settings scaled to the model's voxel size (`instance_config_for`),
        then the clustering settings the checkpoint records for inference (its `provenance.inference`).
        """
        from training.checkpoint import load_model_and_inference
        from training.instances.scorenet import load_scorenet

        dev = resolve_device(device)
        model, cfg, inference = load_model_and_inference(Path(path), device=dev)
        from training.models_zoo import label_map_spec

        lm = get_label_map(label_map_spec(cfg.data.label_map))
        if lm.num_classes != cfg.model.num_classes:
            raise ConfigError(
                f"{path}: the model has {cfg.model.num_classes} classes but its label map "
                f"{cfg.data.label_map!r} has {lm.num_classes}"
            )
        net = None if scorenet is None else load_scorenet(scorenet, device=dev)
        voxel = float(cfg.data.voxel_size)
        if instances is None:
            instances = instance_config_for(voxel)
            if inference.get("clustering"):
                instances = replace(instances, clustering=config_from_dict(
                    ClusterConfig, {**config_to_dict(instances.clustering), **inference["clustering"]},
                    f"{path}: provenance.inference.clustering."))
        return cls(model, lm, voxel, dev, net, instances, inference)

    @torch.no_grad()
    def forward_voxels(self, coord: np.ndarray, color: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """The network on one scene's voxels: ((V, 3) float64 voxel coordinates, (N,) int64 voxel of each
        point, the model's outputs (seg_logits (V, C), offset (V, 3), feat (V, D)))."""
        coord = np.asarray(coord, np.float32)
        color = np.asarray(color, np.float32)
        if coord.ndim != 2 or coord.shape[1] != 3 or color.shape != coord.shape or len(coord) == 0:
            raise ContractError(
                f"segment: coord and color must be (N, 3) with N > 0, got {coord.shape}, {color.shape}"
            )
        voxels = GridSample(self.voxel_size, return_inverse=True, random_point=False)(
            {"coord": coord, "color": color}, None
        )
        inverse = voxels.pop("inverse")
        batch = collate_points([to_tensors({"coord": voxels["coord"], "color": voxels["color"]})])
        dtype = next(self.model.parameters()).dtype
        batch = {
            k: v.to(self.device, dtype=dtype if v.is_floating_point() else None) for k, v in batch.items()
        }
        out = self.model(batch)
        if self.scorenet is not None and out["feat"].shape[1] != self.scorenet.feat_dim:
            raise ConfigError(
                f"the ScoreNet expects {self.scorenet.feat_dim}-wide features, the model gives "
                f"{out['feat'].shape[1]}"
            )
        return voxels["coord"].astype(np.float64), np.asarray(inverse, np.int64), out

    @torch.no_grad()
    def predict(self, coord: np.ndarray, color: np.ndarray) -> SceneOutput:
        """Predictions for every point of one scene.

        Args:
            coord: (N, 3) float metres.
            color: (N, 3) RGB 0-255 (any numeric dtype).
        """
        vcoord, inverse, out = self.forward_voxels(coord, color)
        semantic_vox = out["seg_logits"].argmax(dim=1).cpu().numpy()
        result = segment_from_outputs(
            vcoord,
            out,
            object_classes_of(self.label_map),
            scorenet=self.scorenet,
            cfg=self.instances,
        )
        raw_semantic = self.label_map.decode(semantic_vox)
        return SceneOutput(
            semantic=raw_semantic[inverse],
            instance=result.instance[inverse],
            scores=result.scores.copy(),
            classes=self.label_map.decode(result.classes),
            num_voxels=len(semantic_vox),
        )
