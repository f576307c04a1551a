"""Neighbour operations: agreement with brute force, between backends, and sample boundaries."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import torch

from toolkit.errors import ContractError
from training.ops import (
    ball_query,
    batch_index,
    grid_pool,
    interpolate,
    interpolation_weights,
    knn,
    scatter_max,
    scatter_mean,
    segment_mean,
)

knn_module = importlib.import_module("training.ops.knn")  # the module (the package exports the function)


def _batch(rng, sizes, scale=(1.0, 0.7, 0.3)):
    pts = [rng.uniform(0, 1, (n, 3)) * np.array(scale) + rng.uniform(-2, 2, 3) for n in sizes]
    coord = torch.from_numpy(np.concatenate(pts).astype(np.float32))
    return coord, torch.tensor(np.cumsum(sizes), dtype=torch.int64)


def _brute_knn(coord, offset, qcoord, qoffset, k):
    """Independent reference: full distance matrices per sample in float64."""
    c, q = coord.double().numpy(), qcoord.double().numpy()
    ends, qends = offset.tolist(), qoffset.tolist()
    idx, dist = [], []
    for (s0, s1), (q0, q1) in zip(zip([0] + ends[:-1], ends, strict=True), zip([0] + qends[:-1], qends, strict=True),
                                  strict=True):
        d = np.linalg.norm(q[q0:q1, None, :] - c[None, s0:s1, :], axis=2)
        d = np.pad(d, ((0, 0), (0, max(0, k - d.shape[1]))), constant_values=np.inf)
        order = np.argsort(d, axis=1, kind="stable")[:, :k]
        idx.append(order + s0)
        dist.append(np.take_along_axis(d, order, axis=1))
    return np.concatenate(idx), np.concatenate(dist)


@pytest.mark.parametrize("backend", ["cpu", "torch"])
def test_knn_matches_brute_force_and_stays_inside_each_sample(backend):
    rng = np.random.default_rng(0)
    coord, offset = _batch(rng, [700, 1, 350, 900])
    # queries near each sample's own points (samples are metres apart, so a leak would be caught)
    sizes = torch.tensor([300, 5, 200, 100])
    qoffset = torch.cumsum(sizes, 0)
    query = coord[torch.tensor([0, 700, 701, 1051])].repeat_interleave(sizes, 0)
    query = query + torch.from_numpy(rng.normal(0, 0.1, query.shape).astype(np.float32))
    idx, dist = knn(query, qoffset, coord, offset, 8, backend=backend)
    ref_idx, ref_dist = _brute_knn(coord, offset, query, qoffset, 8)
    assert idx.shape == (605, 8) and idx.dtype == torch.int64 and dist.dtype == torch.float32
    # the sample with one support point: slot 0 is it, the others repeat it with infinite distance
    lone = slice(300, 305)
    assert (idx[lone] == 700).all() and torch.isinf(dist[lone, 1:]).all() and torch.isfinite(dist[lone, 0]).all()
    ok = np.ones(605, bool)
    ok[lone] = False
    np.testing.assert_allclose(dist[ok].numpy(), ref_dist[ok], rtol=1e-5, atol=1e-6)
    assert (idx[ok].numpy() == ref_idx[ok]).mean() > 0.999  # float32 near-ties may swap
    qb, sb = batch_index(qoffset), batch_index(offset)
    assert torch.equal(sb[idx], qb[:, None].expand_as(idx))  # never a neighbour of another sample


def test_cpu_and_torch_backends_give_the_same_neighbours():
    rng = np.random.default_rng(1)
    coord, offset = _batch(rng, [3000, 1200, 17])
    i_cpu, d_cpu = knn(coord, offset, coord, offset, 16, backend="cpu")
    i_t, d_t = knn(coord, offset, coord, offset, 16, backend="torch")
    torch.testing.assert_close(d_cpu, d_t, rtol=1e-5, atol=1e-6)
    differ = i_cpu != i_t
    # where the index differs, the two neighbours are at the same distance (a float tie)
    if differ.any():
        c = coord.double()
        dd = (c[i_cpu[differ]] - c[i_t[differ]]).norm(dim=1)
        a = (c[i_cpu[differ]] - c.repeat_interleave(16, 0).view(-1, 16, 3)[differ]).norm(dim=1)
        b = (c[i_t[differ]] - c.repeat_interleave(16, 0).view(-1, 16, 3)[differ]).norm(dim=1)
        assert (a - b).abs().max() < 1e-6 or (dd < 1e-6).all()
    assert differ.float().mean() < 1e-3
    # every point's nearest neighbour is itself
    assert torch.equal(i_cpu[:, 0], torch.arange(len(coord)))


def test_torch_backend_chunking_does_not_change_the_result(monkeypatch):
    rng = np.random.default_rng(2)
    coord, offset = _batch(rng, [500, 400])
    whole = knn(coord, offset, coord, offset, 6, backend="torch")
    monkeypatch.setattr(knn_module, "TORCH_BLOCK", 1000)  # 2 queries per block
    chunked = knn(coord, offset, coord, offset, 6, backend="torch")
    assert torch.equal(whole[0], chunked[0]) and torch.equal(whole[1], chunked[1])


def test_knn_refuses_bad_batches():
    coord = torch.rand(10, 3)
    with pytest.raises(ContractError):
        knn(coord, torch.tensor([5, 10]), coord, torch.tensor([10, 10]), 2)  # sample 2 has queries, no support
    with pytest.raises(ContractError):
        knn(coord, torch.tensor([9]), coord, torch.tensor([10]), 2)  # offset does not end at N
    with pytest.raises(ValueError):
        knn(coord, torch.tensor([10]), coord, torch.tensor([10]), 2, backend="gpu")


def test_ball_query_masks_points_outside_the_radius():
    rng = np.random.default_rng(3)
    coord, offset = _batch(rng, [800])
    idx, dist, valid = ball_query(coord[:50], torch.tensor([50]), coord, offset, 0.05, 12)
    d = (coord[idx] - coord[:50, None]).norm(dim=2)
    assert torch.equal(valid, dist <= 0.05)
    assert (d[valid] <= 0.05 + 1e-6).all()
    # the count inside the radius agrees with brute force (capped at k)
    full = (coord[:50, None] - coord[None]).norm(dim=2)
    assert torch.equal(valid.sum(1), (full <= 0.05).sum(1).clamp(max=12))


def test_grid_pool_matches_an_independent_voxelisation():
    rng = np.random.default_rng(4)
    coord, offset = _batch(rng, [2000, 1500, 3])
    size = 0.07
    pool = grid_pool(coord, offset, size)
    c, b = coord.double().numpy(), batch_index(offset).numpy()
    keys = []
    for i in range(3):
        m = b == i
        v = np.floor((c[m] - c[m].min(axis=0)) / size).astype(np.int64)
        keys += [(i, *row) for row in v.tolist()]
    uniq = sorted(set(keys))
    assert len(uniq) == len(pool.coord)
    # two points share a pooled point exactly when they share (sample, voxel)
    ref = np.array([uniq.index(k) for k in keys])
    assert np.array_equal(pool.cluster.numpy(), ref)
    for j in range(0, len(uniq), 7):
        np.testing.assert_allclose(pool.coord[j].double().numpy(), c[ref == j].mean(axis=0), atol=1e-6)
    per_sample = np.bincount([k[0] for k in uniq], minlength=3)
    assert pool.offset.tolist() == np.cumsum(per_sample).tolist()
    assert pool.counts.sum() == len(coord) and pool.counts.tolist() == np.bincount(ref).tolist()


def test_scatter_reductions_and_their_gradients():
    rng = np.random.default_rng(5)
    x = torch.from_numpy(rng.normal(size=(50, 4))).requires_grad_(True)
    cluster = torch.from_numpy(rng.integers(0, 6, 50))
    cluster[:6] = torch.arange(6)
    counts = torch.bincount(cluster, minlength=6)
    mx = scatter_max(x, cluster, 6)
    mean = scatter_mean(x, cluster, counts)
    for j in range(6):
        rows = x[cluster == j]
        assert torch.allclose(mx[j], rows.max(dim=0).values)
        assert torch.allclose(mean[j], rows.mean(dim=0))
    mx.sum().backward()
    assert torch.equal(x.grad.sum(0), torch.full((4,), 6.0, dtype=x.dtype))  # one winner per cluster/channel
    seg = segment_mean(x.detach(), torch.tensor([20, 20, 50]))
    assert torch.allclose(seg[0], x[:20].mean(0)) and torch.equal(seg[1], torch.zeros(4, dtype=x.dtype))


def test_interpolation_weights_and_values():
    rng = np.random.default_rng(6)
    coarse, co = _batch(rng, [40, 2])
    fine = torch.cat([coarse[:40] + 0.01 * torch.randn(40, 3), coarse[40:]])
    fo = torch.tensor([40, 42])
    idx, w = interpolation_weights(coarse, co, fine, fo, 3)
    assert torch.allclose(w.sum(1), torch.ones(42))
    # the 2-point sample: third neighbour missing -> weight 0; coinciding points take the coarse value
    assert (w[40:, 2] == 0).all()
    feat = torch.randn(42, 5)
    out = interpolate(feat, idx, w)
    assert torch.allclose(out[40:], feat[40:], atol=1e-5)
    # constants are reproduced exactly; results stay inside the convex hull of the neighbours' values
    assert torch.allclose(interpolate(torch.ones(42, 1) * 3.0, idx, w), torch.full((42, 1), 3.0))
    vals = feat[idx]
    assert ((out[:40] <= vals[:40].max(1).values + 1e-6) & (out[:40] >= vals[:40].min(1).values - 1e-6)).all()
    assert (batch_index(co)[idx] == batch_index(fo)[:, None]).all()
