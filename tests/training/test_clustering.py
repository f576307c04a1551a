"""Clustering, NMS and the instance pipeline: AP on generated crowd scenes, graph exactness, invariants."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import cdist

from loaders.label_maps import builtin_map
from scene_gen.dataset.config import resolve_generate_config
from scene_gen.dataset.runner import generate_dataset
from toolkit.config import config_from_dict
from toolkit.errors import ConfigError, ContractError
from toolkit.seeding import make_rng
from training.evaluation import csr_from_instance_labels, evaluate_instances, match_scene
from training.instances import (
    ClusterConfig,
    InstanceConfig,
    Proposals,
    assign_points,
    cluster_boundary,
    cluster_points,
    cluster_radius,
    mask_iou_matrix,
    mask_nms,
    object_classes_of,
    offset_targets,
    segment_instances,
)
from training.instances.graph import radius_components
from training.instances.pipeline import proposals_for_objects
from training.instances.proposals import SOURCE_ORIGINAL, SOURCE_SHIFTED

CROWD = (
    "sensor.width=424",
    "sensor.height=240",
    "sensor.num_views=6",
    "physics.collision=convex",
    "split.val_every=0",
    "output.write_gt_meshes=false",
)
LABEL_MAP = builtin_map("toscene52", background="class")  # 52 tabletop classes + "background" (index 52)
OBJECTS = object_classes_of(LABEL_MAP)


def crowd_files(tmp_path_factory, count: int, seed: int = 7):
    """`count` generated crowd scenes (shared by the instance test modules: a rerun resumes)."""
    root = tmp_path_factory.getbasetemp() / f"crowd_instances_{seed}_{count}"
    cfg = resolve_generate_config("crowd", None, CROWD)
    generate_dataset(root, count, seed=seed, cfg=cfg, preset="crowd", progress=False)
    return sorted((root / "TO-crowd" / "train").glob("id*.npz"))


def scene_ap(files, sigma: float, cfg: InstanceConfig | None = None):
    """AP of the pipeline run on ground-truth semantics and (noisy) ground-truth offsets."""
    cfg = InstanceConfig() if cfg is None else cfg
    matches, seconds = [], 0.0
    for f in files:
        d = np.load(f)
        xyz, sem, inst = d["xyz"], d["semantic_label"].astype(np.int64), d["instance_label"].astype(np.int64)
        offset, _ = offset_targets(xyz, inst)
        if sigma > 0:
            offset = offset + make_rng(0, "noise", f.name).normal(0.0, sigma, offset.shape)
        seg = LABEL_MAP.encode(sem)
        seg[seg < 0] = 52  # unannotated points: background
        t = time.perf_counter()
        res = segment_instances(xyz, seg, offset, OBJECTS, cfg=cfg)
        seconds += time.perf_counter() - t
        idx, off = csr_from_instance_labels(res.instance, len(res))
        matches.append(
            match_scene(sem, inst, idx, off, LABEL_MAP.decode(res.classes), res.scores, name=f.name)
        )
    return evaluate_instances(matches), seconds


@pytest.fixture(scope="module")
def crowd3(tmp_path_factory):
    return crowd_files(tmp_path_factory, 3)


# -------------------------------------------------------------------------------- AP on crowd scenes


def test_gt_semantics_and_offsets_give_near_perfect_ap(crowd3):
    report, _ = scene_ap(crowd3, 0.0)
    assert sum(d["num_gt"] for d in report.per_class.values()) >= 25
    assert report.ap50 >= 0.98 and report.ap >= 0.95


def test_noisy_offsets_keep_ap50_above_090(crowd3):
    report, _ = scene_ap(crowd3, 0.01)  # Gaussian, sigma 1 cm per axis
    assert report.ap50 >= 0.9


def test_instance_settings_scale_with_the_voxel_size(crowd3):
    """A 1 cm model clusters its voxels with lengths x2.5 and sizes / 6.25; on ground truth voxelised at 1 cm
    (and mapped back to every point) that gives AP50 >= 0.99 (the 4 mm defaults lose the small objects:
    0.98 on these scenes); at 4 mm or finer the settings are the defaults."""
    from loaders.torch.transforms import GridSample
    from training.instances.pipeline import instance_config_for

    assert instance_config_for(0.004) == InstanceConfig() and instance_config_for(0.002) == InstanceConfig()
    cfg = instance_config_for(0.01)
    assert np.isclose(cfg.clustering.original_radius, 2.5 * ClusterConfig().original_radius)
    assert cfg.min_points == 8 and cfg.clustering.min_points == 8
    matches = []
    for f in crowd3:
        d = np.load(f)
        xyz, sem, inst = d["xyz"], d["semantic_label"].astype(np.int64), d["instance_label"].astype(np.int64)
        vox = GridSample(0.01, return_inverse=True, random_point=False)(
            {"coord": xyz, "segment_raw": sem, "instance": inst}, None)
        vs, vi = vox["segment_raw"].astype(np.int64), vox["instance"].astype(np.int64)
        offset, _ = offset_targets(vox["coord"].astype(np.float64), vi)
        seg = LABEL_MAP.encode(vs)
        seg[seg < 0] = 52
        res = segment_instances(vox["coord"], seg, offset, OBJECTS, cfg=cfg)
        full = res.instance[vox["inverse"]]
        idx, off = csr_from_instance_labels(full, len(res))
        matches.append(match_scene(sem, inst, idx, off, LABEL_MAP.decode(res.classes), res.scores, name=f.name))
    assert evaluate_instances(matches).ap50 >= 0.99


def test_dual_set_shifted_proposals_are_the_instances(crowd3):
    """PointGroup's shifted set alone recovers the instances; the original set is there too."""
    d = np.load(crowd3[0])
    xyz, sem, inst = d["xyz"], d["semantic_label"].astype(np.int64), d["instance_label"].astype(np.int64)
    offset, _ = offset_targets(xyz, inst)
    seg = LABEL_MAP.encode(sem)
    seg[seg < 0] = 52
    props = proposals_for_objects(xyz, seg, offset, OBJECTS, ClusterConfig(method="dual"))
    assert set(np.unique(props.source).tolist()) == {SOURCE_ORIGINAL, SOURCE_SHIFTED}
    shifted = props.select(props.source == SOURCE_SHIFTED)
    m = match_scene(
        sem, inst, shifted.indices, shifted.offsets, LABEL_MAP.decode(shifted.classes), np.ones(len(shifted))
    )
    assert evaluate_instances([m]).ap50 >= 0.98


