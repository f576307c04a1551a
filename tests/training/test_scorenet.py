"""ScoreNet: IoU targets, invariances, and learning to rank proposals from made-up per-point features.

The features are what a trained backbone's features carry, made without any network: a fixed random
projection of the point's colour, its ground-truth offset to the instance centre and a random
embedding of its instance, plus noise. Proposals are real instances of generated crowd scenes, cut
by random planes, merged with a neighbour or grown into the table, so their IoUs span 0..1.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree
from scipy.stats import mannwhitneyu, spearmanr

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import generate_dataset
from toolkit.errors import ContractError
from toolkit.seeding import make_rng
from training.instances import (
    Proposals,
    ScoreNet,
    ScoreNetConfig,
    best_gt_iou,
    offset_targets,
    scorenet_loss,
    soft_iou_target,
)
from training.instances.scorenet import subsample_rows

CROWD = (
    "sensor.width=424",
    "sensor.height=240",
    "sensor.num_views=6",
    "physics.collision=convex",
    "split.val_every=0",
    "output.write_gt_meshes=false",
)
FEAT_DIM = 16


def crowd_files(tmp_path_factory, count: int, seed: int = 7):
    """`count` generated crowd scenes (shared by the instance test modules: a rerun resumes)."""
    root = tmp_path_factory.getbasetemp() / f"crowd_instances_{seed}_{count}"
    cfg = resolve_generate_config("crowd", None, CROWD)
    generate_dataset(root, count, seed=seed, cfg=cfg, preset="crowd", progress=False)
    return sorted((root / "TO-crowd" / "train").glob("id*.npz"))


class FeatureScene:
    """One scene's objects and nearby table points, with made-up features and proposal drawing."""

    projection = make_rng(0, "projection").normal(0, 1 / np.sqrt(10), (10, FEAT_DIM))

    def __init__(self, path):
        d = np.load(path)
        xyz, inst = d["xyz"].astype(np.float64), d["instance_label"].astype(np.int64)
        obj = inst > 0
        near = cKDTree(xyz[obj]).query(xyz[~obj], distance_upper_bound=0.05)[0] < 0.05
        keep = obj.copy()
        keep[np.flatnonzero(~obj)[near]] = True
        self.xyz0, self.inst, self.rgb = xyz[keep], inst[keep], d["color"][keep] / 255.0
        self.offset0, _ = offset_targets(self.xyz0, self.inst)
        self.ids = np.unique(self.inst[self.inst > 0])
        self.members = [np.flatnonzero(self.inst == i) for i in self.ids]
        self.table = np.flatnonzero(self.inst == 0)
        self.view(make_rng(0, str(path)), angle=0.0)

    def view(self, rng, angle=None):
        """Rotate the scene about z and draw fresh instance embeddings (augmentation)."""
        a = rng.uniform(0, 2 * np.pi) if angle is None else angle
        rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        self.xyz = self.xyz0 @ rot.T
        emb = rng.normal(0, 1, (self.inst.max() + 1, 4))
        raw = np.concatenate([self.rgb, (self.offset0 @ rot.T) * 10, emb[self.inst]], 1)
        feat = raw @ self.projection + rng.normal(0, 0.05, (len(raw), FEAT_DIM))
        self.feat = torch.from_numpy(feat.astype(np.float32))
        self.coord = torch.from_numpy(self.xyz.astype(np.float32))
        self.centres = np.array([self.xyz[m].mean(0) for m in self.members])

    def draw(self, rng, k):
        parts = []
        for _ in range(k):
            j = int(rng.integers(len(self.ids)))
            m, c, kind = self.members[j], self.centres[j], int(rng.integers(4))
            if kind == 0:  # the instance
                parts.append(m)
            elif kind == 1:  # a random share of it, cut by a plane
                n = rng.normal(size=3)
                proj = (self.xyz[m] - c) @ (n / np.linalg.norm(n))
                parts.append(np.sort(m[proj >= np.quantile(proj, 1 - rng.uniform(0.1, 0.95))]))
            elif kind == 2:  # merged with one of its two nearest instances
                dist = np.linalg.norm(self.centres - c, axis=1)
                dist[j] = np.inf
                parts.append(np.union1d(m, self.members[np.argsort(dist)[int(rng.integers(2))]]))
            else:  # grown into the table
                r = rng.uniform(0.01, 0.05)
                parts.append(np.union1d(m, self.table[np.linalg.norm(self.xyz[self.table] - c, axis=1) < r]))
        sizes = [len(p) for p in parts]
        return Proposals(
            len(self.xyz), np.concatenate(parts), np.r_[0, np.cumsum(sizes)], np.zeros(k, np.int64)
        )


