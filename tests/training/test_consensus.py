"""The consensus of a learned model and the geometric baseline (training/inference/consensus.py).

On a cloud whose answer is known by construction (floor, table top at 0.75 m, boxes on it; two of them
touching, which Euclidean clustering merges), with "learned" outputs written by hand to fail the way a
network does (one box split in two, one fragment on the floor, the touching boxes apart):
agreement ranks first and fills the baseline's mask with the net's points the baseline left out (not
those of another segment), the touching boxes come out apart (the net splits the baseline's one segment), a candidate whose points a better one took is dropped, and
the result beats both inputs on the ground truth. The IoU table agrees with a direct computation, and `with_combine` / a checkpoint's
inference record choose the combination (one clear error for a bad record).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import box_points

from toolkit.errors import ConfigError, ContractError
from training.baselines.geometric import OBJECT_ID, segment_geometric
from training.inference.consensus import (
    ConsensusSegmenter,
    ConsensusSettings,
    _pair_iou,
    combine_instances,
    with_combine,
)
from training.inference.segment import SceneOutput

TABLE = 0.75


@pytest.fixture(scope="module")
def cloud():
    """(xyz (N, 3) float32, ground-truth instance (N,): 1 box A, 2 and 3 touching boxes B and C, 4 box D)."""
    rng = np.random.default_rng(0)
    floor = np.c_[rng.uniform(-2, 2, (30000, 2)), rng.normal(0, 0.002, 30000)]
    table = np.c_[rng.uniform(-0.6, 0.6, (20000, 1)), rng.uniform(-0.4, 0.4, (20000, 1)),
                  TABLE + rng.normal(0, 0.002, 20000)]
    a = box_points(rng, 3000, [-0.3, 0.0, TABLE], np.array([0.1, 0.1, 0.12]))
    b = box_points(rng, 3000, [0.1, 0.0, TABLE], np.array([0.1, 0.1, 0.1]))
    c = box_points(rng, 3000, [0.2, 0.0, TABLE], np.array([0.1, 0.1, 0.06]))  # touches b
    d = box_points(rng, 3000, [0.3, 0.3, TABLE], np.array([0.06, 0.06, 0.2]))
    xyz = np.concatenate([floor, table, a, b, c, d]).astype(np.float32)
    gt = np.concatenate([np.zeros(len(floor) + len(table)), np.full(len(a), 1), np.full(len(b), 2),
                         np.full(len(c), 3), np.full(len(d), 4)]).astype(np.int64)
    return xyz, gt


def _learned(xyz, gt):
    """A network's typical output: A whole (with its bottom rows), B and C apart, D split at mid-height,
    a fragment on the floor."""
    inst = np.zeros(len(gt), np.int64)
    inst[gt == 1] = 1
    inst[gt == 2] = 2
    inst[gt == 3] = 3
    d = gt == 4
    inst[d & (xyz[:, 2] < TABLE + 0.1)] = 4
    inst[d & (xyz[:, 2] >= TABLE + 0.1)] = 5
    inst[np.flatnonzero(gt == 0)[:400]] = 6  # 400 floor points
    scores = np.full(6, 0.9, np.float32)
    return SceneOutput(semantic=np.where(inst > 0, OBJECT_ID, 1), instance=inst, scores=scores,
                       classes=np.full(6, OBJECT_ID), num_voxels=len(gt))


def _ious(pred, gt):
    """{gt instance: best IoU of a predicted instance}."""
    out = {}
    for g in range(1, gt.max() + 1):
        m = gt == g
        out[g] = max((np.sum(m & (pred == p)) / np.sum(m | (pred == p)) for p in range(1, pred.max() + 1)), default=0.0)
    return out


def test_agreement_ranks_first_and_the_combination_beats_both_inputs(cloud):
    xyz, gt = cloud
    learned = _learned(xyz, gt)
    geometric = segment_geometric(xyz)
    geo = _ious(geometric.instance, gt)
    assert geo[1] > 0.9 and geo[4] > 0.9 and min(geo[2], geo[3]) < 0.8  # the baseline merges B and C
    out = combine_instances(xyz, learned, geometric)
    ious = _ious(out.instance, gt)
    assert all(v > 0.9 for v in ious.values()), ious  # A, B, C and D each found whole
    # scores fall with the instance number: A and D (agreed with the baseline) and B and C (the baseline's one
    # segment, split by the net) rank in the agreement band, the net's lone floor fragment last, below it
    assert np.all(np.diff(out.scores) <= 0)
    assert out.instance.max() == 5 and np.all(out.scores[:4] > 2 / 3) and out.scores[4] < 1 / 3
    assert np.array_equal(out.instance == 5, learned.instance == 6)
    # A's instance is the baseline's A filled with the net's A where the baseline has no instance: its bottom
    # rows (below the baseline's plane band) included
    geo_a = int(np.bincount(geometric.instance[gt == 1]).argmax())
    a = out.instance == int(np.bincount(out.instance[gt == 1]).argmax())
    assert np.array_equal(a, (geometric.instance == geo_a) | ((learned.instance == 1) & (geometric.instance == 0)))
    assert not np.all(geometric.instance[gt == 1] == geo_a)  # which the baseline alone cuts off
    # D's upper half agrees with the baseline's D; the lower half, most of its points taken, is dropped
    assert np.sum(out.instance[gt == 4] > 0) > 0.9 * np.sum(gt == 4)
    # instance points are objects; the others keep the net's semantic label
    off = out.instance == 0
    assert np.all(out.semantic[~off] == OBJECT_ID) and np.array_equal(out.semantic[off], learned.semantic[off])
    again = combine_instances(xyz, learned, geometric)
    assert np.array_equal(again.instance, out.instance) and np.array_equal(again.scores, out.scores)


def test_an_agreed_mask_does_not_take_another_segments_points(cloud):
    """The net's A also covers 300 points of D (a net merging a neighbour into an object): A still agrees with
    the baseline's A, and D keeps every point the baseline gave it."""
    xyz, gt = cloud
    learned = _learned(xyz, gt)
    inst = learned.instance.copy()
    inst[np.flatnonzero(gt == 4)[:300]] = 1
    greedy = SceneOutput(semantic=learned.semantic, instance=inst, scores=learned.scores, classes=learned.classes,
                         num_voxels=learned.num_voxels)
    geometric = segment_geometric(xyz)
    out = combine_instances(xyz, greedy, geometric)
    geo_d = geometric.instance == int(np.bincount(geometric.instance[gt == 4]).argmax())
    d = int(np.bincount(out.instance[geo_d]).argmax())
    assert d > 0 and np.all(out.instance[geo_d] == d)
    assert not np.any(out.instance[gt == 1] == d)


