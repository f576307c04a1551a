"""Collation of point samples with offsets (Pointcept style)."""

from __future__ import annotations

import torch

from loaders.torch.transforms import POINT_KEYS


def collate_points(batch: list[dict]) -> dict:
    """Concatenate per-point tensors; `offset` (B,) int64 = cumulative point counts.

    `inverse` maps into the batched point array (shifted by each sample's offset) and
    `inverse_offset` holds the cumulative full-resolution counts; `origin_segment` is concatenated.
    Scalar tensors are stacked, anything else (names) is gathered into lists.
    """
    if not batch:
        raise ValueError("cannot collate an empty batch")
    counts = torch.tensor([len(b["coord"]) for b in batch], dtype=torch.int64)
    offset = torch.cumsum(counts, 0)
    out: dict = {"offset": offset}
    keys = batch[0].keys()
    for k in keys:
        vals = [b[k] for b in batch]
        if k in POINT_KEYS or k == "origin_segment":
            out[k] = torch.cat(vals, 0)
        elif k == "inverse":
            starts = offset - counts
            out[k] = torch.cat([v + s for v, s in zip(vals, starts, strict=True)], 0)
            out["inverse_offset"] = torch.cumsum(torch.tensor([len(v) for v in vals], dtype=torch.int64), 0)
        elif isinstance(vals[0], torch.Tensor) and vals[0].dim() == 0:
            out[k] = torch.stack(vals)
        else:
            out[k] = vals
    return out