@pytest.mark.slow
def test_ap_on_more_crowd_scenes(tmp_path_factory):
    files = crowd_files(tmp_path_factory, 12)
    exact, _ = scene_ap(files, 0.0)
    noisy, _ = scene_ap(files, 0.01)
    assert exact.ap50 >= 0.98 and noisy.ap50 >= 0.9


# -------------------------------------------------------------------------------- synthetic geometry


def cube_points(centre, size=0.05, step=0.004):
    g = np.arange(-size / 2, size / 2 + 1e-9, step)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    surface = np.abs(pts).max(axis=1) > size / 2 - step / 2
    return pts[surface] + np.asarray(centre)


def two_touching_cubes():
    """Two 5 cm cube surfaces sampled every 4 mm whose facing sides are one point spacing apart."""
    a = cube_points([0, 0, 0])
    b = cube_points([a[:, 0].max() + 0.004 + 0.025, 0, 0])
    xyz = np.concatenate([a, b])
    inst = np.r_[np.full(len(a), 1), np.full(len(b), 2)]
    return xyz, inst


def same_partition(a, b):
    """Whether two label arrays (-1 = none) describe the same clusters."""
    if not np.array_equal(a < 0, b < 0):
        return False
    pairs = np.unique(np.stack([a[a >= 0], b[b >= 0]], 1), axis=0)
    return len(pairs) == len(np.unique(a[a >= 0])) == len(np.unique(b[b >= 0]))


def test_offsets_separate_touching_objects_of_one_class():
    xyz, inst = two_touching_cubes()
    cls = np.full(len(xyz), 5)
    offset, _ = offset_targets(xyz, inst)
    labels = cluster_boundary(xyz, cls, offset)
    assert same_partition(labels, inst - 1)
    # without offsets the objects touch: PointGroup's original-coordinate BFS joins them
    assert len(np.unique(cluster_radius(xyz, cls, 0.006, 10))) == 1


