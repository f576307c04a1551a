"""One RGB-D frame as a levelled, coloured point cloud, and per-point labels back as a mask image.

Input: an 8-bit colour image, a 16-bit depth PNG in `depth_scale` units per metre (0 = no measurement,
registered to the colour image) and pinhole intrinsics (OpenCV pixel convention, `loaders.rgbd.intrinsics`).
Either the three files (`read_frame`) or a folder (`frame_folder_pairs`): `color/` and `depth/` holding
images paired by file stem, and one intrinsics JSON in the folder (`camera_intrinsic.json`, or the one
*.json holding intrinsics; rule of `intrinsics.find_intrinsics_file`). The JSON may carry `depth_scale`
(units per metre); an explicit `depth_scale` argument wins; the default is 1000 (RealSense / Open3D mm).

Back-projection (`backproject`): pixel (u, v) with z-depth z > 0 -> camera point
((u - cx) z / fx, (v - cy) z / fy, z), OpenCV camera axes (x right, y down, z forward), metres.
Levelling (`frame_points`): the frame's camera is the trajectory (pose = identity), and
`loaders.rgbd.level.find_level` moves the cloud to z up with the lowest support surface (the floor when
visible, else the table top) at `plane_height`, as `tabletop fuse` does; the cue for one camera is
"pitch 45" (between its up and minus-viewing axes, within 45 degrees of the truth at any downward pitch).
One change for single frames (`level_frame`): when several support surfaces are seen, the tilt comes
from the LARGEST one (refitted on the full cloud) and only the height from the lowest: a frame often sees
a small, far, noisy strip of floor beside a large table top, whose normal is better by degrees.
x, y stay the camera's (the camera above x = y = 0, its heading kept), as `fuse` keeps the trajectory's.
`centre=True` instead puts the table's inliers (the largest surface at least 0.3 m above the lowest,
else the largest) at x = y = 0, as generated scenes are centred; measured on 12 frames of 6 unseen
scenes it LOWERED the `objects` model's AP50 (0.63 camera-centred, 0.47 table-centred, 0.27 centred on
the largest surface), so it is off by default (`benchmarks/bench_single_frames.py --centre`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from loaders.rgbd.images import decode_depth, image_size, read_color, read_depth_png
from loaders.rgbd.intrinsics import (
    find_intrinsics_file,
    load_json,
    number,
    parse_intrinsics,
    resolve_intrinsics,
)
from loaders.rgbd.level import Level, LevelSettings, apply_level, find_level, fit_plane, smallest_rotation
from toolkit.contracts import CameraIntrinsics
from toolkit.errors import ContractError, FormatError

#: Depth units per metre when neither the caller nor the intrinsics JSON says (RealSense / Open3D: mm).
DEFAULT_FRAME_DEPTH_SCALE = 1000.0
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One registered RGB-D frame.

    Attributes:
        color: (H, W, 3) uint8 RGB.
        depth: (H, W) float32 z-depth in metres, 0 = no measurement.
        intrinsics: the pinhole camera (width W, height H).
        source: the colour file's path (for messages and records).
    """

    color: np.ndarray
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    source: str = ""

    def __post_init__(self) -> None:
        k = self.intrinsics
        if self.color.shape != (k.height, k.width, 3) or self.color.dtype != np.uint8:
            raise ContractError(f"RGBDFrame {self.source}: color must be ({k.height}, {k.width}, 3) uint8, "
                                f"got {self.color.shape} {self.color.dtype}")
        if self.depth.shape != (k.height, k.width) or self.depth.dtype != np.float32:
            raise ContractError(f"RGBDFrame {self.source}: depth must be ({k.height}, {k.width}) float32, "
                                f"got {self.depth.shape} {self.depth.dtype}")


@dataclass(frozen=True, eq=False)
class FramePoints:
    """The valid pixels of a frame as points.

    Attributes:
        xyz: (N, 3) float32 metres, levelled world frame (z up, support plane at `plane_height`), or the
            camera frame when not levelled.
        color: (N, 3) uint8 RGB of each point's pixel.
        pixel: (N,) int64 flat pixel index (v * W + u) of each point, increasing.
        shape: (H, W) of the frame.
        T_world_from_camera: (4, 4) float64 the levelling (identity when not levelled).
        level: the levelling found, None when not levelled.
    """

    xyz: np.ndarray
    color: np.ndarray
    pixel: np.ndarray
    shape: tuple[int, int]
    T_world_from_camera: np.ndarray
    level: Level | None


