"""The prediction file format read by `tabletop evaluate` and written by `tabletop segment`.

One file per scene, `<scene>.npz` (the scene's name: the stem of its TO-Scene file or the name of its
Pointcept folder, e.g. `id7.npz`), holding one entry per point of the scene at full resolution, in
the scene's point order:

    version   ()   int32   2 (files without it are version 1: the same keys, minus the two index keys)
    semantic  (N,) int32   predicted raw TO-Scene id per point (tabletop 41-93, NYU40 1-40 for
                           background classes, 0 for "no prediction"); raw ids, never training
                           indices, so files do not depend on the label map a model used
    scores    (K,) float32 confidence of instance k at position k - 1 (finite)
    classes   (K,) int32   raw class id of instance k at position k - 1

and the instances in one of two forms (never both):

    instance          (N,) int32    per point: 0 = none, k = instance k (1..K); instances cannot overlap
    instance_indices  (M,) int32    overlapping masks, as ScanNet's benchmark format allows: the points
    instance_offsets  (K+1,) int64  of instance k are instance_indices[offsets[k-1]:offsets[k]]
                                    (offsets start at 0, never decrease, end at M; indices in 0..N-1,
                                    no point twice within one instance; a point may be in several)

`scores` and `classes` come with either form; without any of them the file is semantic-only.
Version-1 files (no `version` key, per-point `instance` only) read as before. Files are written
atomically with fixed bytes for fixed content (`toolkit.io.write_npz_atomic`).
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toolkit.errors import FormatError
from toolkit.io import write_npz_atomic

FORMAT_VERSION = 2
PREDICTION_KEYS = ("version", "semantic", "instance", "instance_indices", "instance_offsets", "scores", "classes")
INSTANCE_KEYS = ("instance", "scores", "classes")
MASK_KEYS = ("instance_indices", "instance_offsets", "scores", "classes")


@dataclass(frozen=True, eq=False)
class ScenePrediction:
    """One scene's predictions (see the module docstring for meanings).

    Attributes:
        semantic: (N,) int64 raw ids.
        instance: (N,) int64 per-point instance ids, or None (semantic-only, or given as masks).
        scores: (K,) float64 or None.
        classes: (K,) int64 or None.
        instance_indices, instance_offsets: (M,) / (K+1,) int64 CSR masks, or None (see `masks`).
        version: the file's format version (1 or 2).
    """

    semantic: np.ndarray
    instance: np.ndarray | None = None
    scores: np.ndarray | None = None
    classes: np.ndarray | None = None
    instance_indices: np.ndarray | None = None
    instance_offsets: np.ndarray | None = None
    version: int = FORMAT_VERSION

    @property
    def has_instances(self) -> bool:
        return self.scores is not None

    @property
    def overlapping(self) -> bool:
        """True when the instances were given as masks (which may overlap)."""
        return self.instance_offsets is not None

    def masks(self) -> tuple[np.ndarray, np.ndarray]:
        """(indices (M,), offsets (K+1,)) int64 of the instance masks, whichever form the file used."""
        if self.scores is None:
            raise ValueError("a semantic-only prediction has no instance masks")
        if self.instance_offsets is not None:
            return self.instance_indices, self.instance_offsets
        from training.evaluation.instance import csr_from_instance_labels

        return csr_from_instance_labels(self.instance, len(self.scores))


def _integral(a: np.ndarray) -> bool:
    return a.dtype.kind in "biu" or (
        a.dtype.kind == "f" and bool(np.all(np.isfinite(a) & (a == np.floor(a))))
    )


def _version(path: Path, arrays: dict[str, np.ndarray]) -> int:
    if "version" not in arrays:
        return 1
    v = arrays["version"]
    if v.shape not in ((), (1,)) or not _integral(v) or int(v.reshape(-1)[0]) not in (1, 2):
        newer = v.size == 1 and _integral(v) and int(v.reshape(-1)[0]) > FORMAT_VERSION
        what = f"{int(v.reshape(-1)[0])} is newer than this reader's {FORMAT_VERSION}" if newer else \
            f"must be the integer 1 or 2, got {v.tolist()!r}"
        raise FormatError(f"{path}: 'version' {what}")
    return int(v.reshape(-1)[0])


def _check_masks(path: Path, idx: np.ndarray, off: np.ndarray, k: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    if off.shape != (k + 1,) or not _integral(off):
        raise FormatError(f"{path}: 'instance_offsets' must be ({k + 1},) integers (len(scores) + 1), "
                          f"got {off.shape} {off.dtype}")
    if idx.ndim != 1 or not _integral(idx):
        raise FormatError(f"{path}: 'instance_indices' must be a 1-D integer array, got {idx.shape} {idx.dtype}")
    off, idx = off.astype(np.int64), idx.astype(np.int64)
    if off[0] != 0 or off[-1] != len(idx) or np.any(np.diff(off) < 0):
        raise FormatError(f"{path}: 'instance_offsets' must start at 0, never decrease and end at "
                          f"len(instance_indices) = {len(idx)}; got {off[0]}..{off[-1]}")
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise FormatError(f"{path}: 'instance_indices' values {idx.min()}..{idx.max()} must lie in 0..{n - 1} "
                          f"(point indices)")
    owner = np.repeat(np.arange(k, dtype=np.int64), np.diff(off))
    pairs = owner * max(n, 1) + idx
    if len(np.unique(pairs)) != len(pairs):
        uniq, counts = np.unique(pairs, return_counts=True)
        dup = int(uniq[counts > 1][0] // max(n, 1))
        raise FormatError(f"{path}: instance {dup + 1} lists a point more than once in 'instance_indices'")
    return idx, off


def read_prediction(path: str | os.PathLike[str], num_points: int | None = None) -> ScenePrediction:
    """Read and check one prediction file (version 1 or 2); FormatError naming the file and key on any problem."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise FormatError(f"{path}: not a readable .npz prediction file ({exc})") from None
    version = _version(path, arrays)
    if "semantic" not in arrays:
        raise FormatError(
            f"{path}: missing key 'semantic' (a prediction file holds {', '.join(PREDICTION_KEYS)})"
        )
    if version == 1 and ("instance_indices" in arrays or "instance_offsets" in arrays):
        raise FormatError(f"{path}: 'instance_indices'/'instance_offsets' need 'version' 2")
    if "instance" in arrays and ("instance_indices" in arrays or "instance_offsets" in arrays):
        raise FormatError(f"{path}: holds both 'instance' (per point) and 'instance_indices'/'instance_offsets' "
                          "(masks); give the instances in one form")
    keys = MASK_KEYS if ("instance_indices" in arrays or "instance_offsets" in arrays) else INSTANCE_KEYS
    present = [k for k in keys if k in arrays]
    if present and len(present) != len(keys):
        missing = [k for k in keys if k not in arrays]
        raise FormatError(
            f"{path}: has {present} but not {missing}; instance predictions need all of {', '.join(keys)}"
        )
    sem = arrays["semantic"]
    n = len(sem) if num_points is None else num_points
    if sem.shape != (n,) or not _integral(sem):
        raise FormatError(f"{path}: 'semantic' must be ({n},) integer raw ids, got {sem.shape} {sem.dtype}")
    if sem.size and (sem.min() < 0 or sem.max() > 255):
        raise FormatError(
            f"{path}: 'semantic' values {sem.min()}..{sem.max()} are not raw TO-Scene ids (0-255)"
        )
    if not present:
        return ScenePrediction(sem.astype(np.int64), version=version)
    scores, classes = arrays["scores"], arrays["classes"]
    k = len(scores)
    if scores.ndim != 1 or scores.dtype.kind not in "fiu" or not np.all(np.isfinite(scores)):
        raise FormatError(
            f"{path}: 'scores' must be a 1-D array of finite numbers, got {scores.shape} {scores.dtype}"
        )
    if classes.shape != (k,) or not _integral(classes):
        raise FormatError(
            f"{path}: 'classes' must be ({k},) integer raw ids (one per score), got {classes.shape}"
        )
    scores, classes = scores.astype(np.float64), classes.astype(np.int64)
    if keys is MASK_KEYS:
        idx, off = _check_masks(path, arrays["instance_indices"], arrays["instance_offsets"], k, n)
        return ScenePrediction(sem.astype(np.int64), None, scores, classes, idx, off, version)
    inst = arrays["instance"]
    if inst.shape != (n,) or not _integral(inst):
        raise FormatError(f"{path}: 'instance' must be ({n},) integer ids, got {inst.shape} {inst.dtype}")
    if inst.size and (inst.min() < 0 or inst.max() > k):
        raise FormatError(
            f"{path}: 'instance' values {inst.min()}..{inst.max()} must lie in 0..{k} (len(scores))"
        )
    return ScenePrediction(sem.astype(np.int64), inst.astype(np.int64), scores, classes, version=version)


