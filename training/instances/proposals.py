"""Instance proposals and final instances: the typed objects passed between the instance stages.

A `Proposals` holds K candidate instances over the N points of one scene as sorted point-index lists
(CSR layout: `indices[offsets[k]:offsets[k + 1]]` are the points of proposal k). Proposals may
overlap (the dual-set clustering makes two proposals for most objects). An `InstanceResult` is the
final, non-overlapping answer: one instance id per point plus a class and a score per instance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from toolkit.conventions import BACKGROUND_INSTANCE
from toolkit.errors import ContractError

#: `Proposals.source` codes: which clustering made a proposal.
SOURCE_BOUNDARY = 0
SOURCE_ORIGINAL = 1
SOURCE_SHIFTED = 2
SOURCE_NAMES = {SOURCE_BOUNDARY: "boundary", SOURCE_ORIGINAL: "original", SOURCE_SHIFTED: "shifted"}


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Proposals:
    """K candidate instances over `num_points` points.

    Attributes:
        num_points: N, the number of points of the scene the indices refer to.
        indices: (M,) int64 point indices; no point twice within one proposal (ascending when made
            by `from_labels` or the clustering; nothing relies on the order).
        offsets: (K + 1,) int64, offsets[0] = 0, offsets[-1] = M.
        classes: (K,) int64 class of each proposal (a training index of the label map in use).
        scores: (K,) float32 confidence in [0, 1] (1.0 until something scores them).
        source: (K,) int8 which clustering made each proposal (SOURCE_* codes).
    """

    num_points: int
    indices: np.ndarray
    offsets: np.ndarray
    classes: np.ndarray
    scores: np.ndarray = field(default=None)  # type: ignore[assignment]
    source: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        idx = np.asarray(self.indices, np.int64).reshape(-1)
        off = np.asarray(self.offsets, np.int64).reshape(-1)
        cls = np.asarray(self.classes, np.int64).reshape(-1)
        k = len(off) - 1
        if k < 0 or off[0] != 0 or off[-1] != len(idx) or np.any(np.diff(off) < 0):
            raise ContractError(
                f"Proposals.offsets must rise from 0 to len(indices)={len(idx)}, got {off[:5]}..."
            )
        if len(cls) != k:
            raise ContractError(f"Proposals.classes has {len(cls)} entries for {k} proposals")
        if len(idx) and (idx.min() < 0 or idx.max() >= self.num_points):
            raise ContractError(f"Proposals.indices must lie in 0..{self.num_points - 1}")
        scores = (
            np.ones(k, np.float32) if self.scores is None else np.asarray(self.scores, np.float32).reshape(-1)
        )
        source = np.zeros(k, np.int8) if self.source is None else np.asarray(self.source, np.int8).reshape(-1)
        if len(scores) != k or len(source) != k:
            raise ContractError(
                f"Proposals.scores/source must have {k} entries, got {len(scores)}/{len(source)}"
            )
        object.__setattr__(self, "num_points", int(self.num_points))
        for name, value in (
            ("indices", idx),
            ("offsets", off),
            ("classes", cls),
            ("scores", scores),
            ("source", source),
        ):
            object.__setattr__(self, name, _readonly(value))

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def sizes(self) -> np.ndarray:
        """(K,) int64 point count of each proposal."""
        return np.diff(self.offsets)

    @property
    def owner(self) -> np.ndarray:
        """(M,) int64 proposal index of each entry of `indices`."""
        return np.repeat(np.arange(len(self), dtype=np.int64), self.sizes)

    def members(self, k: int) -> np.ndarray:
        """Point indices of proposal k (ascending int64)."""
        return self.indices[self.offsets[k] : self.offsets[k + 1]]

    def mask_matrix(self) -> sparse.csr_matrix:
        """(K, N) sparse 0/1 float64 membership matrix."""
        data = np.ones(len(self.indices), np.float64)
        return sparse.csr_matrix((data, self.indices, self.offsets), shape=(len(self), self.num_points))

    def masks(self) -> np.ndarray:
        """(K, N) dense bool masks (for small scenes and tests)."""
        out = np.zeros((len(self), self.num_points), bool)
        out[self.owner, self.indices] = True
        return out

    def with_scores(self, scores: np.ndarray) -> Proposals:
        return Proposals(self.num_points, self.indices, self.offsets, self.classes, scores, self.source)

    def select(self, keep: np.ndarray | Sequence[int]) -> Proposals:
        """The proposals at positions `keep` (int indices or a (K,) bool mask), in that order."""
        keep = np.asarray(keep)
        if keep.dtype == bool:
            keep = np.flatnonzero(keep)
        keep = keep.astype(np.int64)
        sizes = self.sizes[keep]
        off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        if len(keep):
            parts = [self.members(int(k)) for k in keep]
            idx = np.concatenate(parts)
        else:
            idx = np.zeros(0, np.int64)
        return Proposals(self.num_points, idx, off, self.classes[keep], self.scores[keep], self.source[keep])

    @staticmethod
    def empty(num_points: int) -> Proposals:
        return Proposals(num_points, np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros(0, np.int64))

    @staticmethod
    def from_labels(
        labels: np.ndarray, point_class: np.ndarray, source: int = SOURCE_BOUNDARY, min_points: int = 1
    ) -> Proposals:
        """One proposal per cluster label >= 0 (ascending label order) with at least `min_points` points.

        Args:
            labels: (N,) int cluster id per point, -1 = in no cluster.
            point_class: (N,) int class per point; a proposal takes the class of its points (the most
                frequent one, smallest on ties, if they differ).
        """
        labels = np.asarray(labels, np.int64).reshape(-1)
        point_class = np.asarray(point_class, np.int64).reshape(-1)
        n = len(labels)
        if len(point_class) != n:
            raise ContractError(f"point_class has {len(point_class)} entries for {n} labels")
        pts = np.flatnonzero(labels >= 0)
        if len(pts) == 0:
            return Proposals.empty(n)
        order = pts[np.argsort(labels[pts], kind="stable")]  # stable: indices stay ascending per label
        lab = labels[order]
        starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
        sizes = np.diff(np.r_[starts, len(order)])
        keep = sizes >= min_points
        cls_all = _majority(lab, point_class[order], starts)
        parts_idx = np.split(order, starts[1:])
        kept = [parts_idx[i] for i in np.flatnonzero(keep)]
        idx = np.concatenate(kept) if kept else np.zeros(0, np.int64)
        off = np.concatenate([[0], np.cumsum(sizes[keep])]).astype(np.int64)
        return Proposals(n, idx, off, cls_all[keep], None, np.full(int(keep.sum()), source, np.int8))

    @staticmethod
    def concat(parts: Sequence[Proposals]) -> Proposals:
        """All proposals of `parts` (same num_points) in order."""
        if not parts:
            raise ContractError("Proposals.concat needs at least one part")
        n = parts[0].num_points
        if any(p.num_points != n for p in parts):
            raise ContractError("Proposals.concat: parts refer to different point counts")
        sizes = np.concatenate([p.sizes for p in parts])
        return Proposals(
            n,
            np.concatenate([p.indices for p in parts]),
            np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
            np.concatenate([p.classes for p in parts]),
            np.concatenate([p.scores for p in parts]),
            np.concatenate([p.source for p in parts]),
        )


def _majority(lab: np.ndarray, cls: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Most frequent class per run of equal `lab` (runs begin at `starts`), smallest class on ties."""
    if len(lab) == 0:
        return np.zeros(0, np.int64)
    run = np.cumsum(np.r_[False, lab[1:] != lab[:-1]])
    uniq_cls, cls_idx = np.unique(cls, return_inverse=True)
    pair = run * len(uniq_cls) + cls_idx
    counts = np.bincount(pair, minlength=len(starts) * len(uniq_cls)).reshape(len(starts), len(uniq_cls))
    return uniq_cls[np.argmax(counts, axis=1)]  # argmax picks the first (smallest class) on ties


