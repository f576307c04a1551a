"""TSDF fusion of a `scene_gen.fusion.frameset.FrameSet` in frame order: `fuse_frames_report` / `fuse_frames`.

The points come out in the frames' world frame (the trajectory's); `scene_gen.fusion.level` moves them
into TO-Scene's. A folder whose frames have no valid depth, or a fusion with no surface points, is a
FormatError naming the folder.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from scene_gen.fusion.frameset import FrameSet
from scene_gen.fusion.tsdf import FusedPoints, TsdfFuser, TsdfSettings
from toolkit.errors import FormatError
from toolkit.progress import ProgressMode
from toolkit.progress import progress as make_progress


@dataclass(frozen=True, eq=False)
class FuseResult:
    """A fused frame set.

    points: the surface (world frame). used: names of the frames integrated. skipped: frames without any
    valid depth (all 0). out_of_range: frames whose valid depth all lies at or beyond depth_max.
    seconds: wall time of reading and fusing the frames.
    """

    points: FusedPoints
    used: tuple[str, ...]
    skipped: tuple[str, ...]
    out_of_range: tuple[str, ...]
    seconds: float


def fuse_frames_report(frameset: FrameSet, settings: TsdfSettings | None = None, *,
                       progress: ProgressMode | bool = False) -> FuseResult:
    """Fuse every frame in order with TsdfFuser(settings) (default TsdfSettings()); `progress` is a
    `toolkit.progress` mode (True = "auto"), shown for more than 10 frames only. Frames with no valid depth
    closer than depth_max are left out (and reported).

    FormatError (naming the folder) when no frame has valid depth within depth_max, or when the fusion
    gives no surface points.
    """
    settings = TsdfSettings() if settings is None else settings
    t0 = time.perf_counter()
    fuser = TsdfFuser(settings)
    used, skipped, far = [], [], []
    bar = make_progress(total=len(frameset), desc="fuse", unit="frame", mode=progress, min_total=11)
    try:
        for i, frame in enumerate(frameset.frames):
            view = frameset.load(i)
            if fuser.integrate(view):  # False: no depth within (0, depth_max)
                used.append(frame.name)
            else:
                (far if np.any(view.depth > 0) else skipped).append(frame.name)
            bar.update(1)
    finally:
        bar.close()
    s = settings
    if not used:
        why = "has valid depth (every depth pixel is 0)" if not far else (
            f"has valid depth closer than depth_max {s.depth_max} m ({len(far)} only beyond it, "
            f"{len(skipped)} all 0)")
        raise FormatError(f"{frameset.folder}: none of the {len(frameset)} frame(s) {why}; nothing to fuse")
    points = fuser.extract()
    if len(points.xyz) == 0:
        raise FormatError(
            f"{frameset.folder}: fusing {len(used)} frame(s) gave no surface points (depth_max {s.depth_max} m, "
            f"min_views {s.min_views}, voxel {s.voxel_size} m); check the depth scale, depth_max and min_views"
        )
    return FuseResult(points, tuple(used), tuple(skipped), tuple(far), time.perf_counter() - t0)


def fuse_frames(frameset: FrameSet, settings: TsdfSettings | None = None, *,
                progress: ProgressMode | bool = False) -> FusedPoints:
    """The surface points (xyz float32 m, color uint8, normal float32; world frame, sorted by x, y, z) of a
    frame set; see `fuse_frames_report`."""
    return fuse_frames_report(frameset, settings, progress=progress).points