def test_a_lone_learned_mask_ranks_below_a_lone_geometric_one_of_its_size(cloud):
    xyz, gt = cloud
    geometric = segment_geometric(xyz)
    none = SceneOutput(semantic=np.ones(len(gt), np.int64), instance=np.zeros(len(gt), np.int64),
                       scores=np.zeros(0, np.float32), classes=np.zeros(0, np.int64), num_voxels=len(gt))
    alone_g = combine_instances(xyz, none, geometric)
    alone_l = combine_instances(xyz, geometric, SceneOutput(
        semantic=none.semantic, instance=none.instance, scores=none.scores, classes=none.classes, num_voxels=0))
    assert np.array_equal(alone_g.instance, alone_l.instance)  # the same masks, alone either way
    assert np.allclose(alone_l.scores, ConsensusSettings().learned_alone * alone_g.scores)
    assert np.all(alone_g.scores < 1 / 3)


def test_keep_share_drops_a_candidate_whose_points_were_taken(cloud):
    xyz, gt = cloud
    learned = _learned(xyz, gt)
    geometric = segment_geometric(xyz)
    strict = combine_instances(xyz, learned, geometric, ConsensusSettings(keep_share=1.0))
    loose = combine_instances(xyz, learned, geometric, ConsensusSettings(keep_share=0.0))
    assert loose.instance.max() > strict.instance.max()
    # with keep_share 0 the lower half of D (its points mostly taken by D's agreed instance) keeps what is left:
    # an instance inside the net's lower-half mask, of at least min_points points; ids stay 1..K in score order
    lower = learned.instance == 4
    kept = [k for k in range(1, loose.instance.max() + 1) if np.all(lower[loose.instance == k])]
    assert len(kept) == 1 and not any(np.all(lower[strict.instance == k]) for k in range(1, strict.instance.max() + 1))
    assert np.sum(loose.instance == kept[0]) >= ConsensusSettings().min_points
    assert np.array_equal(np.unique(loose.instance), np.arange(loose.instance.max() + 1))
    assert np.all(np.diff(loose.scores) <= 0)


def test_pair_iou_agrees_with_a_direct_computation():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 5, 3000)
    b = rng.integers(0, 4, 3000)
    table = _pair_iou(a, 4, b, 3)
    for i in range(1, 5):
        for j in range(1, 4):
            inter = np.sum((a == i) & (b == j))
            assert table[i - 1, j - 1] == pytest.approx(inter / np.sum((a == i) | (b == j)))


class _Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(1))


def test_with_combine_follows_the_checkpoint_record_unless_told():
    from dataclasses import replace

    from loaders.label_maps import get_label_map
    from training.inference.segment import Segmenter
    from training.models_zoo import label_map_spec

    objects_map = get_label_map(label_map_spec("training/configs/objects_map.yaml"))
    seg = Segmenter(_Net(), objects_map, 0.01, torch.device("cpu"))
    assert with_combine(seg) is seg and with_combine(seg, "none") is seg
    assert isinstance(with_combine(seg, "geometric"), ConsensusSegmenter)
    rec = replace(seg, inference={"combine": "geometric"})
    assert isinstance(with_combine(rec), ConsensusSegmenter) and with_combine(rec, "none") is rec
    with pytest.raises(ConfigError, match="provenance.inference.combine is 'both'"):
        with_combine(replace(seg, inference={"combine": "both"}))
    with pytest.raises(ConfigError, match="--combine 'all'"):
        with_combine(seg, "all")
    # a model that names classes keeps them: the combination would relabel every instance "object"
    named = replace(seg, label_map=get_label_map("toscene52"))
    assert with_combine(named) is named
    with pytest.raises(ConfigError, match="class-agnostic models .* has 52 object classes"):
        with_combine(named, "geometric")


