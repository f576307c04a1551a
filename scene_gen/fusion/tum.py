"""The TUM RGB-D benchmark layout: `rgb.txt`, `depth.txt` ("timestamp filename" lines, '#' comments) and
`groundtruth.txt` ("timestamp tx ty tz qx qy qz qw", T_world_from_camera); depth scale 5000.

Colour, depth and pose are associated by nearest timestamp, one to one, pairs closer than 0.02 s only (the
greedy matching of TUM's associate.py); the pose is looked up at the depth image's timestamp. Intrinsics:
`intrinsics=` (see `scene_gen.fusion.intrinsics.resolve_intrinsics`), "fr1" / "fr2" / "fr3", default the
ROS default 525, 525, 319.5, 239.5 at 640x480 (named as the built-in default in the summary).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scene_gen.fusion.frameset import Frame, FrameSet, finish_frameset
from scene_gen.fusion.intrinsics import (
    DEFAULT_INTRINSICS_NAME,
    IntrinsicsSpec,
    default_intrinsics,
    describe_spec,
    resolve_intrinsics,
)
from scene_gen.fusion.poses import check_pose, make_camera, quaternion_matrix
from scene_gen.fusion.rgbd_images import image_size
from toolkit.errors import FormatError

#: Depth PNG units per metre of TUM files.
TUM_DEPTH_SCALE = 5000.0
#: Largest timestamp difference (s) of associated TUM entries (associate.py's default).
TUM_MAX_DIFFERENCE = 0.02


def _read_list(path: Path, columns: int, what: str) -> list[tuple[int, list[str]]]:
    """(line number, fields) of the non-comment lines of a TUM text file."""
    if not path.is_file():
        raise FormatError(f"{path}: not found (the tum layout needs rgb.txt, depth.txt and groundtruth.txt or --trajectory)")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise FormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = s.split()
        if len(fields) < columns:
            raise FormatError(f"{path}: line {n}: expected {what}, got {s!r}")
        rows.append((n, fields))
    return rows


def _timestamp(text: str, path: Path, n: int, what: str) -> float:
    try:
        t = float(text)
    except ValueError:
        raise FormatError(f"{path}: line {n}: expected {what}; {text!r} is not a timestamp") from None
    if not math.isfinite(t):
        raise FormatError(f"{path}: line {n}: timestamp {text!r} is not finite")
    return t


def associate(first: Sequence[float], second: Sequence[float], max_difference: float = TUM_MAX_DIFFERENCE
              ) -> list[tuple[int, int]]:
    """One-to-one matches (i, j) of two timestamp lists, as TUM's associate.py makes them.

    Every pair with |first[i] - second[j]| < max_difference is a candidate; candidates are taken in
    order of increasing difference (ties: by first, then second timestamp) whenever neither end is
    taken yet. Returns the matches sorted by first[i].
    """
    a = np.asarray(first, np.float64)
    b = np.asarray(second, np.float64)
    if not len(a) or not len(b):
        return []
    order = np.argsort(b, kind="stable")
    bs = b[order]
    lo = np.searchsorted(bs, a - max_difference, side="left")
    hi = np.searchsorted(bs, a + max_difference, side="right")
    candidates = []
    for i in range(len(a)):
        for p in range(lo[i], hi[i]):
            d = abs(a[i] - bs[p])
            if d < max_difference:
                candidates.append((d, a[i], bs[p], i, int(order[p])))
    candidates.sort()
    used_a: set[int] = set()
    used_b: set[int] = set()
    matches = []
    for _, _, _, i, j in candidates:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            matches.append((i, j))
    matches.sort(key=lambda m: (a[m[0]], m[0]))
    return matches


def read_tum(folder: Path, intrinsics: IntrinsicsSpec, depth_scale: float | None,
             trajectory: str | os.PathLike[str] | None = None) -> FrameSet:
    """The frames of a TUM RGB-D folder (see `scene_gen.fusion.frames`); `trajectory` replaces groundtruth.txt
    (a file of the same format)."""
    rgb_path, depth_path = folder / "rgb.txt", folder / "depth.txt"
    gt_path = Path(trajectory) if trajectory is not None else folder / "groundtruth.txt"
    rgb = _read_list(rgb_path, 2, "'timestamp filename'")
    dep = _read_list(depth_path, 2, "'timestamp filename'")
    gt = _read_list(gt_path, 8, "'timestamp tx ty tz qx qy qz qw'")
    rgb_t = [_timestamp(f[0], rgb_path, n, "'timestamp filename'") for n, f in rgb]
    dep_t = [_timestamp(f[0], depth_path, n, "'timestamp filename'") for n, f in dep]
    poses = []
    for n, f in gt:
        try:
            t, tx, ty, tz, qx, qy, qz, qw = (float(v) for v in f[:8])
            if not all(math.isfinite(v) for v in (t, tx, ty, tz, qx, qy, qz, qw)):
                raise ValueError("not finite")
            T = np.eye(4)
            T[:3, :3] = quaternion_matrix(qx, qy, qz, qw)
            T[:3, 3] = (tx, ty, tz)
        except ValueError:
            raise FormatError(
                f"{gt_path}: line {n}: expected 'timestamp tx ty tz qx qy qz qw' (finite numbers, non-zero "
                f"quaternion), got {' '.join(f)!r}"
            ) from None
        poses.append((t, T, n))
    for what, rows, p in (("colour", rgb, rgb_path), ("depth", dep, depth_path), ("pose", gt, gt_path)):
        if not rows:
            raise FormatError(f"{p}: no {what} entries (every non-comment line is one)")
    pairs = associate(rgb_t, dep_t)
    if not pairs:
        raise FormatError(
            f"{folder}: no rgb.txt entry has a depth.txt entry within {TUM_MAX_DIFFERENCE} s (no frames)"
        )
    posed = associate([dep_t[j] for _, j in pairs], [p[0] for p in poses])
    if not posed:
        raise FormatError(
            f"{gt_path}: no pose within {TUM_MAX_DIFFERENCE} s of any associated depth image "
            f"({len(pairs)} colour/depth pair(s), poses {poses[0][0]:.3f}..{poses[-1][0]:.3f} s)"
        )
    notes = []
    if len(rgb) - len(pairs):
        notes.append(f"{len(rgb) - len(pairs)} of {len(rgb)} colour image(s) had no depth image within "
                     f"{TUM_MAX_DIFFERENCE} s and were left out")
    if len(pairs) - len(posed):
        notes.append(f"{len(pairs) - len(posed)} of {len(pairs)} colour/depth pair(s) had no groundtruth pose within "
                     f"{TUM_MAX_DIFFERENCE} s and were left out")
    first_depth = folder / dep[pairs[posed[0][0]][1]][1][1]
    k = resolve_intrinsics(intrinsics, image_size(first_depth) if intrinsics is not None else None)
    source = describe_spec(intrinsics) if k is not None else DEFAULT_INTRINSICS_NAME
    if k is None:
        k = default_intrinsics()
    frames = []
    for pi, gi in sorted(posed, key=lambda m: m[0]):
        i, j = pairs[pi]
        name = rgb[i][1][0]
        T = check_pose(poses[gi][1], f"{gt_path}: line {poses[gi][2]}")
        frames.append(Frame(name, folder / rgb[i][1][1], folder / dep[j][1][1],
                            make_camera(name, k, T, f"{gt_path}: line {poses[gi][2]}")))
    return finish_frameset(folder, "tum", depth_scale or TUM_DEPTH_SCALE, k, frames, tuple(notes), rgb_path, source, gt_path)
