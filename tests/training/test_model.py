"""The model, MNFS, losses and metrics: interface, sample independence, backends, gradients, values."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from conftest import scene_arrays

from loaders.label_maps import get_label_map
from loaders.torch import collate_points, to_tensors
from toolkit.errors import ConfigError
from training.config import LossConfig, ModelConfig, load_train_config
from training.losses import combine, instance_centroids, loss_sums
from training.metrics_log import ConfusionMatrix
from training.models import build_model
from training.models.mnfs import MNFS
from training.models.norm import DistBatchNorm, _BatchNormFunction
from training.ops import grid_pool

TINY = ModelConfig(num_classes=53, widths=(16, 32, 64), enc_depths=(1, 1, 1), dec_depths=(1, 1, 1),
                   neighbours=(8, 8, 8), grid_sizes=(0.02, 0.05), mnfs_neighbours=(8, 8, 8), mnfs_channels=16)
LM = get_label_map("toscene52+background")


def _sample(seed: int, points: int = 2000) -> dict:
    a = scene_arrays(seed, points)
    return to_tensors({"coord": a["xyz"], "color": a["color"].astype(np.float32),
                       "segment": LM.encode(a["semantic_label"]), "instance": a["instance_label"].astype(np.int64)})


def _model(cfg: ModelConfig = TINY, seed: int = 0) -> torch.nn.Module:
    torch.manual_seed(seed)
    return build_model(cfg)


def _settle(model, batch, steps: int = 3):
    """A few train-mode forwards so BatchNorm running statistics are not the trivial initial ones."""
    model.train()
    with torch.no_grad():
        for _ in range(steps):
            model(batch)
    return model.eval()


def test_forward_interface_shapes_and_dtypes():
    torch.set_num_threads(1)
    batch = collate_points([_sample(0), _sample(1, 1500)])
    out = _model()(batch)
    n = len(batch["coord"])
    assert set(out) >= {"seg_logits", "offset", "feat"}
    assert out["seg_logits"].shape == (n, 53) and out["seg_logits"].dtype == torch.float32
    assert out["offset"].shape == (n, 3) and out["feat"].shape == (n, TINY.widths[0])
    assert all(torch.isfinite(v).all() for v in out.values())


def test_samples_of_a_batch_do_not_influence_each_other():
    """Eval mode: sample A's outputs are the same alone and batched with B (no op crosses samples)."""
    torch.set_num_threads(1)
    a, b = _sample(2), _sample(3, 1800)
    model = _settle(_model(), collate_points([a, b]))
    with torch.no_grad():
        alone = model(collate_points([a]))
        both = model(collate_points([b, a]))
    n_b = len(b["coord"])
    for key in ("seg_logits", "offset", "feat"):
        torch.testing.assert_close(both[key][n_b:], alone[key], rtol=1e-4, atol=1e-5)


def test_point_order_does_not_matter():
    torch.set_num_threads(1)
    s = _sample(4)
    model = _settle(_model(), collate_points([s]))
    perm = torch.from_numpy(np.random.default_rng(0).permutation(len(s["coord"])))
    shuffled = {k: (v[perm] if isinstance(v, torch.Tensor) and v.dim() > 0 else v) for k, v in s.items()}
    with torch.no_grad():
        ref = model(collate_points([s]))
        out = model(collate_points([shuffled]))
    torch.testing.assert_close(out["seg_logits"], ref["seg_logits"][perm], rtol=1e-3, atol=1e-4)


def test_cpu_and_torch_knn_backends_give_the_same_model_output():
    """The same weights run with the cKDTree backend (CPU) and the pure-torch one (CUDA path)."""
    torch.set_num_threads(1)
    batch = collate_points([_sample(5), _sample(6, 1200)])
    model = _settle(_model(), batch)
    other = _model(dataclasses.replace(TINY, knn_backend="torch"))
    other.load_state_dict(model.state_dict())
    other.eval()
    with torch.no_grad():
        a, b = model(batch), other(batch)
    for key in ("seg_logits", "offset", "feat"):
        torch.testing.assert_close(a[key], b[key], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("norm", ["batch", "layer", "group"])
def test_every_parameter_gets_a_gradient(norm):
    """DDP runs with find_unused_parameters=False: every parameter must take part in the loss."""
    torch.set_num_threads(1)
    model = _model(dataclasses.replace(TINY, norm=norm))
    batch = collate_points([_sample(7), _sample(8, 1500)])
    out = model(batch)
    combine(loss_sums(out, batch, LossConfig()), LossConfig()).total.backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not torch.isfinite(p.grad).all()]
    assert not missing, missing
    zero = [n for n, p in model.named_parameters() if float(p.grad.abs().sum()) == 0.0]
    assert not zero, zero