def masks_to_csr(masks: Sequence[np.ndarray] | tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(indices, offsets) of a list of per-instance point-index arrays (each (m_k,) integers)."""
    parts = [np.asarray(m, np.int64).reshape(-1) for m in masks]
    idx = np.concatenate(parts) if parts else np.zeros(0, np.int64)
    off = np.concatenate([[0], np.cumsum([len(m) for m in parts])]).astype(np.int64)
    return idx, off


def write_prediction(
    path: str | os.PathLike[str],
    semantic: np.ndarray,
    instance: np.ndarray | None = None,
    scores: np.ndarray | None = None,
    classes: np.ndarray | None = None,
    *,
    masks: Sequence[np.ndarray] | None = None,
) -> Path:
    """Write one prediction file atomically (version 2).

    The instances are either `instance` (per point, non-overlapping) or `masks` (one array of point
    indices per instance, which may overlap), each with `scores` and `classes`; or none of the three.
    """
    arrays = {"version": np.asarray(FORMAT_VERSION, np.int32), "semantic": np.asarray(semantic, np.int32)}
    if instance is not None and masks is not None:
        raise ValueError("give the instances either per point (instance) or as masks, not both")
    form = instance if masks is None else masks
    given = [x is not None for x in (form, scores, classes)]
    if any(given) and not all(given):
        raise ValueError("the instances (instance or masks), scores and classes must be given together")
    if all(given):
        if masks is not None:
            idx, off = masks_to_csr(masks)
            if len(off) - 1 != len(scores):
                raise ValueError(f"{len(off) - 1} masks but {len(scores)} scores")
            arrays["instance_indices"] = idx.astype(np.int32)
            arrays["instance_offsets"] = off
        else:
            arrays["instance"] = np.asarray(instance, np.int32)
        arrays["scores"] = np.asarray(scores, np.float32)
        arrays["classes"] = np.asarray(classes, np.int32)
    return write_npz_atomic(path, arrays)
