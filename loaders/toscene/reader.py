"""Reading and validating TO-Scene files.

`read_scene(path)` returns a frozen `TosceneScene` with canonical dtypes (xyz float32, color uint8,
semantic/instance int32 raw ids, bbox float32 (K, 7)); the arrays exactly as stored are kept in
`scene.raw` (original dtypes, for lossless conversion) and their dtypes in `scene.dtypes`.

Accepted: any numeric dtype (float16/32/64 xyz; integer or integral float labels; colours 0-255 in
any numeric dtype, non-integral float colours are rounded for `color` and kept exactly in `raw`),
compressed or stored archives, and test-split files holding only `xyz` and `color`.

Refused (one FormatError naming the file, listing one message per problem, each naming the key):
not a zip / truncated / corrupt (CRC) archives, object (pickled) arrays, declared shapes beyond
the `loaders.settings.ReadLimits` budget (points, total bytes, compression ratio, extra keys in
count and bytes; all checked from the zip entries and .npy headers before any data is read),
FIFOs and devices (never opened), missing keys, shape mismatches,
NaN/inf, non-integral labels, ids outside the taxonomy (0, NYU40 1-40, tabletop 41-93 without 91),
colours outside 0-255, and bbox rows inconsistent with the instances.

Extra-key policy: every extra numeric key is kept in `scene.extras`. Keys this project writes
itself (`KNOWN_EXTRA_KEYS`: `normal` and `T_world_from_trajectory`, which `tabletop fuse` writes) are
checked (shape, dtype, finite values)
and read silently; any other extra key is reported with an `ExtraKeyWarning`. With `strict=True`
(a pure TO-Scene file is wanted) every extra key, known or not, is an error. Degenerate
(zero-extent) boxes, which released files contain, are accepted with a `FormatWarning`; a bbox
with rows must have a floating-point dtype (an integer-typed bbox has lost its centres and extents
to truncation: refused, naming the dtype).

bbox consistency: an instance is "boxed" when its class is a tabletop class, or one of the 18 ScanNet
furniture classes if any box in the file has such a class (TO_ScanNet). Boxed instances, ascending
by id, must match the rows one to one (count, order, class), and each non-degenerate box must
enclose its instance's points within `bbox_tolerance` metres. `bbox_check="warn"` turns these
problems into warnings, `"off"` skips them.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import numpy as np

from loaders.settings import DEFAULT_LIMITS, ReadLimits
from loaders.toscene.npz import read_npz_members
from toolkit.errors import FormatError
from toolkit.taxonomy import DROPPED_UMBRELLA_ID, SCANNET_TRAIN_IDS, tabletop_ids

LABELLED_KEYS = ("xyz", "color", "semantic_label", "instance_label", "bbox")
TEST_KEYS = ("xyz", "color")
#: Default limit on points per file (checked before reading; `loaders.settings.ReadLimits`).
MAX_POINTS = DEFAULT_LIMITS.max_points
#: Extra keys this project's own commands write (`tabletop fuse`: unit normals), with the shape they
#: must have ("N" = the number of points); they are validated and read without an ExtraKeyWarning.
#: A command that writes a new key must register it here.
KNOWN_EXTRA_KEYS: Mapping[str, tuple[str, str]] = MappingProxyType({
    "normal": ("(N, 3)", "per-point normals (unit vectors) in the xyz frame, written by `tabletop fuse`"),
    "T_world_from_trajectory": ("(4, 4)", "the levelling `tabletop fuse` applied (p_out = T @ p_trajectory)"),
})
#: The 18 ScanNet furniture classes that TO_ScanNet boxes (SCANNET_TRAIN_IDS without wall and floor).
SCANNET_BOX_IDS: tuple[int, ...] = tuple(i for i in SCANNET_TRAIN_IDS if i not in (1, 2))


class FormatWarning(UserWarning):
    """A file is readable but unusual (degenerate boxes, tolerated inconsistencies)."""


class ExtraKeyWarning(FormatWarning):
    """A file holds keys beyond the TO-Scene ones; they are kept in `scene.extras`."""


class SceneFormatError(FormatError):
    """A TO-Scene file is invalid. `problems` holds one message per problem (each names the key)."""

    def __init__(self, path: str | os.PathLike[str], problems: list[str]) -> None:
        self.path = Path(path)
        self.problems = list(problems)
        super().__init__(f"{self.path}: " + "; ".join(self.problems))


def _allowed_ids() -> np.ndarray:
    ok = np.zeros(94, bool)
    ok[0:41] = True
    ok[list(tabletop_ids())] = True
    ok[DROPPED_UMBRELLA_ID] = False
    return ok


_ALLOWED = _allowed_ids()
_TABLETOP = np.zeros(94, bool)
_TABLETOP[list(tabletop_ids())] = True


@dataclass(frozen=True, eq=False)
class TosceneScene:
    """One TO-Scene file, validated.

    Attributes:
        path: the file read.
        xyz: (N, 3) float32 metres.
        color: (N, 3) uint8 RGB.
        semantic: (N,) int32 raw ids, or None for a test-split file.
        instance: (N,) int32 instance ids (0 background), or None for a test-split file.
        bbox: (K, 7) float32 `cx, cy, cz, dx, dy, dz, class_id`, or None for a test-split file.
        dtypes: original dtype string (`np.dtype.str`, e.g. "<f8") of every stored key.
        raw: every stored array exactly as on disk (original dtype), in archive order.
        compressed: whether any member was deflate-compressed.
        extras: arrays under keys beyond the TO-Scene ones (original dtype).
        warnings: the warnings raised while reading.
    """

    path: Path
    xyz: np.ndarray
    color: np.ndarray
    semantic: np.ndarray | None
    instance: np.ndarray | None
    bbox: np.ndarray | None
    dtypes: Mapping[str, str] = field(default_factory=dict)
    raw: Mapping[str, np.ndarray] = field(default_factory=dict)
    compressed: bool = False
    extras: Mapping[str, np.ndarray] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def num_points(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def has_labels(self) -> bool:
        return self.semantic is not None

    def __len__(self) -> int:
        return self.num_points


def _is_integral(a: np.ndarray) -> bool:
    if a.dtype.kind in "biu":
        return True
    return bool(np.all(np.isfinite(a)) and np.all(a == np.floor(a)))


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _check_labels(key: str, a: np.ndarray, n: int, problems: list[str]) -> bool:
    if a.shape != (n,):
        problems.append(f"{key!r}: expected shape ({n},) to match xyz, got {a.shape}")
        return False
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        problems.append(f"{key!r}: contains NaN or inf")
        return False
    if not _is_integral(a):
        problems.append(f"{key!r}: non-integral values in a {a.dtype} label array")
        return False
    return True


def _bbox_problems(xyz, semantic, instance, bbox, tol) -> tuple[list[str], list[str]]:
    """(problems, warnings) of the bbox rows against the instances."""
    problems: list[str] = []
    notes: list[str] = []
    boxed_classes = _TABLETOP.copy()
    box_cls = bbox[:, 6].astype(np.int64)
    if np.isin(box_cls, SCANNET_BOX_IDS).any():
        boxed_classes[list(SCANNET_BOX_IDS)] = True
    degenerate = np.flatnonzero(np.any(bbox[:, 3:6] <= 0, axis=1))
    if len(degenerate):
        notes.append(f"'bbox': {len(degenerate)} degenerate (zero-extent) box(es) at rows {degenerate[:10].tolist()}")
    fg = instance > 0
    ids_all = instance[fg]
    if ids_all.size:
        order = np.argsort(ids_all, kind="stable")
        ids_sorted = ids_all[order]
        starts = np.r_[0, np.flatnonzero(np.diff(ids_sorted)) + 1]
        ids = ids_sorted[starts]
        sem = semantic[fg][order]
        pts = xyz[fg][order].astype(np.float64)
        smin = np.minimum.reduceat(sem, starts)
        smax = np.maximum.reduceat(sem, starts)
        lo = np.minimum.reduceat(pts, starts, axis=0)
        hi = np.maximum.reduceat(pts, starts, axis=0)
    else:
        ids = np.zeros(0, np.int64)
        smin = smax = np.zeros(0, np.int64)
        lo = hi = np.zeros((0, 3))
    mixed = np.flatnonzero(smin != smax)
    for j in mixed[:5]:
        problems.append(f"'instance_label': instance {int(ids[j])} has points of several classes ({int(smin[j])}..{int(smax[j])})")
    if len(mixed):
        return problems, notes
    cls = smin.astype(np.int64)
    boxed = boxed_classes[np.clip(cls, 0, 93)]
    ids_b, cls_b, lo_b, hi_b = ids[boxed], cls[boxed], lo[boxed], hi[boxed]
    if len(ids_b) != len(bbox):
        problems.append(
            f"'bbox': {len(bbox)} rows but {len(ids_b)} boxed instances (ids {ids_b[:10].tolist()}"
            f"{'...' if len(ids_b) > 10 else ''}); expected one row per instance in ascending id order"
        )
        return problems, notes
    wrong = np.flatnonzero(cls_b != box_cls)
    if len(wrong):
        j = int(wrong[0])
        problems.append(
            f"'bbox': row {j} has class {int(box_cls[j])} but instance {int(ids_b[j])} (row {j} in ascending id "
            f"order) has class {int(cls_b[j])} ({len(wrong)} row(s) differ: wrong order or class)"
        )
        return problems, notes
    c = bbox[:, 0:3].astype(np.float64)
    half = bbox[:, 3:6].astype(np.float64) / 2
    bad = (c - half > lo_b + tol).any(axis=1) | (c + half < hi_b - tol).any(axis=1)
    bad[degenerate] = False
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        problems.append(
            f"'bbox': row {j} (instance {int(ids_b[j])}) does not enclose its points within {tol} m "
            f"(box {np.round(c[j] - half[j], 4).tolist()}..{np.round(c[j] + half[j], 4).tolist()}, points "
            f"{np.round(lo_b[j], 4).tolist()}..{np.round(hi_b[j], 4).tolist()}; {int(bad.sum())} row(s))"
        )
    return problems, notes


def validate_arrays(
    arrays: Mapping[str, np.ndarray],
    *,
    strict: bool = False,
    bbox_check: Literal["error", "warn", "off"] = "error",
    bbox_tolerance: float = 0.005,
) -> tuple[list[str], list[str]]:
    """(problems, warnings) of a mapping of TO-Scene arrays; an empty problem list means valid."""
    problems: list[str] = []
    notes: list[str] = []
    keys = list(arrays)
    labelled_present = [k for k in LABELLED_KEYS[2:] if k in arrays]
    for k in TEST_KEYS:
        if k not in arrays:
            problems.append(f"missing key {k!r}")
    if labelled_present:
        for k in LABELLED_KEYS[2:]:
            if k not in arrays:
                problems.append(
                    f"missing key {k!r} (a labelled file has {', '.join(LABELLED_KEYS)}; a test-split file only xyz, color)"
                )
    extra = [k for k in keys if k not in LABELLED_KEYS and (strict or k not in KNOWN_EXTRA_KEYS)]
    if extra:
        msg = f"unexpected extra key(s) {extra} (TO-Scene files hold {', '.join(LABELLED_KEYS)})"
        (problems if strict else notes).append(msg)
    xyz = arrays.get("xyz")
    n = None
    if xyz is not None:
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            problems.append(f"'xyz': expected shape (N, 3), got {xyz.shape}")
        else:
            n = xyz.shape[0]
            if not np.all(np.isfinite(xyz)):
                bad = int(np.count_nonzero(~np.isfinite(xyz).all(axis=1)))
                problems.append(f"'xyz': contains NaN or inf ({bad} point(s))")
            elif xyz.dtype.itemsize > 4 and xyz.size and np.abs(xyz).max() > np.finfo(np.float32).max:
                problems.append(f"'xyz': coordinates up to {float(np.abs(xyz).max()):g} m, beyond float32's range "
                                f"(the canonical xyz dtype)")
    normal = arrays.get("normal")
    if normal is not None and n is not None:
        if normal.shape != (n, 3):
            problems.append(f"'normal': expected shape ({n}, 3) to match xyz (a known key: "
                            f"{KNOWN_EXTRA_KEYS['normal'][1]}), got {normal.shape}")
        elif normal.dtype.kind != "f":
            problems.append(f"'normal': dtype {normal.dtype}, expected a floating-point dtype (unit vectors)")
        elif not np.all(np.isfinite(normal)):
            problems.append("'normal': contains NaN or inf")
    transform = arrays.get("T_world_from_trajectory")
    if transform is not None:
        if transform.shape != (4, 4) or transform.dtype.kind != "f":
            problems.append(f"'T_world_from_trajectory': expected a (4, 4) float transform (a known key: "
                            f"{KNOWN_EXTRA_KEYS['T_world_from_trajectory'][1]}), got {transform.shape} {transform.dtype}")
        elif not np.all(np.isfinite(transform)):
            problems.append("'T_world_from_trajectory': contains NaN or inf")
    color = arrays.get("color")
    if color is not None and n is not None:
        if color.shape != (n, 3):
            problems.append(f"'color': expected shape ({n}, 3) to match xyz, got {color.shape}")
        elif color.dtype.kind == "f" and not np.all(np.isfinite(color)):
            problems.append("'color': contains NaN or inf")
        elif color.size and (color.min() < 0 or color.max() > 255):
            problems.append(f"'color': values {color.min()}..{color.max()} outside 0-255")
    sem_ok = inst_ok = False
    sem = arrays.get("semantic_label")
    if sem is not None and n is not None and _check_labels("semantic_label", sem, n, problems):
        s = sem.astype(np.int64)
        outside = (s < 0) | (s > 93)
        outside[~outside] = ~_ALLOWED[s[~outside]]
        if outside.any():
            vals = np.unique(sem[outside])[:10].tolist()
            problems.append(
                f"'semantic_label': ids {vals} outside the taxonomy (0, NYU40 1-40, tabletop 41-93 without 91)"
            )
        else:
            sem_ok = True
    inst = arrays.get("instance_label")
    if inst is not None and n is not None and _check_labels("instance_label", inst, n, problems):
        if inst.size and (inst.min() < -1 or inst.max() > np.iinfo(np.int32).max):
            problems.append(f"'instance_label': values {inst.min()}..{inst.max()} outside -1..2^31-1")
        else:
            inst_ok = True
    bbox = arrays.get("bbox")
    box_ok = False
    if bbox is not None:
        if bbox.size == 0 and bbox.ndim in (1, 2):
            box_ok = True
        elif bbox.ndim != 2 or bbox.shape[1] != 7:
            problems.append(f"'bbox': expected shape (K, 7), got {bbox.shape}")
        elif bbox.dtype.kind != "f":
            problems.append(f"'bbox': dtype {bbox.dtype}, expected a floating-point dtype (float32 or float64: "
                            f"centres and extents in metres; an integer bbox has lost them to truncation)")
        elif not np.all(np.isfinite(bbox)):
            problems.append("'bbox': contains NaN or inf")
        elif (bbox[:, 3:6] < 0).any():
            problems.append("'bbox': negative extents (dx, dy, dz must be >= 0)")
        elif not _is_integral(bbox[:, 6]):
            problems.append("'bbox': non-integral class ids in column 6")
        else:
            raw = bbox[:, 6].astype(np.float64)
            okc = (raw >= 0) & (raw <= 93)  # judged before the cast: 1e20 must not wrap to int64's minimum
            okc[okc] = _ALLOWED[raw[okc].astype(np.int64)]
            if not okc.all():
                bad = [int(v) if abs(v) < 2**53 else float(v) for v in np.unique(raw[~okc])[:10]]
                problems.append(f"'bbox': class ids {bad} outside the taxonomy")
            else:
                box_ok = True
    if sem_ok and inst_ok and box_ok and bbox_check != "off" and n is not None and not problems:
        b = np.asarray(bbox, np.float64).reshape(-1, 7)
        bp, bn = _bbox_problems(xyz, sem.astype(np.int64), inst.astype(np.int64), b, bbox_tolerance)
        notes += bn
        (problems if bbox_check == "error" else notes).extend(bp)
    return problems, notes


def emit_warnings(path: str | os.PathLike[str], notes: list[str], stacklevel: int = 3) -> None:
    """Issue the warnings of `validate_arrays` (ExtraKeyWarning or FormatWarning), naming the file."""
    for note in notes:
        category = ExtraKeyWarning if note.startswith("unexpected extra key") else FormatWarning
        warnings.warn(f"{path}: {note}", category, stacklevel=stacklevel)


def read_scene(
    path: str | os.PathLike[str],
    *,
    strict: bool = False,
    bbox_check: Literal["error", "warn", "off"] = "error",
    bbox_tolerance: float = 0.005,
    max_points: int | None = None,
    limits: ReadLimits | None = None,
) -> TosceneScene:
    """Read and validate one TO-Scene .npz; SceneFormatError (a FormatError) on any problem.

    `limits` (default `loaders.settings.DEFAULT_LIMITS`) bounds the declared sizes, checked before
    any data are read; `max_points`, if given, overrides `limits.max_points`.
    """
    path = Path(path)
    limits = limits or DEFAULT_LIMITS
    if max_points is not None:
        limits = dataclasses.replace(limits, max_points=int(max_points))
    try:
        contents = read_npz_members(path, limits=limits, core_keys=LABELLED_KEYS)
    except ValueError as exc:
        raise SceneFormatError(path, [str(exc)]) from None
    except Exception as exc:  # last line of defence: never leak a non-Toolkit error for a bad file
        raise SceneFormatError(path, [f"unreadable ({type(exc).__name__}: {exc})"]) from None
    problems = list(contents.problems)
    pre_notes: list[str] = []
    if contents.non_array_members:
        msg = f"unexpected extra key(s) {contents.non_array_members} (archive members that are not .npy arrays)"
        (problems if strict else pre_notes).append(msg)
    arrays = contents.arrays
    if problems:
        raise SceneFormatError(path, problems)
    try:
        found, notes = validate_arrays(arrays, strict=strict, bbox_check=bbox_check, bbox_tolerance=bbox_tolerance)
    except Exception as exc:  # pragma: no cover - defensive
        raise SceneFormatError(path, [f"validation failed ({type(exc).__name__}: {exc})"]) from None
    notes = pre_notes + notes
    if found:
        raise SceneFormatError(path, found)
    emit_warnings(path, notes)
    xyz = arrays["xyz"].astype(np.float32, copy=False)
    col = arrays["color"]
    if col.dtype.kind == "f":
        col = np.rint(col)
    color = col.astype(np.uint8, copy=False)
    labelled = "semantic_label" in arrays
    semantic = arrays["semantic_label"].astype(np.int32, copy=False) if labelled else None
    instance = arrays["instance_label"].astype(np.int32, copy=False) if labelled else None
    bbox = np.asarray(arrays["bbox"]).astype(np.float32, copy=False).reshape(-1, 7) if labelled else None
    raw = {k: _readonly(v) for k, v in arrays.items()}
    return TosceneScene(
        path=path,
        xyz=_readonly(xyz),
        color=_readonly(color),
        semantic=None if semantic is None else _readonly(semantic),
        instance=None if instance is None else _readonly(instance),
        bbox=None if bbox is None else _readonly(bbox),
        dtypes=MappingProxyType({k: v.dtype.str for k, v in arrays.items()}),
        raw=MappingProxyType(raw),
        compressed=contents.compressed,
        extras=MappingProxyType({k: raw[k] for k in raw if k not in LABELLED_KEYS}),
        warnings=tuple(notes),
    )