def backproject(depth: np.ndarray, k: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """((N,) int64 flat pixel indices of depth > 0, increasing; (N, 3) float32 camera-frame points, metres)."""
    depth = np.asarray(depth, np.float32)
    if depth.shape != (k.height, k.width):
        raise ContractError(f"backproject: depth is {depth.shape}, intrinsics are {k.height}x{k.width}")
    pixel = np.flatnonzero(np.isfinite(depth.ravel()) & (depth.ravel() > 0))
    v, u = np.divmod(pixel, k.width)
    z = depth.ravel()[pixel].astype(np.float64)
    xyz = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=1).astype(np.float32)
    return pixel.astype(np.int64), xyz


def _depth_scale(doc, where: str, given: float | None) -> float:
    if given is not None:
        scale = float(given)
    elif isinstance(doc, dict) and "depth_scale" in doc:
        scale = number(doc["depth_scale"], f"{where}: 'depth_scale'")
    else:
        scale = DEFAULT_FRAME_DEPTH_SCALE
    if not (np.isfinite(scale) and scale > 0):
        raise FormatError(f"{where}: depth_scale must be a finite number > 0 (units per metre), got {scale}")
    return scale


def read_frame(color: str | os.PathLike[str], depth: str | os.PathLike[str], intrinsics,
               depth_scale: float | None = None) -> RGBDFrame:
    """The frame of three files; `intrinsics` is anything `resolve_intrinsics` takes (a JSON path, a
    mapping, a CameraIntrinsics, "fr1".."fr3"); the JSON's size is checked against both images and its
    optional `depth_scale` used unless `depth_scale` is given. FormatError naming the file otherwise."""
    color, depth = Path(color), Path(depth)
    doc, where = None, "intrinsics"
    if isinstance(intrinsics, (str, os.PathLike)) and Path(intrinsics).is_file():
        where = str(intrinsics)
        doc = load_json(Path(intrinsics), "intrinsics file")
        k = parse_intrinsics(doc, image_size(depth), where)  # the depth image's size when the JSON has none
    else:
        if isinstance(intrinsics, dict):
            doc = intrinsics
        k = resolve_intrinsics(intrinsics)
        if k is None:
            raise FormatError("read_frame: no intrinsics given (a JSON file with fx, fy, cx, cy[, width, height])")
    scale = _depth_scale(doc, where, depth_scale)
    rgb = read_color(color, k)
    raw = read_depth_png(depth, k)
    return RGBDFrame(rgb, decode_depth(raw, scale), k, str(color))


def frame_folder_pairs(folder: str | os.PathLike[str], need_intrinsics: bool = True
                       ) -> tuple[list[tuple[str, Path, Path]], Path | None]:
    """([(stem, colour path, depth path)] sorted by stem, the intrinsics JSON) of a frame folder.

    FormatError naming the folder when color/ or depth/ is missing, a colour image has no depth image of
    the same stem (or the reverse), the folder holds no frame, or (`need_intrinsics`) no intrinsics JSON is
    found; without `need_intrinsics` the JSON is None (the caller has its own)."""
    root = Path(folder)
    dirs = {name: root / name for name in ("color", "depth")}
    for name, d in dirs.items():
        if not d.is_dir():
            raise FormatError(f"{root}: no {name}/ folder (a frame folder holds color/, depth/ and an intrinsics JSON)")
    images = {name: {p.stem: p for p in sorted(d.iterdir()) if p.is_file() and p.suffix.lower() in _IMAGE_SUFFIXES}
              for name, d in dirs.items()}
    depth_png = {s: p for s, p in images["depth"].items() if p.suffix.lower() == ".png"}
    lonely = sorted(set(images["color"]) ^ set(depth_png))
    if lonely:
        raise FormatError(f"{root}: frames {', '.join(lonely[:5])} lack a colour image or a 16-bit depth PNG of "
                          "the same name in color/ and depth/")
    if not depth_png:
        raise FormatError(f"{root}: color/ and depth/ hold no images")
    if not need_intrinsics:
        return [(s, images["color"][s], depth_png[s]) for s in sorted(depth_png)], None
    path, _ = find_intrinsics_file(root)
    if path is None:
        raise FormatError(f"{root}: no intrinsics JSON (camera_intrinsic.json or one *.json with fx, fy, cx, cy)")
    return [(s, images["color"][s], depth_png[s]) for s in sorted(depth_png)], path