def train_scorenet(train, steps, seed=0, lr=1e-2):
    torch.set_num_threads(1)
    net = ScoreNet(FEAT_DIM, ScoreNetConfig(max_points_per_proposal=128), seed=seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    rng = make_rng(seed, "train")
    losses = []
    for step in range(steps):
        scene = train[step % len(train)]
        if step % 10 == 0:
            scene.view(rng)
        out = scorenet_loss(net, scene.feat, scene.coord, scene.draw(rng, 32), scene.inst, rng)
        opt.zero_grad()
        out.loss.backward()
        opt.step()
        losses.append(float(out.loss.detach()))
    return net, losses


def held_out(net, scene, proposals):
    with torch.no_grad():
        out = scorenet_loss(net, scene.feat, scene.coord, proposals, scene.inst, make_rng(4, "eval"))
    s = out.scores.numpy()
    hi, lo = s[out.iou >= 0.75], s[out.iou < 0.5]
    auc = mannwhitneyu(hi, lo).statistic / (len(hi) * len(lo))
    return out, float(auc), float(spearmanr(s, out.iou).statistic)


# ------------------------------------------------------------------------------------------ units


def small_case(seed=0, n=400, k=12):
    rng = np.random.default_rng(seed)
    gt = rng.integers(-1, 6, n)  # -1 ignore, 0 background, 1..5 instances
    parts = [np.sort(rng.choice(n, int(rng.integers(1, 120)), replace=False)) for _ in range(k)]
    sizes = [len(p) for p in parts]
    props = Proposals(n, np.concatenate(parts), np.r_[0, np.cumsum(sizes)], np.zeros(k, np.int64))
    return rng, gt, props


def test_best_gt_iou_matches_dense_masks():
    _, gt, props = small_case()
    iou, best = best_gt_iou(props, gt)
    masks = props.masks()
    for k in range(len(props)):
        p = masks[k] & (gt >= 0)  # ignore points belong to neither side
        ious = [((p & (gt == g)).sum() / (p | (gt == g)).sum()) for g in range(1, 6)]
        assert iou[k] == pytest.approx(max(ious))
        assert best[k] == (1 + int(np.argmax(ious)) if max(ious) > 0 else 0)


def test_soft_target_is_pointgroups():
    iou = np.array([0.0, 0.1, 0.25, 0.5, 0.6, 0.75, 0.9, 1.0])
    assert soft_iou_target(iou).tolist() == pytest.approx([0, 0, 0, 0.5, 0.7, 1, 1, 1])
    assert soft_iou_target(torch.tensor(iou)).tolist() == pytest.approx(soft_iou_target(iou).tolist())


def test_scores_are_invariant_to_point_order_and_batching():
    rng, gt, props = small_case(1)
    n = props.num_points
    feat = torch.from_numpy(rng.normal(size=(n, 7)).astype(np.float32))
    coord = torch.from_numpy(rng.uniform(-0.2, 0.2, (n, 3)).astype(np.float32))
    net = ScoreNet(7, seed=3)
    with torch.no_grad():
        together = net(feat, coord, props)
        alone = torch.cat([net(feat, coord, props.select([k])) for k in range(len(props))])
        perm = rng.permutation(n)  # new point order: point perm[j] becomes point j
        inv = np.argsort(perm)
        moved = Proposals(n, inv[props.indices], props.offsets, props.classes)
        sorted_moved = Proposals.concat(
            [Proposals(n, np.sort(moved.members(k)), [0, props.sizes[k]], [0]) for k in range(len(props))]
        )
        permuted = net(feat[perm], coord[perm], sorted_moved)
    assert torch.all((together > 0) & (together < 1))
    assert torch.allclose(together, alone, atol=1e-6)
    assert torch.allclose(together, permuted, atol=1e-5)
    # the weights come from the seed alone
    assert torch.equal(ScoreNet(7, seed=3)(feat, coord, props).detach(), together)


def test_loss_gradients_reach_the_features_and_subsampling_is_bounded():
    rng, gt, props = small_case(2)
    n = props.num_points
    feat = torch.randn(n, 5, generator=torch.Generator().manual_seed(0), requires_grad=True)
    coord = torch.zeros(n, 3)
    net = ScoreNet(5, ScoreNetConfig(max_points_per_proposal=20), seed=0)
    out = scorenet_loss(net, feat, coord, props, gt, make_rng(0, "sub"))
    out.loss.backward()
    assert feat.grad is not None and feat.grad.abs().sum() > 0
    assert out.target.tolist() == pytest.approx(soft_iou_target(best_gt_iou(props, gt)[0]).tolist())
    rows = subsample_rows(props, 20, make_rng(0, "rows"))
    per = np.bincount(props.owner[rows], minlength=len(props))
    assert np.array_equal(per, np.minimum(props.sizes, 20))
    assert np.array_equal(rows, subsample_rows(props, 20, make_rng(0, "rows")))
    with pytest.raises(ContractError, match=r"\(N, 5\)"):
        net(torch.zeros(n, 4), coord, props)


# ------------------------------------------------------------------------------------------ learning


def test_scorenet_learns_to_rank_held_out_proposals(tmp_path_factory):
    scenes = [FeatureScene(p) for p in crowd_files(tmp_path_factory, 3)]
    train, test = scenes[:2], scenes[2]
    proposals = test.draw(make_rng(3, "test"), 200)
    untrained = ScoreNet(FEAT_DIM, ScoreNetConfig(max_points_per_proposal=128), seed=0)
    before, auc0, _ = held_out(untrained, test, proposals)
    net, losses = train_scorenet(train, 400)
    after, auc, rho = held_out(net, test, proposals)
    assert np.mean(losses[-50:]) < 0.6 * np.mean(losses[:10])
    assert float(after.loss) < 0.7 * float(before.loss)
    # on an unseen scene, good proposals (IoU >= 0.75) outscore poor ones (IoU < 0.5)
    assert auc >= 0.8 > auc0
    assert rho > 0.25


@pytest.mark.slow
def test_scorenet_generalises_with_more_scenes(tmp_path_factory):
    scenes = [FeatureScene(p) for p in crowd_files(tmp_path_factory, 12)]
    train, test = scenes[:-1], scenes[-1]
    proposals = test.draw(make_rng(3, "test"), 200)
    net, _ = train_scorenet(train, 1500)
    out, auc, rho = held_out(net, test, proposals)
    const = np.abs(out.target - out.target.mean()).mean()
    assert auc >= 0.9 and rho >= 0.7
    assert np.abs(out.scores.numpy() - out.target).mean() < 0.5 * const