def test_classes_never_mix_and_small_clusters_are_dropped():
    rng = np.random.default_rng(0)
    xyz = rng.normal(0, 0.02, (3000, 3))
    cls = rng.integers(0, 2, 3000)  # two classes interleaved in one blob
    offset = -xyz  # everything shifted onto one point
    labels = cluster_boundary(xyz, cls, offset, ClusterConfig(min_points=10))
    assert same_partition(labels, cls)
    tiny = np.r_[cls, np.full(5, 7)]
    xyz_t = np.r_[xyz, np.full((5, 3), 1.0)]
    labels_t = cluster_boundary(xyz_t, tiny, np.r_[offset, np.zeros((5, 3))], ClusterConfig(min_points=10))
    assert np.all(labels_t[-5:] == -1) and same_partition(labels_t[:-5], cls)


def test_boundary_distance_adapts_and_is_clamped():
    xyz, inst = two_touching_cubes()
    offset, _ = offset_targets(xyz, inst)
    cfg = ClusterConfig()
    _, info = cluster_boundary(xyz, np.zeros(len(xyz), np.int64), offset, cfg, return_info=True)
    assert info.tau == (cfg.radius_min,)  # collapsed instances: the smallest boundary distance
    noisy = offset + np.random.default_rng(1).normal(0, 0.01, offset.shape)
    _, info_n = cluster_boundary(xyz, np.zeros(len(xyz), np.int64), noisy, cfg, return_info=True)
    assert cfg.radius_min < info_n.tau[0] <= cfg.radius_max  # spread-out shifted points: a wider boundary


def test_radius_graph_components_match_brute_force():
    rng = np.random.default_rng(2)
    lattice = np.stack(np.meshgrid(*[np.arange(12)] * 3, indexing="ij"), -1).reshape(-1, 3) * 0.01
    for trial in range(3):
        pts = lattice[rng.random(len(lattice)) < 0.3]
        group = rng.integers(0, 2, len(pts))
        labels = radius_components(pts, group, 0.015, max_neighbours=32)
        adj = (cdist(pts, pts) <= 0.015) & (group[:, None] == group[None, :])
        _, brute = connected_components(adj, directed=False)
        assert same_partition(labels, brute), trial


def test_clustering_is_deterministic_and_order_equivariant():
    xyz, inst = two_touching_cubes()
    rng = np.random.default_rng(3)
    offset, _ = offset_targets(xyz, inst)
    offset = offset + rng.normal(0, 0.01, offset.shape)
    cls = np.full(len(xyz), 3)
    a = cluster_boundary(xyz, cls, offset)
    assert np.array_equal(a, cluster_boundary(xyz, cls, offset))
    perm = rng.permutation(len(xyz))
    b = cluster_boundary(xyz[perm], cls[perm], offset[perm])
    assert same_partition(a[perm], b)
    props = cluster_points(xyz, cls, offset)
    assert np.all(np.diff(props.members(0)) > 0) and props.classes.tolist() == [3] * len(props)


def test_collapsed_points_cost_no_quadratic_memory_or_time():
    rng = np.random.default_rng(4)
    centres = rng.uniform(-0.5, 0.5, (30, 3))
    inst = rng.integers(0, 30, 60_000)
    xyz = centres[inst] + rng.normal(0, 0.02, (60_000, 3))
    offset = centres[inst] - xyz  # exact offsets: 2000 points per centre collapse onto it
    t = time.perf_counter()
    labels = cluster_boundary(xyz, np.zeros(60_000, np.int64), offset)
    assert time.perf_counter() - t < 2.0
    assert same_partition(labels, inst)


def test_bad_inputs_and_config():
    with pytest.raises(ContractError, match="offset"):
        cluster_points(np.zeros((5, 3)), np.zeros(5), np.zeros((4, 3)))
    with pytest.raises(ContractError, match="coord"):
        cluster_points(np.zeros((5, 2)), np.zeros(5), None)
    with pytest.raises(ConfigError, match="radius_min"):
        config_from_dict(ClusterConfig, {"radius_min": 0.05, "radius_max": 0.01})
    with pytest.raises(ConfigError, match="method"):
        config_from_dict(ClusterConfig, {"method": "kmeans"})


# -------------------------------------------------------------------------------- NMS + assignment


def proposals(n, masks, scores, classes=None):
    sizes = [len(m) for m in masks]
    classes = [0] * len(masks) if classes is None else classes
    return Proposals(n, np.concatenate(masks), np.r_[0, np.cumsum(sizes)], classes, scores)


