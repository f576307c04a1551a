"""Class-agnostic instances from a learned model and the geometric baseline together.

The two fail in different places. The network splits large or thin objects and invents a few segments on
furniture; the geometry (`training.baselines.geometric`) cuts every object at the support plane (flat objects
and the bottoms of all of them), misses what stands outside the table's footprint and merges what touches.
Where both produce the same segment it is almost always an object. So, in one levelled cloud:

0. Bridges: geometric instances that the learned model's object points join through the support band (the
   bottom rows the geometry cuts away with the table; `training.baselines.geometric.bridge_instances`, from
   `bridge_floor` above the support) are one instance: the walls of a bowl or pot seen from above are often
   joined only there. `bridge_floor` 0 turns this off.
1. Masks: every instance of the learned SceneOutput with at least `min_points` points, and every instance of
   the geometric one.
2. Agreement: (learned, geometric) pairs whose point IoU is at least `agree_iou`, matched one to one in
   decreasing IoU (ties: the lower learned, then geometric instance).
3. Splits: a geometric mask left unpaired that two or more unpaired learned masks lie in (each with at
   least `split_inside` of its points in it) and cover (together at least `split_cover` of its points) is
   one segment to the geometry and several objects to the network's offsets (objects that touch): those
   learned masks replace it, each scored as agreement.
4. Candidates, scored so that agreement ranks first (AP's ranking):
   an agreed pair        -> the geometric mask filled with the learned mask's points that no geometric
                            instance holds (the bottom rows the geometry cuts at the support plane; the
                            geometry's cuts between its own segments stay), score 2/3 + size / 3;
   a split part          -> its learned mask, score 2/3 + size / 3;
   a geometric mask alone -> score size / 3;
   a learned mask alone   -> score `learned_alone` * size / 3 (the net's lone segments are more often
                            fragments of bowls and large objects than the geometry's);
   size = v / (v + 100) with v the mask's occupied `size_voxel` cells (the baseline's own size score).
5. Points: the candidates claim their points in decreasing score (ties: agreed pairs and split parts,
   then learned, then geometric masks, each in instance order). One that would keep fewer than
   `keep_share` of its points, or fewer than `min_points`, is dropped and claims nothing.

Output: a SceneOutput whose instances are numbered 1..K in decreasing score, with the `objects` label
map's raw ids: object (41) for every point of an instance, else the learned model's semantic label.
Deterministic: no random choice.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from toolkit.config import in_range, positive
from toolkit.errors import ConfigError, ContractError
from training.baselines.geometric import OBJECT_ID, GeometricSettings, bridge_instances, segment_geometric

#: `combine` value of a checkpoint's inference settings (and `tabletop segment --combine`).
GEOMETRIC = "geometric"
_GEOMETRIC_DEFAULTS = GeometricSettings()


@dataclass(frozen=True)
class ConsensusSettings:
    """Attributes:
    agree_iou: a learned and a geometric mask agree at this point IoU or more.
    keep_share: a candidate keeping less than this share of its points (others claimed them) is dropped.
    min_points: smallest learned mask and final instance, in points.
    size_voxel: cell (metres) of the size score's voxel count.
    learned_alone: factor on the score of a learned mask no geometric one agrees with.
    split_inside, split_cover: a geometric mask is split by learned masks with at least split_inside of their
        points in it that together cover at least split_cover of it.
    bridge_floor: learned object points higher than this (metres) above the support, up to the geometry's
        `plane_distance`, join the geometric instances they connect (step 0); 0 = no bridges.
    """

    agree_iou: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    keep_share: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    min_points: int = field(default=30, metadata=in_range(1, 10_000_000))
    size_voxel: float = field(default=0.005, metadata=positive())
    learned_alone: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    split_inside: float = field(default=0.8, metadata=in_range(0.0, 1.0))
    split_cover: float = field(default=0.7, metadata=in_range(0.0, 1.0))
    bridge_floor: float = field(default=0.004, metadata=in_range(0.0, 0.1))


def _intersections(a: np.ndarray, ka: int, b: np.ndarray, kb: int) -> np.ndarray:
    """(ka, kb) shared points of the instances 1..ka of labels a and 1..kb of labels b ((N,) int64, 0 = none)."""
    both = (a > 0) & (b > 0)
    inter = np.bincount(a[both] * (kb + 1) + b[both], minlength=(ka + 1) * (kb + 1)).reshape(ka + 1, kb + 1)
    return inter[1:, 1:]


def _iou(inter: np.ndarray, size_a: np.ndarray, size_b: np.ndarray) -> np.ndarray:
    """(ka, kb) IoU from shared points (ka, kb) and the masks' points (ka,), (kb,)."""
    return inter / np.maximum(size_a[:, None] + size_b[None, :] - inter, 1)