@dataclass(frozen=True, eq=False)
class InstanceResult:
    """Final instances of one scene.

    Attributes:
        instance: (N,) int64 per-point instance id: 0 (BACKGROUND_INSTANCE) = no instance, else 1..K.
        classes: (K,) int64 class of instance k + 1 (training index of the label map in use).
        scores: (K,) float32 confidence of instance k + 1.
    """

    instance: np.ndarray
    classes: np.ndarray
    scores: np.ndarray

    def __post_init__(self) -> None:
        inst = np.asarray(self.instance, np.int64).reshape(-1)
        cls = np.asarray(self.classes, np.int64).reshape(-1)
        sc = np.asarray(self.scores, np.float32).reshape(-1)
        if len(cls) != len(sc):
            raise ContractError(f"InstanceResult: {len(cls)} classes but {len(sc)} scores")
        if len(inst) and (inst.min() < BACKGROUND_INSTANCE or inst.max() > len(cls)):
            raise ContractError(f"InstanceResult.instance must lie in 0..{len(cls)}")
        for name, value in (("instance", inst), ("classes", cls), ("scores", sc)):
            object.__setattr__(self, name, _readonly(value))

    def __len__(self) -> int:
        return len(self.classes)

    @property
    def num_points(self) -> int:
        return len(self.instance)

    def point_class(self, fill: int = -1) -> np.ndarray:
        """(N,) int64 class of each point's instance, `fill` for points in no instance."""
        table = np.concatenate([[fill], self.classes]).astype(np.int64)
        return table[self.instance]
