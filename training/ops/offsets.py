"""Helpers for Pointcept-style batches: points of B samples concatenated, `offset` (B,) cumulative counts.

Sample b owns rows `offset[b-1]:offset[b]` (with offset[-1] = 0). Every neighbour operation in
`training.ops` works sample by sample, so no point ever sees a point of another sample.
"""

from __future__ import annotations

import torch

from toolkit.errors import ContractError


def check_offset(offset: torch.Tensor, n: int, what: str = "offset") -> None:
    """ContractError unless `offset` is a 1-D non-decreasing int tensor ending at `n`."""
    if offset.dim() != 1 or offset.numel() == 0 or offset.dtype not in (torch.int64, torch.int32):
        raise ContractError(f"{what} must be a non-empty 1-D integer tensor of cumulative counts, got "
                            f"shape {tuple(offset.shape)} dtype {offset.dtype}")
    if int(offset[-1]) != n:
        raise ContractError(f"{what}[-1] = {int(offset[-1])} but there are {n} points")
    if int(offset[0]) < 0 or (offset.numel() > 1 and bool((offset[1:] < offset[:-1]).any())):
        raise ContractError(f"{what} must be non-decreasing and >= 0, got {offset.tolist()}")


def counts_of(offset: torch.Tensor) -> torch.Tensor:
    """(B,) int64 number of points of each sample."""
    offset = offset.to(torch.int64)
    return torch.diff(offset, prepend=offset.new_zeros(1))


def starts_of(offset: torch.Tensor) -> torch.Tensor:
    """(B,) int64 first row of each sample."""
    offset = offset.to(torch.int64)
    return offset - counts_of(offset)


def batch_index(offset: torch.Tensor) -> torch.Tensor:
    """(N,) int64 sample index of every point (on the device of `offset`)."""
    counts = counts_of(offset)
    return torch.repeat_interleave(torch.arange(len(counts), device=offset.device), counts)


def bounds(offset: torch.Tensor) -> list[tuple[int, int]]:
    """[(start, end)] rows of every sample, as Python ints (one device sync)."""
    ends = offset.to(torch.int64).tolist()
    starts = [0] + ends[:-1]
    return list(zip(starts, ends, strict=True))


def segment_mean(x: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
    """(B, C) mean of `x` (N, C) over each sample's rows (zero for an empty sample)."""
    b = batch_index(offset)
    out = x.new_zeros(len(offset), x.shape[1]).index_add_(0, b, x)
    return out / counts_of(offset).clamp(min=1).to(x.dtype)[:, None]
