"""The prediction file format read by `tabletop evaluate` and written by `tabletop segment`.

One file per scene, `<scene>.npz` (the same stem as the scene's TO-Scene file, e.g. `id7.npz`),
holding one entry per point of the scene at full resolution, in the scene file's point order:

    semantic  (N,) int32   predicted raw TO-Scene id per point (tabletop 41-93, NYU40 1-40 for
                           background classes, 0 for "no prediction"); raw ids, never training
                           indices, so files do not depend on the label map a model used
    instance  (N,) int32   predicted instance per point: 0 = none, k = instance k (1..K)
    scores    (K,) float32 confidence of instance k at position k - 1 (finite)
    classes   (K,) int32   raw class id of instance k at position k - 1

`instance`, `scores` and `classes` are optional together (semantic-only predictions). Files are
written atomically with fixed bytes for fixed content (`toolkit.io.write_npz_atomic`).
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toolkit.errors import FormatError
from toolkit.io import write_npz_atomic

PREDICTION_KEYS = ("semantic", "instance", "scores", "classes")
INSTANCE_KEYS = ("instance", "scores", "classes")


@dataclass(frozen=True, eq=False)
class ScenePrediction:
    """One scene's predictions (see the module docstring for meanings).

    Attributes:
        semantic: (N,) int64 raw ids.
        instance: (N,) int64 or None.
        scores: (K,) float64 or None.
        classes: (K,) int64 or None.
    """

    semantic: np.ndarray
    instance: np.ndarray | None = None
    scores: np.ndarray | None = None
    classes: np.ndarray | None = None

    @property
    def has_instances(self) -> bool:
        return self.instance is not None


def _integral(a: np.ndarray) -> bool:
    return a.dtype.kind in "biu" or (
        a.dtype.kind == "f" and bool(np.all(np.isfinite(a) & (a == np.floor(a))))
    )


def read_prediction(path: str | os.PathLike[str], num_points: int | None = None) -> ScenePrediction:
    """Read and check one prediction file; FormatError naming the file and key on any problem."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise FormatError(f"{path}: not a readable .npz prediction file ({exc})") from None
    if "semantic" not in arrays:
        raise FormatError(
            f"{path}: missing key 'semantic' (a prediction file holds {', '.join(PREDICTION_KEYS)})"
        )
    present = [k for k in INSTANCE_KEYS if k in arrays]
    if present and len(present) != len(INSTANCE_KEYS):
        missing = [k for k in INSTANCE_KEYS if k not in arrays]
        raise FormatError(
            f"{path}: has {present} but not {missing}; instance predictions need all of "
            f"{', '.join(INSTANCE_KEYS)}"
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
        return ScenePrediction(sem.astype(np.int64))
    inst, scores, classes = arrays["instance"], arrays["scores"], arrays["classes"]
    if inst.shape != (n,) or not _integral(inst):
        raise FormatError(f"{path}: 'instance' must be ({n},) integer ids, got {inst.shape} {inst.dtype}")
    k = len(scores)
    if scores.ndim != 1 or scores.dtype.kind not in "fiu" or not np.all(np.isfinite(scores)):
        raise FormatError(
            f"{path}: 'scores' must be a 1-D array of finite numbers, got {scores.shape} {scores.dtype}"
        )
    if classes.shape != (k,) or not _integral(classes):
        raise FormatError(
            f"{path}: 'classes' must be ({k},) integer raw ids (one per score), got {classes.shape}"
        )
    if inst.size and (inst.min() < 0 or inst.max() > k):
        raise FormatError(
            f"{path}: 'instance' values {inst.min()}..{inst.max()} must lie in 0..{k} (len(scores))"
        )
    return ScenePrediction(
        sem.astype(np.int64), inst.astype(np.int64), scores.astype(np.float64), classes.astype(np.int64)
    )


def write_prediction(
    path: str | os.PathLike[str],
    semantic: np.ndarray,
    instance: np.ndarray | None = None,
    scores: np.ndarray | None = None,
    classes: np.ndarray | None = None,
) -> Path:
    """Write one prediction file atomically (instance, scores and classes together or not at all)."""
    arrays = {"semantic": np.asarray(semantic, np.int32)}
    given = [x is not None for x in (instance, scores, classes)]
    if any(given) and not all(given):
        raise ValueError("instance, scores and classes must be given together")
    if all(given):
        arrays["instance"] = np.asarray(instance, np.int32)
        arrays["scores"] = np.asarray(scores, np.float32)
        arrays["classes"] = np.asarray(classes, np.int32)
    return write_npz_atomic(path, arrays)
