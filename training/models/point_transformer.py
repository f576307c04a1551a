"""Point Transformer (v1) segmentation network with MNFS, semantic head and offset head.

Interface (stable; the instance / inference code relies on it)::

    model = build_model(cfg.model)            # training.models.build_model
    out = model(batch)                        # batch from loaders.torch.collate_points
    out["seg_logits"]  (N, num_classes) float   semantic logits of every input point
    out["offset"]      (N, 3) float             metres, shift from the point to its instance centroid
    out["feat"]        (N, D) float             the decoder feature the heads see, D = model.widths[0]

`batch` needs `coord` (N, 3) float32 metres, `color` (N, 3) float32 0-1 and `offset` (B,) int64
cumulative point counts, all on the model's device. Input features are [xyz, rgb] (6 channels).

Architecture (S = len(model.widths) stages, PTv1 layout):
    stage 0: Linear-norm-ReLU 6 -> widths[0], enc_depths[0] attention blocks (k = neighbours[0])
    stage s > 0: grid-pool transition-down at grid_sizes[s-1] (metres), enc_depths[s] blocks;
                 after the first transition-down, MNFS (training/models/mnfs.py) is fused in
    decoder: global-context entry at the deepest stage, dec_depths[S-1] blocks; then for s = S-2..0
             transition-up (3-NN inverse-distance interpolation + skip linear) and dec_depths[s] blocks
    heads on the stage-0 decoder feature.
The kNN of every level is computed once per forward and shared by its encoder and decoder blocks.
Sample boundaries of the batch are respected everywhere (no neighbour, voxel or mean crosses them).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from toolkit.errors import ContractError
from training.config import ModelConfig
from training.models.heads import OffsetHead, SemanticHead
from training.models.layers import (
    GlobalContext,
    GridTransitionDown,
    LinearNormReLU,
    PointTransformerBlock,
    TransitionUp,
)
from training.models.mnfs import MNFS, MNFSFusion
from training.ops import grid_pool, interpolation_weights, knn


@dataclass
class _Level:
    p: torch.Tensor
    o: torch.Tensor
    idx: torch.Tensor


class PointTransformerSeg(nn.Module):
    """See the module docstring."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        if cfg.num_classes < 1:
            raise ContractError("PointTransformerSeg needs model.num_classes >= 1 (set from the label map)")
        self.cfg = cfg
        w, norm, sp = cfg.widths, cfg.norm, cfg.share_planes
        self.num_stages = len(w)
        # relative positions enter the attention in units of each level's point spacing
        scales = [cfg.grid_sizes[0] / 2 if cfg.grid_sizes else 0.004] + list(cfg.grid_sizes)
        self.stem = LinearNormReLU(cfg.in_channels, w[0], norm)
        self.down = nn.ModuleList(
            [GridTransitionDown(w[s - 1], w[s], cfg.grid_sizes[s - 1], norm) for s in range(1, self.num_stages)]
        )
        self.enc = nn.ModuleList(
            [nn.ModuleList([PointTransformerBlock(w[s], sp, norm, scales[s]) for _ in range(cfg.enc_depths[s])])
             for s in range(self.num_stages)]
        )
        self.mnfs = (MNFS(w[0], cfg.mnfs_channels, cfg.mnfs_radii, cfg.mnfs_neighbours, cfg.mnfs_points_per_radius,
                          norm, cfg.knn_backend) if cfg.mnfs else None)
        self.mnfs_fuse = MNFSFusion(w[1], cfg.mnfs_channels, norm) if cfg.mnfs else None
        self.context = GlobalContext(w[-1], norm)
        self.up = nn.ModuleList([TransitionUp(w[s + 1], w[s], norm) for s in range(self.num_stages - 1)])
        self.dec = nn.ModuleList(
            [nn.ModuleList([PointTransformerBlock(w[s], sp, norm, scales[s]) for _ in range(cfg.dec_depths[s])])
             for s in range(self.num_stages)]
        )
        self.seg_head = SemanticHead(w[0], cfg.num_classes, norm)
        self.offset_head = OffsetHead(w[0], norm)

    @property
    def feat_dim(self) -> int:
        return self.cfg.widths[0]

    def _knn(self, p: torch.Tensor, o: torch.Tensor, k: int) -> torch.Tensor:
        return knn(p, o, p, o, k, backend=self.cfg.knn_backend)[0]

    def forward(self, batch: dict) -> dict[str, torch.Tensor]:
        p = batch["coord"].to(self.stem[0].weight.dtype)  # float32 normally; float64 if the model is
        o = batch["offset"].to(device=p.device, dtype=torch.int64)
        color = batch["color"].to(p.dtype)
        if p.dim() != 2 or p.shape[1] != 3 or color.shape != p.shape:
            raise ContractError(f"batch coord/color must both be (N, 3), got {tuple(p.shape)} / {tuple(color.shape)}")
        k = self.cfg.neighbours
        levels = [_Level(p, o, self._knn(p, o, k[0]))]
        x = self.stem(torch.cat([p, color], dim=1))
        for blk in self.enc[0]:
            x = blk(x, p, levels[0].idx)
        skips = [x]
        for s in range(1, self.num_stages):
            prev = levels[-1]
            pool = grid_pool(prev.p, prev.o, self.cfg.grid_sizes[s - 1])
            x = self.down[s - 1](x, prev.p, pool)
            if s == 1 and self.mnfs is not None:
                m, _ = self.mnfs(prev.p, prev.o, skips[0], pool.coord, pool.offset, pool.counts)
                x = self.mnfs_fuse(x, m)
            lvl = _Level(pool.coord, pool.offset, self._knn(pool.coord, pool.offset, k[s]))
            levels.append(lvl)
            for blk in self.enc[s]:
                x = blk(x, lvl.p, lvl.idx)
            skips.append(x)
        last = levels[-1]
        x = self.context(x, last.o)
        for blk in self.dec[-1]:
            x = blk(x, last.p, last.idx)
        for s in range(self.num_stages - 2, -1, -1):
            fine, coarse = levels[s], levels[s + 1]
            idx, weight = interpolation_weights(coarse.p, coarse.o, fine.p, fine.o, 3, backend=self.cfg.knn_backend)
            x = self.up[s](x, skips[s], idx, weight)
            for blk in self.dec[s]:
                x = blk(x, fine.p, fine.idx)
        return {"seg_logits": self.seg_head(x), "offset": self.offset_head(x), "feat": x}