def _pot_cloud():
    """Table top (TABLE) with a 'pot' seen from above: two walls 10 cm apart joined only by bottom rows
    4-12 mm above the table (which the baseline cuts with the table), and a box 20 cm away whose bottom rows
    also lie in that band. Returns (xyz, part): part 1, 2 the walls, 3 the pot's bottom rows, 4 the box,
    5 the box's bottom rows, 0 the table."""
    rng = np.random.default_rng(3)
    table = np.c_[rng.uniform(-0.5, 0.5, (20000, 2)), TABLE + rng.normal(0, 0.001, 20000)]

    def slab(n, x0, x1, y0, y1, z0, z1):
        return np.c_[rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), TABLE + rng.uniform(z0, z1, n)]

    left = slab(1500, -0.06, -0.05, -0.05, 0.05, 0.014, 0.08)
    right = slab(1500, 0.05, 0.06, -0.05, 0.05, 0.014, 0.08)
    bottom = slab(1500, -0.06, 0.06, -0.05, 0.05, 0.005, 0.011)
    box = slab(1500, 0.25, 0.30, -0.03, 0.03, 0.014, 0.06)
    box_bottom = slab(400, 0.25, 0.30, -0.03, 0.03, 0.005, 0.011)
    parts = [table, left, right, bottom, box, box_bottom]
    xyz = np.concatenate(parts).astype(np.float32)
    part = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)]).astype(np.int64)
    return xyz, part


def test_learned_object_points_in_the_support_band_bridge_the_walls_of_one_pot():
    """The baseline sees the pot's walls as two objects (their joining bottom rows are cut with the table);
    the learned model's object points there join them (bridge_instances), nothing else does: not the same
    rows when the net calls them background, and not the box, whose own bottom rows are 19 cm away."""
    from training.baselines.geometric import bridge_instances

    xyz, part = _pot_cloud()
    geo = segment_geometric(xyz)
    walls = [set(np.unique(geo.instance[part == p])) for p in (1, 2, 4)]
    assert all(len(w) == 1 and 0 not in w for w in walls) and len(set.union(*walls)) == 3
    # the bottom rows are cut with the table (but where they share a 5 mm voxel with a wall)
    assert set(np.unique(geo.instance[(part == 3) & (np.abs(xyz[:, 0]) < 0.045)])) == {0}

    net_sees = np.isin(part, [1, 2, 3, 4, 5])
    bridged = bridge_instances(xyz, geo, net_sees)
    assert len(bridged.scores) == 2
    pot = np.unique(bridged.instance[np.isin(part, [1, 2])])
    assert len(pot) == 1 and pot[0] == 1  # one instance, the larger, numbered first
    assert set(np.unique(bridged.instance[part == 4])) == {2}
    assert np.array_equal(bridged.instance > 0, geo.instance > 0)  # masks unchanged, band points not added
    assert bridged.scores[0] > bridged.scores[1]
    # the net calls the bottom rows background: nothing joins, the same output comes back
    assert bridge_instances(xyz, geo, np.isin(part, [1, 2, 4, 5])) is geo
    # half the bottom rows (a 5 cm gap in the middle): still apart
    half = net_sees & ~((part == 3) & (np.abs(xyz[:, 0]) < 0.025))
    assert len(bridge_instances(xyz, geo, half).scores) == 3
    with pytest.raises(ContractError, match="same N points"):
        bridge_instances(xyz, geo, net_sees[:-1])


def test_the_combination_bridges_a_pot_the_net_sees_whole():
    """A net that sees the pot as one object and the baseline's two walls: with bridges (the default) the
    combination returns the pot as one agreed instance holding both walls and its bottom rows; without
    (bridge_floor 0) the walls stay apart."""
    xyz, part = _pot_cloud()
    inst = np.where(np.isin(part, [1, 2, 3]), 1, np.where(np.isin(part, [4, 5]), 2, 0))
    learned = SceneOutput(semantic=np.where(inst > 0, OBJECT_ID, 1), instance=inst, scores=np.full(2, 0.9, np.float32),
                          classes=np.full(2, OBJECT_ID), num_voxels=len(xyz))
    geo = segment_geometric(xyz)
    out = combine_instances(xyz, learned, geo)
    pot = np.isin(part, [1, 2, 3])
    ids = np.unique(out.instance[pot])
    assert len(ids) == 1 and ids[0] > 0 and np.all(out.instance[pot] == ids[0]) and out.scores[ids[0] - 1] > 2 / 3
    apart = combine_instances(xyz, learned, geo, ConsensusSettings(bridge_floor=0.0))
    assert len(np.unique(apart.instance[np.isin(part, [1, 2])])) == 2
