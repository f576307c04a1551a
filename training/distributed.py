"""Distributed data parallel helpers: process setup, deterministic batch sharding, reductions.

Under `torchrun` (environment RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR/PORT) `init_distributed`
joins the process group with gloo on CPU and nccl on CUDA; without those variables it is a
single-process run and every helper is a no-op. Rank 0 writes all files.

Sharding (`GlobalBatchSchedule`): epoch e shuffles the item indices with
`make_rng(seed, "batches", e)` and cuts the permutation into global batches of `batch_size`
(the last one topped up from the start of the permutation, so every step has a full global batch);
process r takes items r, r+W, r+2W, ... of each global batch. The schedule depends only on
(seed, epoch, length, batch size, W), so a run over W processes sees exactly the same global batches
as a single process with the same global batch size.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist

from toolkit.errors import ConfigError
from toolkit.seeding import make_rng

_STATS_GROUP: object | None = None


@dataclass(frozen=True)
class DistInfo:
    """This process's place in the run."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    backend: str = ""

    @property
    def enabled(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def env_world() -> tuple[int, int, int]:
    """(rank, world_size, local_rank) from torchrun's environment (0, 1, 0 without it)."""
    try:
        return (int(os.environ.get("RANK", "0")), int(os.environ.get("WORLD_SIZE", "1")),
                int(os.environ.get("LOCAL_RANK", "0")))
    except ValueError as exc:
        raise ConfigError(f"distributed: bad RANK/WORLD_SIZE/LOCAL_RANK in the environment ({exc})") from None


def init_distributed(device: torch.device) -> DistInfo:
    """Join the torchrun process group (gloo on CPU, nccl on CUDA) and create the norm-statistics group."""
    global _STATS_GROUP
    rank, world, local = env_world()
    if world <= 1:
        return DistInfo()
    backend = "nccl" if device.type == "cuda" else "gloo"
    if not dist.is_initialized():
        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group(backend=backend, rank=rank, world_size=world)
    # A separate group for normalisation statistics keeps those collectives apart from DDP's buckets.
    _STATS_GROUP = dist.new_group(backend=backend)
    return DistInfo(rank=rank, world_size=world, local_rank=local, backend=backend)


def stats_group() -> object | None:
    """The process group DistBatchNorm synchronises over (WORLD if init_distributed did not make one)."""
    if not (dist.is_available() and dist.is_initialized()):
        return None
    return _STATS_GROUP if _STATS_GROUP is not None else dist.group.WORLD


def shutdown() -> None:
    global _STATS_GROUP
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()
    _STATS_GROUP = None


def all_reduce_sum(t: torch.Tensor) -> torch.Tensor:
    """Sum of `t` over all processes (in place; a no-op in a single-process run)."""
    if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1:
        dist.all_reduce(t)
    return t


def barrier() -> None:
    if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1:
        dist.barrier()


def broadcast_object(obj: object, info: DistInfo) -> object:
    """Rank 0's `obj` on every process."""
    if not info.enabled:
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=0)
    return box[0]


class GlobalBatchSchedule:
    """Deterministic per-process batches of one epoch; see the module docstring."""

    def __init__(self, length: int, batch_size: int, info: DistInfo, seed: int, shuffle: bool = True,
                 max_steps: int = 0) -> None:
        if length < 1:
            raise ConfigError("train: the training set is empty")
        if batch_size % info.world_size:
            raise ConfigError(f"config: train.batch_size = {batch_size} (the global batch) must be divisible by "
                              f"the number of processes ({info.world_size})")
        self.length, self.batch_size, self.info, self.seed = length, batch_size, info, seed
        self.shuffle, self.max_steps = shuffle, max_steps
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def global_batches(self) -> list[np.ndarray]:
        n, b = self.length, self.batch_size
        order = make_rng(self.seed, "batches", self.epoch).permutation(n) if self.shuffle else np.arange(n)
        steps = -(-n // b)
        if self.max_steps:
            steps = min(steps, self.max_steps)
        reps = -(-(steps * b) // n)
        flat = np.concatenate([order] * reps)
        return [flat[i * b:(i + 1) * b] for i in range(steps)]

    def __len__(self) -> int:
        steps = -(-self.length // self.batch_size)
        return min(steps, self.max_steps) if self.max_steps else steps

    def __iter__(self):
        r, w = self.info.rank, self.info.world_size
        for batch in self.global_batches():
            yield [int(i) for i in batch[r::w]]