def test_mnfs_flag_removes_the_module_for_the_ablation():
    with_m, without = _model(), _model(dataclasses.replace(TINY, mnfs=False))
    names = {n.split(".")[0] for n, _ in without.named_parameters()}
    assert "mnfs" not in names and "mnfs_fuse" not in names
    assert any(n.startswith("mnfs.density") for n, _ in with_m.named_parameters())
    n_with = sum(p.numel() for p in with_m.parameters())
    n_without = sum(p.numel() for p in without.parameters())
    assert n_with > n_without
    batch = collate_points([_sample(9)])
    assert without(batch)["seg_logits"].shape == (len(batch["coord"]), 53)


def _mnfs_inputs(seed: int = 0):
    s = _sample(seed)
    p0, o0 = s["coord"], torch.tensor([len(s["coord"])])
    x0 = torch.randn(len(p0), 16, generator=torch.Generator().manual_seed(seed))
    pool = grid_pool(p0, o0, 0.02)
    return p0, o0, x0, pool


def test_mnfs_scale_weights_are_a_softmax_and_the_branch_learns():
    torch.set_num_threads(1)
    torch.manual_seed(0)
    mnfs = MNFS(16, 16, (0.02, 0.04, 0.08), (8, 8, 8), 4.0, "batch")
    p0, o0, x0, pool = _mnfs_inputs()
    m, w = mnfs(p0, o0, x0, pool.coord, pool.offset, pool.counts)
    assert m.shape == (len(pool.coord), 16) and w.shape == (len(pool.coord), 3)
    torch.testing.assert_close(w.sum(1), torch.ones(len(w)))
    assert (w > 0).all()
    # the weights vary from point to point (they depend on the local density statistics)
    assert float(w.detach().std(dim=0).min()) > 0
    (m * torch.randn_like(m)).sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in mnfs.density.parameters())


def test_mnfs_is_local_to_the_largest_radius():
    """A sampled point's MNFS feature ignores stage-0 points farther than r_max (+ voxel diagonal)."""
    torch.set_num_threads(1)
    torch.manual_seed(1)
    mnfs = MNFS(16, 16, (0.02, 0.04, 0.08), (8, 8, 8), 4.0, "layer").eval()
    p0, o0, x0, pool = _mnfs_inputs(1)
    centre = pool.coord[0]
    d = (p0 - centre).norm(dim=1)
    far = d > 0.08 + 0.02 * 3**0.5 + 1e-3
    near = d < 0.02
    with torch.no_grad():
        m_ref, _ = mnfs(p0, o0, x0, pool.coord, pool.offset, pool.counts)
        x_far = x0.clone()
        x_far[far] += 5.0
        m_far, _ = mnfs(p0, o0, x_far, pool.coord, pool.offset, pool.counts)
        x_near = x0.clone()
        x_near[near] += 5.0
        m_near, _ = mnfs(p0, o0, x_near, pool.coord, pool.offset, pool.counts)
    torch.testing.assert_close(m_far[0], m_ref[0])
    assert not torch.allclose(m_near[0], m_ref[0])


def test_build_model_and_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="model.name"):
        build_model(dataclasses.replace(TINY, name="pointnet"))
    with pytest.raises(ConfigError, match="num_classes"):
        build_model(dataclasses.replace(TINY, num_classes=0))
    with pytest.raises(ConfigError, match="model.enc_depths needs 2 values"):
        load_train_config(None, ["model.widths=[16,32]", "model.grid_sizes=[0.02]"])
    with pytest.raises(ConfigError, match="model.grid_sizes needs 4 values"):
        load_train_config(None, ["model.grid_sizes=[0.02]"])
    with pytest.raises(ConfigError, match="model.norm"):
        load_train_config(None, ["model.norm=instance"])
    with pytest.raises(ConfigError, match="share_planes"):
        load_train_config(None, ["model.widths=[12,32,64,128,256]"])


def test_instance_centroids_are_per_sample():
    """Instance id 1 in two samples means two objects: each target points to its own sample's centroid."""
    coord = torch.tensor([[0, 0, 0], [2, 0, 0], [0, 0, 0], [0, 4, 0], [9, 9, 9], [5, 5, 5]], dtype=torch.float32)
    inst = torch.tensor([1, 1, 1, 1, 0, -1])
    offset = torch.tensor([2, 6])
    mask, target = instance_centroids(coord, inst, offset)
    assert mask.tolist() == [True, True, True, True, False, False]
    expected = torch.tensor([[1, 0, 0], [-1, 0, 0], [0, 2, 0], [0, -2, 0], [0, 0, 0], [0, 0, 0]], dtype=torch.float32)
    torch.testing.assert_close(target, expected)