def test_mask_iou_matrix_matches_dense():
    rng = np.random.default_rng(5)
    masks = [np.sort(rng.choice(300, int(rng.integers(1, 150)), replace=False)) for _ in range(9)]
    p = proposals(300, masks, np.ones(9))
    dense = p.masks()
    inter = dense.astype(int) @ dense.T.astype(int)
    union = dense.sum(1)[:, None] + dense.sum(1)[None, :] - inter
    assert np.allclose(mask_iou_matrix(p), inter / union)


def test_greedy_nms_hand_case():
    a, b, c = np.arange(0, 100), np.arange(50, 150), np.arange(200, 260)  # IoU(a, b) = 50 / 150
    p = proposals(300, [b, a, c], [0.8, 0.9, 0.1])
    assert mask_nms(p, 0.3).tolist() == [1, 2]  # a (best) suppresses b; c is disjoint
    assert mask_nms(p, 0.5).tolist() == [1, 0, 2]  # IoU 1/3 is below this threshold
    assert mask_nms(p, 0.3, score_threshold=0.5).tolist() == [1]
    assert mask_nms(p, 0.3, min_points=70).tolist() == [1]
    tie = proposals(300, [b, a], [0.5, 0.5])
    assert mask_nms(tie, 0.3).tolist() == [0]  # equal scores: input order


def test_assign_points_gives_shared_points_to_the_better_instance():
    a, b, c = np.arange(0, 100), np.arange(80, 150), np.arange(90, 95)
    p = proposals(200, [a, b, c], [0.6, 0.9, 0.3], classes=[4, 7, 9])
    res = assign_points(p, mask_nms(p, 0.9))  # keep all: order b, a, c
    assert res.classes.tolist() == [7, 4] and res.scores.tolist() == pytest.approx([0.9, 0.6])
    assert np.all(res.instance[80:150] == 1) and np.all(res.instance[0:80] == 2)
    assert np.all(res.instance[150:] == 0)  # c lost all its points to b and is dropped
    assert res.point_class().tolist()[:1] == [4]


def test_from_labels_majority_class_and_select():
    labels = np.array([1, 1, 1, -1, 0, 0, 2])
    cls = np.array([3, 3, 5, 9, 2, 2, 8])
    p = Proposals.from_labels(labels, cls, min_points=2)
    assert p.classes.tolist() == [2, 3] and p.members(1).tolist() == [0, 1, 2]
    s = p.select([1])
    assert len(s) == 1 and s.members(0).tolist() == [0, 1, 2]
    both = Proposals.concat([p, s])
    assert both.sizes.tolist() == [2, 3, 3]


def test_class_agnostic_clustering_keeps_an_object_whole_across_a_class_split(crowd3):
    """An object whose points the network splits over two classes is two clusters per class, one when
    clustering ignores classes; the cluster then takes its majority class."""
    from training.instances.pipeline import majority_classes

    d = np.load(crowd3[0])
    xyz, sem, inst = d["xyz"], d["semantic_label"].astype(np.int64), d["instance_label"].astype(np.int64)
    offset, _ = offset_targets(xyz, inst)
    seg = LABEL_MAP.encode(sem)
    seg[seg < 0] = 52
    target = int(np.bincount(inst[inst > 0]).argmax())  # the largest object
    pts = np.flatnonzero(inst == target)
    wrong = (int(seg[pts[0]]) + 1) % 52
    split = seg.copy()
    split[pts[: len(pts) // 3]] = wrong  # a third of it predicted as another tabletop class
    for agnostic, pieces in ((False, 2), (True, 1)):
        cfg = ClusterConfig(class_agnostic=agnostic)
        props = proposals_for_objects(xyz, split, offset, OBJECTS, cfg)
        covering = [j for j in range(len(props)) if np.isin(props.indices[props.offsets[j]:props.offsets[j + 1]], pts).mean() > 0.9]
        assert len(covering) == pieces, (agnostic, len(covering))
        if agnostic:
            assert props.classes[covering[0]] == seg[pts[-1]]  # the majority (two thirds) class
    assert majority_classes(np.array([0, 1, 2, 3, 4]), np.array([0, 3, 5]), np.array([7, 7, 2, 5, 5])).tolist() == [7, 5]
    assert majority_classes(np.array([0, 1]), np.array([0, 2]), np.array([3, 1])).tolist() == [1]
