"""Per-point normalisation layers, chosen by `model.norm` (batch | layer | group).

All act on (M, C) tensors (points x channels); attention tensors (N, k, C) are flattened first.

`batch` is `DistBatchNorm`, an `nn.BatchNorm1d` (same parameters, buffers and state-dict keys)
whose training-mode statistics span every process of a DDP run. Why not the built-ins:

* `nn.SyncBatchNorm` refuses CPU tensors in torch 2.13 ("SyncBatchNorm expected input tensor to be
  on GPU ..."), so DDP over gloo could not use the statistics of the global batch.
* The CPU kernel of `F.batch_norm` accumulates its float32 sums with an error of about 1e-4 of the
  output over ~500k rows (measured against float64: 1.5e-4 for N(0, 1) inputs, 2e-3 for inputs of
  mean 5 and std 0.01), which is also what made a DDP run and a single-process run disagree.

DistBatchNorm's training forward (`_BatchNormFunction`) computes the mean and then the variance
of the centred values with torch's cascade-summed reductions (about 100x closer to float64), sums
and counts all-reduced over the processes when torch.distributed is initialised with more than one
process (on a process group of its own, so its collectives never interleave with DDP's gradient
buckets); the backward pass all-reduces sum(dy) and sum(dy * (x - mean)) exactly as SyncBatchNorm
does on GPU, while the weight and bias gradients stay local (DDP averages them). With one process
the same code runs without the all-reduces, so a DDP run over W processes and a single-process
run over the same global batch compute the same normalisation up to float summation order. In eval
mode it is plain `F.batch_norm` with the running statistics. `layer` / `group` normalise each
point on its own and need no synchronisation.
"""

from __future__ import annotations

import math

import torch
import torch.distributed as dist
from torch import nn

from training.distributed import stats_group


def _all_reduce(t: torch.Tensor, group: object | None) -> torch.Tensor:
    if group is not None:
        dist.all_reduce(t, group=group)
    return t


class _BatchNormFunction(torch.autograd.Function):
    """Training-mode batch norm over rows of (M, C), statistics optionally summed over a process group."""

    @staticmethod
    @torch.amp.custom_fwd(device_type="cuda", cast_inputs=torch.float32)
    def forward(ctx, x, weight, bias, eps, n, group):
        mean = _all_reduce(x.sum(dim=0), group) / n
        xmu = x - mean
        var = _all_reduce((xmu * xmu).sum(dim=0), group) / n
        invstd = torch.rsqrt(var + eps)
        y = torch.addcmul(bias, xmu, invstd * weight)
        ctx.save_for_backward(xmu, invstd, weight)
        ctx.n, ctx.group = n, group
        ctx.mark_non_differentiable(mean, var)
        return y, mean, var

    @staticmethod
    @torch.amp.custom_bwd(device_type="cuda")
    def backward(ctx, dy, _dmean, _dvar):
        xmu, invstd, weight = ctx.saved_tensors
        sum_dy = dy.sum(dim=0)
        sum_dy_xmu = (dy * xmu).sum(dim=0)
        grad_weight, grad_bias = sum_dy_xmu * invstd, sum_dy  # local: DDP averages parameter gradients
        if ctx.group is not None:
            both = _all_reduce(torch.stack([sum_dy, sum_dy_xmu]), ctx.group)
            sum_dy, sum_dy_xmu = both[0], both[1]
        k = weight * invstd
        dx = torch.addcmul((-sum_dy / ctx.n) * k, dy, k)
        dx.addcmul_(xmu, -(invstd * invstd * sum_dy_xmu / ctx.n) * k)
        return dx, grad_weight, grad_bias, None, None, None


class DistBatchNorm(nn.BatchNorm1d):
    """BatchNorm1d over (M, C) whose batch statistics span every DDP process (see the module docstring)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or x.dim() != 2 or not self.affine:
            return super().forward(x)
        group = stats_group() if dist.is_available() and dist.is_initialized() else None
        if group is not None and dist.get_world_size(group) < 2:
            group = None
        n = float(x.shape[0])
        if group is not None:
            n = float(_all_reduce(torch.tensor([n], dtype=torch.float64, device=x.device), group))
        y, mean, var = _BatchNormFunction.apply(x, self.weight, self.bias, self.eps, max(n, 1.0), group)
        if self.track_running_stats:
            with torch.no_grad():
                self.num_batches_tracked.add_(1)
                m = self.momentum if self.momentum is not None else 1.0 / float(self.num_batches_tracked)
                unbiased = var * (n / max(n - 1.0, 1.0))
                self.running_mean.mul_(1 - m).add_(mean, alpha=m)
                self.running_var.mul_(1 - m).add_(unbiased, alpha=m)
        return y


class PointGroupNorm(nn.GroupNorm):
    """GroupNorm over the channels of each point of an (M, C) tensor."""


def make_norm(kind: str, channels: int) -> nn.Module:
    """A normalisation of `channels` features per point: "batch", "layer" or "group"."""
    if kind == "batch":
        return DistBatchNorm(channels)
    if kind == "layer":
        return nn.LayerNorm(channels)
    if kind == "group":
        groups = math.gcd(channels, 8) if channels >= 8 else 1
        return PointGroupNorm(groups, channels)
    raise ValueError(f"unknown norm {kind!r}; expected batch, layer or group")


def apply_norm(norm: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """Apply a per-point norm to (M, C) or (N, k, C) (flattened to (N*k, C) and back)."""
    if x.dim() == 2:
        return norm(x)
    shape = x.shape
    return norm(x.reshape(-1, shape[-1])).reshape(shape)