def is_frame_folder(folder: str | os.PathLike[str]) -> bool:
    """Whether a folder looks like a frame folder (color/ and depth/ subfolders; not a fuse frames.json)."""
    p = Path(folder)
    return p.is_dir() and (p / "color").is_dir() and (p / "depth").is_dir()


def frame_points(frame: RGBDFrame, level: bool = True, settings: LevelSettings | None = None,
                 centre: bool = False) -> FramePoints:
    """The frame's valid pixels as points, levelled (module docstring) unless `level` is False; `centre`:
    the table's median at x = y = 0 (`level_frame`).

    LevelError (a FormatError) when levelling finds no support plane; the caller names the frame."""
    pixel, xyz = backproject(frame.depth, frame.intrinsics)
    if len(pixel) == 0:
        raise FormatError(f"{frame.source}: the depth image has no valid pixel (all 0)")
    color = frame.color.reshape(-1, 3)[pixel]
    T, lev = np.eye(4), None
    if level:
        lev = level_frame(xyz, settings or LevelSettings(), centre)
        T = lev.T_world_from_trajectory
        xyz, _ = apply_level(T, xyz)
    return FramePoints(xyz.astype(np.float32), color, pixel, (frame.intrinsics.height, frame.intrinsics.width), T, lev)


def level_frame(xyz: np.ndarray, settings: LevelSettings | None = None, centre: bool = False) -> Level:
    """The levelling of one frame's (N, 3) camera-frame points (module docstring); LevelError without a
    support plane. `Level.T_world_from_trajectory` is T_world_from_camera. `centre`: also shift x, y so
    the median of the table's inliers (module docstring) is at the origin."""
    s = settings or LevelSettings()
    xyz = np.asarray(xyz, np.float64)
    lev = find_level(xyz, np.eye(4)[None], s)
    biggest = max(lev.planes, key=lambda p: p.points)
    T = lev.T_world_from_trajectory
    n, d = lev.plane.normal, lev.plane.d
    if len(lev.planes) >= 2 and biggest is not lev.planes[0]:
        n, d = biggest.normal, biggest.d
        for _ in range(2):  # refit the largest plane on the full-resolution cloud
            mask = np.abs(xyz @ n + d) < s.distance
            if mask.sum() < 3:
                break
            n, d = fit_plane(xyz[mask])
            if d < 0:  # the normal towards the camera (at the origin: n . 0 + d > 0)
                n, d = -n, -d
        else:
            low = lev.plane  # the lowest surface refitted by find_level: its inliers give the height
            floor = np.abs(xyz @ low.normal + low.d) < s.distance
            h = float(np.median(xyz[floor] @ n)) if floor.any() else float(-low.d)
            T = np.eye(4)
            T[:3, :3] = smallest_rotation(n)
            T[2, 3] = s.plane_height - h
    if centre:  # on the table: the largest surface 0.3 m or more above the lowest, else the largest
        low_h = lev.planes[0].height
        tables = [p for p in lev.planes if p.height > low_h + 0.3]
        top = max(tables or list(lev.planes), key=lambda p: p.points)
        on = np.abs(xyz @ top.normal + top.d) < 2 * s.distance
        if on.any():
            T = T.copy()
            T[:2, 3] -= np.median(xyz[on] @ T[:3, :3].T[:, :2] + T[:2, 3], axis=0)
    return replace(lev, T_world_from_trajectory=T)


def mask_image(points: FramePoints, values: np.ndarray, fill: int = 0) -> np.ndarray:
    """(H, W) uint16 image of per-point values (e.g. instance ids 0..65535) at their pixels, `fill` elsewhere."""
    values = np.asarray(values)
    if values.shape != points.pixel.shape:
        raise ContractError(f"mask_image: {values.shape} values for {points.pixel.shape} points")
    if values.size and (values.min() < 0 or values.max() > 65535):
        raise ContractError(f"mask_image: values {values.min()}..{values.max()} do not fit 16 bits")
    h, w = points.shape
    out = np.full(h * w, fill, np.uint16)
    out[points.pixel] = values.astype(np.uint16)
    return out.reshape(h, w)
