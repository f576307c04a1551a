"""k nearest neighbours within each sample of a batch, with a CPU and a device-independent backend.

    idx, dist = knn(query, query_offset, support, support_offset, k)

`idx` (M, k) int64 holds rows of `support` (global, i.e. already shifted by the sample's start),
sorted by increasing distance; `dist` (M, k) float32 holds Euclidean distances in the units of the
coordinates (metres). Query row i of sample b only gets support rows of sample b. When sample b has
fewer than k support points, the missing slots repeat its nearest neighbour and get `dist = inf`
(so inverse-distance weights vanish and radius masks drop them). A sample with queries but no
support points is a ContractError.

Backends (`backend="auto"` picks by the device of `query`):
    "cpu"    scipy cKDTree, one tree per sample, queried in parallel with as many workers as torch has
             threads (all cores by default, like `workers=-1`; one under torchrun's OMP_NUM_THREADS=1).
    "torch"  chunked brute force in pure torch on any device: squared distances by matrix product
             on coordinates centred per sample, `topk` of k + 4 candidates, then exact distances of
             the candidates re-sorted, so the result matches the exact neighbours.
Indices never carry gradients; the distances are returned detached.

`ball_query(..., radius, k)` is `knn` followed by a mask `dist <= radius`: the k nearest points
inside the ball (nearest first), which is what the multi-scale grouping of MNFS uses.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree

from toolkit.errors import ContractError
from training.ops.offsets import bounds, check_offset

BACKENDS = ("auto", "cpu", "torch")
#: Elements of one distance block of the torch backend (queries x support points), on CPU and on CUDA.
TORCH_BLOCK = 1 << 23
TORCH_BLOCK_CUDA = 1 << 26
_EXTRA_CANDIDATES = 4


def resolve_backend(backend: str, device: torch.device) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"knn backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "cpu" if device.type == "cpu" else "torch"
    if backend == "cpu" and device.type != "cpu":
        raise ValueError(f"knn backend 'cpu' needs CPU tensors, got device {device}")
    return backend


def _check(query: torch.Tensor, query_offset: torch.Tensor, support: torch.Tensor,
           support_offset: torch.Tensor, k: int) -> None:
    if query.dim() != 2 or query.shape[1] != 3 or support.dim() != 2 or support.shape[1] != 3:
        raise ContractError(f"knn expects (M, 3) and (N, 3) coordinates, got {tuple(query.shape)} and "
                            f"{tuple(support.shape)}")
    if k < 1:
        raise ValueError(f"knn needs k >= 1, got {k}")
    check_offset(query_offset, query.shape[0], "query offset")
    check_offset(support_offset, support.shape[0], "support offset")
    if query_offset.numel() != support_offset.numel():
        raise ContractError(f"query and support batches differ in size: {query_offset.numel()} vs "
                            f"{support_offset.numel()} samples")


def _fill_missing(idx: torch.Tensor, dist: torch.Tensor) -> None:
    """In place: slots with inf distance repeat the row's nearest neighbour (dist stays inf)."""
    missing = ~torch.isfinite(dist)
    if bool(missing.any()):
        idx[missing] = idx[:, :1].expand_as(idx)[missing]


def _knn_cpu(query, query_offset, support, support_offset, k):
    q_np = query.detach().to(torch.float64).contiguous().numpy()
    s_np = support.detach().to(torch.float64).contiguous().numpy()
    m = q_np.shape[0]
    idx = np.zeros((m, k), np.int64)
    dist = np.full((m, k), np.inf, np.float64)
    for (q0, q1), (s0, s1) in zip(bounds(query_offset), bounds(support_offset), strict=True):
        if q1 == q0:
            continue
        if s1 == s0:
            raise ContractError(f"knn: a sample has {q1 - q0} query points but no support points")
        tree = cKDTree(s_np[s0:s1], balanced_tree=False, compact_nodes=False)
        d, i = tree.query(q_np[q0:q1], k=k, workers=max(1, torch.get_num_threads()))
        d, i = d.reshape(q1 - q0, k), i.reshape(q1 - q0, k)
        ok = np.isfinite(d)
        idx[q0:q1] = np.where(ok, i, 0) + s0
        dist[q0:q1] = d
    idx_t, dist_t = torch.from_numpy(idx), torch.from_numpy(dist.astype(np.float32))
    _fill_missing(idx_t, dist_t)
    return idx_t, dist_t


def _knn_torch(query, query_offset, support, support_offset, k):
    device = query.device
    m = query.shape[0]
    idx = torch.zeros((m, k), dtype=torch.int64, device=device)
    dist = torch.full((m, k), float("inf"), dtype=torch.float32, device=device)
    q_all = query.detach().float()
    s_all = support.detach().float()
    for (q0, q1), (s0, s1) in zip(bounds(query_offset), bounds(support_offset), strict=True):
        if q1 == q0:
            continue
        n = s1 - s0
        if n == 0:
            raise ContractError(f"knn: a sample has {q1 - q0} query points but no support points")
        s = s_all[s0:s1]
        centre = s.mean(dim=0, keepdim=True)
        s = s - centre
        s_sq = (s * s).sum(dim=1)
        kk = min(k, n)
        cand = min(n, k + _EXTRA_CANDIDATES)
        step = max(1, (TORCH_BLOCK_CUDA if device.type == "cuda" else TORCH_BLOCK) // n)
        for c0 in range(q0, q1, step):
            c1 = min(q1, c0 + step)
            q = q_all[c0:c1] - centre
            d2 = (q * q).sum(dim=1, keepdim=True) + s_sq[None, :] - 2.0 * (q @ s.T)
            _, ci = torch.topk(d2, cand, dim=1, largest=False, sorted=False)
            diff = q[:, None, :] - s[ci]
            exact = (diff * diff).sum(dim=2)
            exact, order = torch.sort(exact, dim=1, stable=True)
            ci = torch.gather(ci, 1, order)
            idx[c0:c1, :kk] = ci[:, :kk] + s0
            dist[c0:c1, :kk] = exact[:, :kk].sqrt()
    _fill_missing(idx, dist)
    return idx, dist


@torch.no_grad()
def knn(query: torch.Tensor, query_offset: torch.Tensor, support: torch.Tensor, support_offset: torch.Tensor,
        k: int, backend: str = "auto") -> tuple[torch.Tensor, torch.Tensor]:
    """k nearest support points of every query point, within its sample; see the module docstring."""
    _check(query, query_offset, support, support_offset, k)
    which = resolve_backend(backend, query.device)
    if which == "cpu":
        return _knn_cpu(query, query_offset, support, support_offset, k)
    with torch.autocast(device_type=query.device.type, enabled=False):
        return _knn_torch(query, query_offset, support, support_offset, k)


@torch.no_grad()
def ball_query(query: torch.Tensor, query_offset: torch.Tensor, support: torch.Tensor,
               support_offset: torch.Tensor, radius: float, k: int,
               backend: str = "auto") -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(idx, dist, valid): the k nearest support points of each query, `valid = dist <= radius`."""
    idx, dist = knn(query, query_offset, support, support_offset, k, backend=backend)
    return idx, dist, dist <= radius
