"""A folder's RGB-D frames as posed views: `Frame`, `FrameSet` and `finish_frameset` (the readers' last step).

A frame is an 8-bit RGB colour image, a 16-bit depth PNG registered to it (same size, same camera), the
pinhole intrinsics and the pose T_world_from_camera (4x4, metres, OpenCV camera axes). Images are read
only when a frame is loaded; `finish_frameset` checks every image header first, so a bad frame fails
before any fusion starts.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from scene_gen.fusion.rgbd_images import check_headers, decode_depth, read_color, read_depth_png
from toolkit.contracts import Camera, CameraIntrinsics, RenderedView
from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import ContractError, FormatError


@dataclass(frozen=True)
class Frame:
    """One frame on disk: its files and its posed camera (the camera's name is the frame's name)."""

    name: str
    color_path: Path
    depth_path: Path
    camera: Camera


@dataclass(frozen=True, eq=False)
class FrameSet:
    """The frames of one folder, in fusion order; images are read only by `load` / `views`.

    Attributes:
        folder: the folder read.
        layout: "tabletop", "tum" or "redwood".
        depth_scale: depth PNG units per metre.
        intrinsics: the pinhole model of every frame.
        frames: the frames, in order.
        notes: what the reader left out or passed over and why (e.g. TUM images without a pose), for the user.
        intrinsics_source: where the intrinsics came from, for the summary: "file PATH", "TUM Freiburg
            calibration fr1", or "built-in default <name>".
        trajectory: the file the poses were read from (frames.json, groundtruth.txt or the *.log).
    """

    folder: Path
    layout: str
    depth_scale: float
    intrinsics: CameraIntrinsics
    frames: tuple[Frame, ...]
    notes: tuple[str, ...] = ()
    intrinsics_source: str = ""
    trajectory: Path | None = None

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def cameras(self) -> tuple[Camera, ...]:
        return tuple(f.camera for f in self.frames)

    def load(self, index: int) -> RenderedView:
        """Frame `index` as a RenderedView: colour (H, W, 3) uint8, depth (H, W) float32 metres (0 = invalid),
        instance/semantic all IGNORE_LABEL and normal all 0 (real frames carry no labels)."""
        f = self.frames[index]
        k = self.intrinsics
        color = read_color(f.color_path, k)
        depth = decode_depth(read_depth_png(f.depth_path, k), self.depth_scale)
        h, w = depth.shape
        unknown = np.full((h, w), IGNORE_LABEL, np.int32)
        return RenderedView(f.camera, color, depth, unknown, unknown, np.zeros((h, w, 3), np.float32))

    def views(self) -> Iterator[RenderedView]:
        for i in range(len(self.frames)):
            yield self.load(i)

    def select(self, every: int = 1, max_frames: int | None = None) -> FrameSet:
        """Every `every`-th frame (starting with the first), at most `max_frames` of them."""
        if int(every) < 1:
            raise ContractError(f"FrameSet.select: every must be >= 1, got {every}")
        if max_frames is not None and int(max_frames) < 1:
            raise ContractError(f"FrameSet.select: max_frames must be >= 1, got {max_frames}")
        frames = self.frames[:: int(every)]
        if max_frames is not None:
            frames = frames[: int(max_frames)]
        return replace(self, frames=frames)


def finish_frameset(folder: Path, layout: str, depth_scale: float, k: CameraIntrinsics, frames: list[Frame],
                    notes: tuple[str, ...], index: Path, intrinsics_source: str, trajectory: Path | None) -> FrameSet:
    """The FrameSet of a reader's frames after checking depth_scale, that there are frames, and every image
    header (size = the intrinsics', 8-bit colour, 16-bit depth); FormatError naming `index` or the image."""
    if not (math.isfinite(depth_scale) and depth_scale > 0):
        raise FormatError(f"{index}: depth_scale must be a finite number > 0, got {depth_scale}")
    if not frames:
        raise FormatError(f"{index}: no frames")
    check_headers(((p, w) for f in frames for p, w in ((f.color_path, "colour image"), (f.depth_path, "depth image"))), k)
    return FrameSet(folder, layout, float(depth_scale), k, tuple(frames), notes, intrinsics_source, trajectory)