def _pair_iou(a: np.ndarray, ka: int, b: np.ndarray, kb: int) -> np.ndarray:
    """(ka, kb) point IoU of the instances 1..ka of labels a and 1..kb of labels b ((N,) int64, 0 = none)."""
    return _iou(_intersections(a, ka, b, kb), np.bincount(a, minlength=ka + 1)[1:], np.bincount(b, minlength=kb + 1)[1:])


def _splits(inter: np.ndarray, size_l: np.ndarray, size_g: np.ndarray, paired_l: set, paired_g: set,
            inside: float, cover: float) -> dict[int, list[int]]:
    """{unpaired geometric index: the unpaired learned indices that split it} (step 3 of the module docstring);
    inter (kl, kg) shared points, size_l / size_g the masks' points."""
    out: dict[int, list[int]] = {}
    for b in range(inter.shape[1]):
        if b in paired_g:
            continue
        parts = [a for a in range(inter.shape[0])
                 if a not in paired_l and size_l[a] > 0 and inter[a, b] >= inside * size_l[a]]
        if len(parts) >= 2 and inter[parts, b].sum() >= cover * size_g[b]:
            out[b] = parts
    return out


def _voxel_sizes(labels: np.ndarray, k: int, cell: np.ndarray) -> np.ndarray:
    """(k,) occupied cells of instances 1..k of labels ((N,) int64), cell: (N,) int64 cell id of each point."""
    on = labels > 0
    cells = int(cell.max(initial=0)) + 1
    pairs = np.unique(labels[on] * cells + cell[on])
    return np.bincount(pairs // cells, minlength=k + 1)[1:]


def _agreed_pairs(iou: np.ndarray, agree: float) -> list[tuple[int, int]]:
    """One-to-one (learned, geometric) index pairs with IoU >= agree, greedily in decreasing IoU."""
    if iou.size == 0:
        return []
    flat = np.argsort(-iou, axis=None, kind="stable")
    rows, cols = np.unravel_index(flat, iou.shape)
    used_r, used_c, pairs = set(), set(), []
    for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
        if iou[r, c] < agree:
            break
        if r in used_r or c in used_c:
            continue
        used_r.add(r)
        used_c.add(c)
        pairs.append((r, c))
    return pairs


def combine_instances(coord: np.ndarray, learned, geometric, settings: ConsensusSettings = ConsensusSettings(),
                      geometric_settings: GeometricSettings = _GEOMETRIC_DEFAULTS):
    """The consensus SceneOutput (module docstring) of two SceneOutputs of the same (N, 3) cloud (metres);
    `geometric` is segment_geometric's output with `geometric_settings`."""
    from training.inference.segment import SceneOutput

    s = settings
    xyz = np.asarray(coord, np.float64)
    n = len(xyz)
    li = np.asarray(learned.instance, np.int64)
    gi = np.asarray(geometric.instance, np.int64)
    if li.shape != (n,) or gi.shape != (n,):
        raise ContractError(f"combine_instances: instance labels {li.shape} and {gi.shape} must match the {n} points")
    if s.bridge_floor > 0:
        through = np.asarray(learned.semantic, np.int64) == OBJECT_ID
        geometric = bridge_instances(xyz, geometric, through, geometric_settings, s.bridge_floor)
        gi = np.asarray(geometric.instance, np.int64)
    kl, kg = len(learned.scores), len(geometric.scores)
    small = np.flatnonzero(np.bincount(li, minlength=kl + 1)[1:] < s.min_points) + 1
    li = np.where(np.isin(li, small), 0, li)
    keys = np.floor(xyz / s.size_voxel).astype(np.int64)
    _, cell = np.unique(keys, axis=0, return_inverse=True)
    cell = cell.ravel().astype(np.int64)
    size_l, size_g = _voxel_sizes(li, kl, cell), _voxel_sizes(gi, kg, cell)

    def size_score(v) -> float:
        return float(v) / (float(v) + 100.0)

    inter = _intersections(li, kl, gi, kg)
    points_l, points_g = np.bincount(li, minlength=kl + 1)[1:], np.bincount(gi, minlength=kg + 1)[1:]
    pairs = _agreed_pairs(_iou(inter, points_l, points_g), s.agree_iou)
    paired_l, paired_g = {a for a, _ in pairs}, {b for _, b in pairs}
    splits = _splits(inter, points_l, points_g, paired_l, paired_g, s.split_inside, s.split_cover)
    split_l = {a for parts in splits.values() for a in parts}
    # (score, rank among equal scores, mask)
    cands: list[tuple[float, int, np.ndarray]] = []
    for a, b in pairs:
        cands.append((2 / 3 + size_score(max(size_l[a], size_g[b])) / 3, 0, (gi == b + 1) | ((li == a + 1) & (gi == 0))))
    for a in sorted(split_l):
        cands.append((2 / 3 + size_score(size_l[a]) / 3, 0, li == a + 1))
    for a in range(kl):
        if a not in paired_l and a not in split_l and size_l[a] > 0:
            cands.append((s.learned_alone * size_score(size_l[a]) / 3, 1, li == a + 1))
    for b in range(kg):
        if b not in paired_g and b not in splits:
            cands.append((size_score(size_g[b]) / 3, 2, gi == b + 1))
    order = sorted(range(len(cands)), key=lambda i: (-cands[i][0], cands[i][1], i))
    instance = np.zeros(n, np.int64)
    scores: list[float] = []
    for i in order:
        score, _, mask = cands[i]
        free = mask & (instance == 0)
        kept = int(free.sum())
        if kept < s.min_points or kept < s.keep_share * int(mask.sum()):
            continue
        scores.append(score)
        instance[free] = len(scores)
    semantic = np.where(instance > 0, OBJECT_ID, np.asarray(learned.semantic, np.int64))
    return SceneOutput(semantic=semantic, instance=instance, scores=np.asarray(scores, np.float32),
                       classes=np.full(len(scores), OBJECT_ID, np.int64), num_voxels=learned.num_voxels)


@dataclass(frozen=True, eq=False)
class ConsensusSegmenter:
    """A learned class-agnostic Segmenter combined with the geometric baseline (module docstring), with
    `Segmenter.predict`'s signature. `label_map`, `voxel_size` and `instances` are the learned model's."""

    learned: object  # training.inference.segment.Segmenter
    geometric: GeometricSettings = GeometricSettings()
    settings: ConsensusSettings = ConsensusSettings()

    @property
    def label_map(self):
        return self.learned.label_map

    @property
    def voxel_size(self) -> float:
        return self.learned.voxel_size

    @property
    def instances(self):
        return self.learned.instances

    def forward_voxels(self, coord, color):
        return self.learned.forward_voxels(coord, color)

    def predict(self, coord: np.ndarray, color: np.ndarray):
        """Consensus instances of one levelled (N, 3) cloud (metres, z up); color (N, 3) 0-255."""
        learned = self.learned.predict(coord, color)
        return combine_instances(coord, learned, segment_geometric(coord, self.geometric), self.settings, self.geometric)


#: `tabletop segment --combine` values: `model` (what the checkpoint's inference settings say; none when they say
#: nothing), `geometric` (always combine), `none` (the learned instances alone).
COMBINE_CHOICES = ("model", GEOMETRIC, "none")


def with_combine(seg, combine: str = "model"):
    """`seg` (a Segmenter) as `--combine` asks: wrapped in a ConsensusSegmenter, or unchanged."""
    if combine not in COMBINE_CHOICES:
        raise ConfigError(f"--combine {combine!r}: expected one of {', '.join(COMBINE_CHOICES)}")
    mode = seg.inference.get("combine", "none") if combine == "model" else combine
    if mode not in (GEOMETRIC, "none"):
        raise ConfigError(f"the checkpoint's provenance.inference.combine is {mode!r}; expected geometric or none")
    if mode != GEOMETRIC:
        return seg
    from training.instances.pipeline import object_classes_of

    named = int(object_classes_of(seg.label_map).sum())
    if named != 1:
        raise ConfigError(f"--combine geometric is for class-agnostic models (one object class, as the `objects` "
                          f"label map); this model's label map {seg.label_map.name!r} has {named} object classes")
    return ConsensusSegmenter(seg)
