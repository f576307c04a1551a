"""Segmentation models: Point Transformer v1 + MNFS with semantic and offset heads.

`build_model(cfg)` -> nn.Module whose forward(batch) returns `seg_logits` (N, C), `offset` (N, 3)
metres and `feat` (N, D); see training/models/point_transformer.py for the full interface.
"""

from training.models.registry import build_model, model_names, register_model

__all__ = ["build_model", "model_names", "register_model"]
