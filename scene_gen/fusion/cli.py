"""`tabletop fuse INPUT_DIR --out FILE.npz`: TSDF fusion of a folder of real (or recorded) RGB-D frames.

`fuse_frames(frameset, settings)` fuses a `scene_gen.fusion.frames.FrameSet` in frame order with
`TsdfFuser`; `fuse_frames_report` also says which frames were used and how long it took.

The output is a TO-Scene test-split file (`xyz` float32 (N, 3) metres world frame, `color` uint8 (N, 3))
with one extra key `normal` float32 (N, 3), written atomically; optionally the same points as PLY.
A folder whose frames have no valid depth, or a fusion with no surface points, is an error (exit 2)
and nothing is written.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scene_gen.fusion.frames import FrameSet
from scene_gen.fusion.tsdf import FusedPoints, TsdfFuser, TsdfSettings
from toolkit.cli.args import positive
from toolkit.errors import ConfigError, FormatError, OutputError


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


def fuse_frames_report(frameset: FrameSet, settings: TsdfSettings | None = None, *, progress: bool = False
                       ) -> FuseResult:
    """Fuse every frame in order with TsdfFuser(settings) (default TsdfSettings()); with `progress`, a tqdm
    bar on stderr when there are more than 10 frames. Frames with no valid depth closer than depth_max
    are left out (and reported).

    FormatError (naming the folder) when no frame has valid depth within depth_max, or when the fusion
    gives no surface points.
    """
    from tqdm import tqdm

    settings = TsdfSettings() if settings is None else settings
    t0 = time.perf_counter()
    fuser = TsdfFuser(settings)
    used, skipped, far = [], [], []
    bar = tqdm(total=len(frameset), desc="fuse", unit="frame", file=sys.stderr,
               disable=not progress or len(frameset) <= 10)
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


def fuse_frames(frameset: FrameSet, settings: TsdfSettings | None = None, *, progress: bool = False) -> FusedPoints:
    """The surface points (xyz float32 m, color uint8, normal float32; world frame, sorted by x, y, z) of a
    frame set; see `fuse_frames_report`."""
    return fuse_frames_report(frameset, settings, progress=progress).points


def _check_output(path: Path, suffix: str, option: str) -> None:
    """Refuse an output that cannot be written, before any work (nothing is created here)."""
    if path.suffix.lower() != suffix:
        raise ConfigError(f"{option} {path}: expected a {suffix} file name")
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a folder; expected a {suffix} file path")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: cannot write under {parent} (not a writable folder)")


def run_fuse(args: argparse.Namespace) -> int:
    from loaders.ply import write_scene_ply
    from scene_gen.fusion.frames import read_frames
    from toolkit.io import write_npz_atomic

    out = Path(args.out)
    ply = Path(args.ply) if args.ply else None
    _check_output(out, ".npz", "--out")
    if ply is not None:
        _check_output(ply, ".ply", "--ply")
        if ply.resolve() == out.resolve():
            raise ConfigError("--ply and --out name the same file")
    settings = TsdfSettings(voxel_size=args.voxel, trunc_voxels=args.trunc_voxels, depth_max=args.depth_max,
                            min_views=args.min_views, device=args.device)
    frames = read_frames(args.input_dir, layout=args.layout, intrinsics=args.intrinsics, depth_scale=args.depth_scale)
    total = len(frames)
    frames = frames.select(every=args.every, max_frames=args.max_frames)
    for note in frames.notes:
        print(f"note: {note}")
    result = fuse_frames_report(frames, settings, progress=not args.quiet)
    pts = result.points
    arrays = {"xyz": pts.xyz, "color": pts.color, "normal": pts.normal}
    out.parent.mkdir(parents=True, exist_ok=True)
    write_npz_atomic(out, arrays)
    written = [out]
    if ply is not None:
        ply.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_scene_ply(ply, arrays))
    print(
        f"fused {len(result.used)} frame(s) of {len(frames)} selected ({total} in {frames.folder}, layout "
        f"{frames.layout}, depth scale {frames.depth_scale:g}/m): {len(result.skipped)} skipped with no valid depth"
        + (f", {len(result.out_of_range)} with depth only beyond --depth-max" if result.out_of_range else "")
        + f", {len(pts.xyz)} points in {result.seconds:.2f} s"
    )
    for path in written:
        print(f"wrote {path}")
    return 0


def register_fuse(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fuse",
        help="TSDF-fuse a folder of RGB-D frames (tabletop, TUM or Redwood layout) into a TO-Scene test-split .npz",
        description="Fuse a folder of RGB-D frames (8-bit colour, 16-bit depth PNG, intrinsics, T_world_from_camera) "
        "with Open3D's VoxelBlockGrid in frame order. Layouts: tabletop (frames.json, as `write_frames` makes), "
        "tum (rgb.txt, depth.txt, groundtruth.txt; depth 5000/m), redwood (color/, depth/, one *.log trajectory, "
        "camera_intrinsic.json; depth 1000/m). Writes xyz, color and normal to --out (a TO-Scene test-split .npz).",
    )
    p.add_argument("input_dir", metavar="INPUT_DIR", help="folder of RGB-D frames")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="output TO-Scene test-split .npz (xyz, color, normal)")
    p.add_argument("--layout", choices=("auto", "tabletop", "tum", "redwood"), default="auto",
                   help="folder layout (default: detected)")
    p.add_argument("--intrinsics", default=None, metavar="JSON|fr1|fr2|fr3",
                   help="intrinsics: a JSON file {fx, fy, cx, cy[, width, height]} (or Open3D's camera_intrinsic.json "
                   "format), or a TUM Freiburg calibration fr1|fr2|fr3 (default: the layout's)")
    p.add_argument("--depth-scale", type=positive(float), default=None, metavar="S",
                   help="depth PNG units per metre (default: the layout's: frames.json, TUM 5000, Redwood 1000)")
    p.add_argument("--voxel", type=positive(float), default=0.004, help="voxel size in metres (default 0.004)")
    p.add_argument("--trunc-voxels", type=positive(float), default=2.0,
                   help="truncation distance in voxels (default 2)")
    p.add_argument("--depth-max", type=positive(float), default=3.0,
                   help="ignore depth beyond this many metres (default 3.0)")
    p.add_argument("--min-views", type=positive(int), default=1,
                   help="keep surface points seen by at least this many frames (default 1)")
    p.add_argument("--device", default="CPU:0", help="Open3D device, CPU:0 or CUDA:0 (default CPU:0)")
    p.add_argument("--ply", default=None, metavar="FILE.ply", help="also write the points as a PLY file")
    p.add_argument("--every", type=positive(int), default=1, metavar="N", help="use every N-th frame (default 1)")
    p.add_argument("--max-frames", type=positive(int), default=None, metavar="N",
                   help="use at most N frames (after --every)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_fuse)
