"""Single RGB-D frames as `tabletop segment` inputs: find them, segment one, write its two outputs.

A frame input is either a frame folder (`color/`, `depth/` paired by file stem and an intrinsics JSON:
`loaders.rgbd.frame.frame_folder_pairs`) or the three files `--color F --depth F --intrinsics F`.
Each frame is back-projected and levelled as `tabletop fuse` levels (`loaders.rgbd.frame.frame_points`:
z up, the lowest support surface, the floor when seen, at `plane_height`), predicted like a scene, and
written as
    * `DIR/<name>.npz`: the prediction format (`training.evaluation.predictions`) plus `xyz` (N, 3)
      float32, the levelled points in the order of the predictions, and `pixel` (N,) int64, each
      point's flat pixel index v * W + u;
    * `DIR/<name>_instances.png`: 16-bit instance mask of the frame (0 = no instance or no depth).
Names: a folder with one frame is named after the folder, a folder with several `<folder>_<stem>`,
three files after the colour file's stem.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from loaders.rgbd.frame import (
    FramePoints,
    RGBDFrame,
    frame_folder_pairs,
    frame_points,
    mask_image,
    read_frame,
)
from loaders.rgbd.level import LevelError, LevelSettings
from toolkit.errors import FormatError
from toolkit.io import write_bytes_atomic


@dataclass(frozen=True)
class FrameInput:
    """One frame to segment: its name, files, intrinsics (a JSON path) and depth units per metre (None:
    the JSON's `depth_scale`, else 1000)."""

    name: str
    color: Path
    depth: Path
    intrinsics: str
    depth_scale: float | None = None


def folder_frames(folder: str | os.PathLike[str], depth_scale: float | None = None,
                  intrinsics: str | None = None) -> list[FrameInput]:
    """The frames of a frame folder (module docstring for the names); `intrinsics` overrides its JSON."""
    root = Path(folder)
    pairs, found = frame_folder_pairs(root, need_intrinsics=intrinsics is None)
    k = intrinsics if intrinsics is not None else str(found)
    single = len(pairs) == 1
    return [FrameInput(root.resolve().name if single else f"{root.resolve().name}_{stem}", c, d, k, depth_scale)
            for stem, c, d in pairs]


def load_frame_points(item: FrameInput, level: LevelSettings | None) -> tuple[RGBDFrame, FramePoints]:
    """Read and back-project one frame; levelled with `level` (None: not levelled). FormatError naming the
    frame's files when reading fails or no support plane is found."""
    frame = read_frame(item.color, item.depth, item.intrinsics, item.depth_scale)
    try:
        return frame, frame_points(frame, level=level is not None, settings=level)
    except LevelError as exc:
        raise FormatError(f"{item.color}: {exc}; pass --no-level to keep the camera frame") from None


def write_frame_outputs(out: Path, name: str, points: FramePoints, pred) -> tuple[Path, Path]:
    """Write `<name>.npz` (prediction + xyz + pixel) and `<name>_instances.png`; their paths."""
    from loaders.rgbd.images import png_bytes
    from toolkit.io import write_npz_atomic
    from training.evaluation.predictions import FORMAT_VERSION

    # the arrays of `write_prediction` (per-point instances) plus the frame's points and pixels
    npz = write_npz_atomic(out / f"{name}.npz", {
        "version": np.asarray(FORMAT_VERSION, np.int32), "semantic": np.asarray(pred.semantic, np.int32),
        "instance": np.asarray(pred.instance, np.int32), "scores": np.asarray(pred.scores, np.float32),
        "classes": np.asarray(pred.classes, np.int32), "xyz": points.xyz, "pixel": points.pixel})
    png = write_bytes_atomic(out / f"{name}_instances.png", png_bytes(mask_image(points, pred.instance)))
    return Path(npz), Path(png)


def predict_points(seg, points: FramePoints, color: np.ndarray | None = None):
    """The segmenter's SceneOutput on a frame's points (colour 0-255)."""
    return seg.predict(points.xyz, np.asarray(points.color if color is None else color, np.float32))
