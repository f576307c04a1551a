"""The geometric baseline (training.baselines.geometric) on clouds whose answer is known by construction.

A floor at z = 0, a table top at 0.75 m and boxes standing on it: the support is the table (not the larger
floor), the boxes are the instances, two boxes 3 cm apart are two instances and two touching boxes one
(what Euclidean clustering cannot split: the baseline's known limit), points off the table's footprint
(a shelf beside it) are no objects, and a rerun is identical.
"""

from __future__ import annotations

import numpy as np
from conftest import box_points

from training.baselines.geometric import GeometricSettings, segment_geometric, support_plane

TABLE = 0.75


def _scene(rng, gap: float):
    floor = np.c_[rng.uniform(-2, 2, (40000, 2)), rng.normal(0, 0.002, 40000)]
    table = np.c_[rng.uniform(-0.6, 0.6, (20000, 1)), rng.uniform(-0.4, 0.4, (20000, 1)), TABLE + rng.normal(0, 0.002, 20000)]
    a = box_points(rng, 3000, [-0.3, 0.0, TABLE], np.array([0.1, 0.1, 0.12]))
    b = box_points(rng, 3000, [-0.3 + 0.1 + gap, 0.0, TABLE], np.array([0.1, 0.1, 0.08]))
    c = box_points(rng, 3000, [0.3, 0.2, TABLE], np.array([0.06, 0.06, 0.2]))
    shelf = box_points(rng, 3000, [1.2, 0.0, 0.0], np.array([0.3, 0.3, 1.0]))  # beside the table, off its footprint
    xyz = np.concatenate([floor, table, a, b, c, shelf])
    label = np.concatenate([np.zeros(len(floor) + len(table)), np.full(len(a), 1), np.full(len(b), 2),
                            np.full(len(c), 3), np.zeros(len(shelf))]).astype(int)
    return xyz.astype(np.float32), label


def _best_iou(pred, gt, g):
    m = gt == g
    return max((np.sum(m & (pred == p)) / np.sum(m | (pred == p)) for p in range(1, pred.max() + 1)), default=0.0)


def test_separated_boxes_are_instances_and_the_table_is_the_support():
    rng = np.random.default_rng(0)
    xyz, gt = _scene(rng, gap=0.03)
    s = GeometricSettings()
    first = np.unique(np.floor(xyz / s.voxel).astype(np.int64), axis=0, return_index=True)[1]
    assert abs(support_plane(xyz[first, 2].astype(np.float64), s) - TABLE) < 0.003
    out = segment_geometric(xyz)
    assert len(out.scores) == 3 and out.instance.max() == 3
    assert all(_best_iou(out.instance, gt, g) > 0.8 for g in (1, 2, 3))  # the bottom plane_distance of each box goes with the table
    assert not out.instance[gt == 0].any() or np.mean(out.instance[gt == 0] > 0) < 0.01
    assert set(np.unique(out.semantic)) == {1, 41} and np.array_equal(out.semantic == 41, out.instance > 0)
    again = segment_geometric(xyz)
    assert np.array_equal(again.instance, out.instance) and np.array_equal(again.scores, out.scores)


def test_touching_boxes_merge():
    rng = np.random.default_rng(1)
    xyz, gt = _scene(rng, gap=0.0)
    out = segment_geometric(xyz)
    ids = set(np.unique(out.instance[(gt == 1) | (gt == 2)])) - {0}
    assert len(out.scores) == 2 and len(ids) == 1 and _best_iou(out.instance, gt, 3) > 0.8


def test_table_alone_is_the_support():
    rng = np.random.default_rng(2)
    xyz, gt = _scene(rng, gap=0.03)
    keep = xyz[:, 2] > 0.5  # no floor, no shelf bottom: the table top is the lowest surface
    out = segment_geometric(xyz[keep])
    assert len(out.scores) == 3 and all(_best_iou(out.instance, gt[keep], g) > 0.8 for g in (1, 2, 3))  # the bottom plane_distance of each box goes with the table