def test_loss_parts_against_direct_computation():
    rng = np.random.default_rng(0)
    n = 300
    coord = torch.from_numpy(rng.normal(size=(n, 3)).astype(np.float32))
    segment = torch.from_numpy(rng.integers(-1, 5, n))
    instance = torch.from_numpy(rng.integers(-1, 4, n))
    batch = {"coord": coord, "segment": segment, "instance": instance, "offset": torch.tensor([120, n])}
    logits = torch.randn(n, 5)
    mask, target = instance_centroids(coord, instance, batch["offset"])
    pred = target + 0.1 * torch.randn(n, 3)
    cfg = LossConfig(seg_weight=1.0, offset_weight=2.0, direction_weight=0.5)
    parts = combine(loss_sums({"seg_logits": logits, "offset": pred}, batch, cfg), cfg)
    ce = F.cross_entropy(logits, segment, ignore_index=-1)
    l1 = (pred[mask] - target[mask]).abs().sum(1).mean()
    cos = -F.cosine_similarity(pred[mask], target[mask], dim=1).mean()
    torch.testing.assert_close(parts.seg, ce)
    torch.testing.assert_close(parts.offset, l1)
    torch.testing.assert_close(parts.direction, cos)
    torch.testing.assert_close(parts.total, ce + 2.0 * l1 + 0.5 * cos)
    perfect = combine(loss_sums({"seg_logits": logits, "offset": target}, batch, cfg), cfg)
    assert float(perfect.offset) == 0.0 and abs(float(perfect.direction) + 1.0) < 1e-5
    # normalising by doubled global counts with scale 2 gives the same value (the DDP form)
    sums = loss_sums({"seg_logits": logits, "offset": pred}, batch, cfg)
    torch.testing.assert_close(combine(sums, cfg, sums.counts() * 2, scale=2.0).total, parts.total)


def test_confusion_matrix_miou_by_hand():
    cm = ConfusionMatrix(4)
    target = torch.tensor([0, 0, 1, 1, 1, 2, -1, -1])
    pred = torch.tensor([0, 1, 1, 1, 0, 2, 3, 3])
    cm.update(pred, target)
    # class 0: tp 1, union 3; class 1: tp 2, union 4; class 2: 1/1; class 3: absent everywhere -> NaN
    iou = cm.iou()
    np.testing.assert_allclose(iou[:3], [1 / 3, 2 / 4, 1.0])
    assert np.isnan(iou[3])
    assert abs(cm.miou() - np.mean([1 / 3, 0.5, 1.0])) < 1e-12
    assert abs(cm.accuracy() - 4 / 6) < 1e-12


def test_dist_batchnorm_matches_float64_batchnorm_and_its_gradient_is_exact():
    torch.manual_seed(0)
    x = torch.randn(200_000, 8) * 0.01 + 0.75  # large mean, small spread: hard for float32 sums
    ours = DistBatchNorm(8)
    ref = torch.nn.BatchNorm1d(8).double()
    with torch.no_grad():
        ours.weight.uniform_(0.5, 1.5)
        ours.bias.uniform_(-1, 1)
    ref.load_state_dict({k: v.double() if v.is_floating_point() else v for k, v in ours.state_dict().items()})
    with torch.no_grad():
        y, y_ref = ours(x), ref(x.double())
    assert float((y.double() - y_ref).abs().max()) < 1e-4
    torch.testing.assert_close(ours.running_mean.double(), ref.running_mean, rtol=1e-6, atol=1e-7)
    torch.testing.assert_close(ours.running_var.double(), ref.running_var, rtol=1e-4, atol=1e-8)
    # the hand-written backward against finite differences (float64)
    xs = torch.randn(7, 3, dtype=torch.float64, requires_grad=True)
    w = torch.rand(3, dtype=torch.float64, requires_grad=True)
    b = torch.rand(3, dtype=torch.float64, requires_grad=True)

    assert torch.autograd.gradcheck(lambda xs, w, b: _BatchNormFunction.apply(xs, w, b, 1e-5, 7.0, None)[0],
                                    (xs, w, b))
    # eval mode uses the running statistics like nn.BatchNorm1d
    ours.eval()
    ref.eval()
    with torch.no_grad():
        torch.testing.assert_close(ours(x).double(), ref(x.double()), rtol=1e-4, atol=1e-5)
