"""`tabletop fuse INPUT_DIR --out FILE.npz`: TSDF fusion of a folder of real (or recorded) RGB-D frames.

Steps: read the folder (`scene_gen.fusion.frames.read_frames`: which trajectory and intrinsics files,
`--trajectory` / `--intrinsics` win), fuse (`scene_gen.fusion.frames_fusion`, after the depth pre-filter
of `--depth-filter`, `scene_gen.fusion.depth_filter`), level (`--level`, on by default:
`scene_gen.fusion.level`, the support plane to z = `--plane-height` with its normal +z), write.

The output is a TO-Scene test-split file, written atomically: `xyz` float32 (N, 3) metres, `color` uint8
(N, 3), plus `normal` float32 (N, 3) unit normals and `T_world_from_trajectory` float64 (4, 4), the
levelling applied (p_out = T @ p_trajectory; the identity with `--no-level`); the TO-Scene reader knows
both keys. `--ply` writes the same arrays as PLY (the transform in its toscene comment). The summary names the
intrinsics (file, or "built-in default <name>"), the depth scale, the trajectory, the filter and the
levelling. A folder whose frames have no valid depth, a fusion with no surface points, or `--level`
without a support plane is an error (exit 2) and nothing is written.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from scene_gen.fusion.depth_filter import FILTER_CHOICES, describe_filter, filter_settings
from scene_gen.fusion.frames_fusion import FuseResult, fuse_frames, fuse_frames_report
from scene_gen.fusion.frameset import FrameSet
from scene_gen.fusion.level import Level, LevelError, LevelSettings
from scene_gen.fusion.tsdf import TsdfSettings
from toolkit.cli.args import positive
from toolkit.errors import ConfigError, FormatError
from toolkit.io import check_output_file
from toolkit.progress import add_progress_flags, progress_mode, say

__all__ = ["TRANSFORM_KEY", "FuseResult", "fuse_frames", "fuse_frames_report", "register_fuse", "run_fuse"]

#: The output key holding the levelling transform (4, 4) float64.
TRANSFORM_KEY = "T_world_from_trajectory"


def _check_output(path: Path, suffix: str, option: str) -> None:
    """Refuse an output that cannot be written, before any work (nothing is created here)."""
    check_output_file(path, suffix, option)


def _matrix_text(T: np.ndarray) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in np.asarray(T)) + "]"


def _intrinsics_text(frames: FrameSet) -> str:
    k = frames.intrinsics
    return (f"{frames.intrinsics_source} ({k.width}x{k.height}, fx {k.fx:g}, fy {k.fy:g}, cx {k.cx:g}, "
            f"cy {k.cy:g})")


def level_lines(level: Level, settings: LevelSettings) -> list[str]:
    """The summary's lines about a levelling."""
    p = level.plane
    gap = level.gap_above()
    if len(level.planes) > 1:
        which = (f"the lowest of {len(level.planes)} horizontal planes (the next {gap:.3f} m above it): the floor "
                 f"-> z = {settings.plane_height:g}")
    else:
        which = (f"the only horizontal plane found, moved to z = {settings.plane_height:g}; if it is a table top and "
                 "not the floor, the floor is not at z = 0 (pass --plane-height with the table's height)")
    return [
        f"level: support plane = {which}; {level.inliers} points within {settings.distance * 1e3:g} mm of it "
        f"(rms {level.rms * 1e3:.2f} mm), normal {np.round(p.normal, 4).tolist()} in the trajectory frame "
        f"({level.tilt_deg:.1f} degrees from its +z; gravity cue: {level.cue})",
        f"level: {TRANSFORM_KEY} = {_matrix_text(level.T_world_from_trajectory)} (stored in the output)",
    ]


def run_fuse(args: argparse.Namespace) -> int:
    from loaders.ply import write_scene_ply
    from scene_gen.fusion.frames import read_frames
    from scene_gen.fusion.level import apply_level, find_level
    from toolkit.io import write_npz_atomic

    out = Path(args.out)
    ply = Path(args.ply) if args.ply else None
    _check_output(out, ".npz", "--out")
    if ply is not None:
        _check_output(ply, ".ply", "--ply")
        if ply.resolve() == out.resolve():
            raise ConfigError("--ply and --out name the same file")
    if not args.level and args.plane_height is not None:
        raise ConfigError("--plane-height given with --no-level (no plane is moved); drop one of them")
    filt = filter_settings(args.depth_filter, args.filter_kernel, args.filter_sigma, args.filter_spatial_sigma)
    settings = replace(TsdfSettings(voxel_size=args.voxel, trunc_voxels=args.trunc_voxels, depth_max=args.depth_max,
                                    min_views=args.min_views, device=args.device), **filt)
    level_settings = LevelSettings(distance=args.level_distance, plane_height=args.plane_height or 0.0)
    frames = read_frames(args.input_dir, layout=args.layout, intrinsics=args.intrinsics, depth_scale=args.depth_scale,
                         trajectory=args.trajectory)
    total = len(frames)
    frames = frames.select(every=args.every, max_frames=args.max_frames)
    for note in frames.notes:
        say(args, f"note: {note}")
    result = fuse_frames_report(frames, settings, progress=progress_mode(args))
    pts = result.points
    xyz, normal = pts.xyz, pts.normal
    level = None
    if args.level:
        used = set(result.used)
        cams = np.stack([f.camera.T_world_from_camera for f in frames.frames if f.name in used])
        try:
            level = find_level(xyz, cams, level_settings, normals=normal)
        except LevelError as exc:
            raise FormatError(f"{frames.folder}: --level {exc}; pass --no-level to keep the trajectory's frame") from None
        xyz, normal = apply_level(level.T_world_from_trajectory, xyz, normal)
        order = np.lexsort((xyz[:, 2], xyz[:, 1], xyz[:, 0]))  # sorted by x, y, z as unlevelled output is
        xyz, color, normal = xyz[order], pts.color[order], normal[order]
    else:
        color = pts.color
    T = level.T_world_from_trajectory if level is not None else np.eye(4)
    arrays = {"xyz": xyz, "color": color, "normal": normal, TRANSFORM_KEY: np.asarray(T, np.float64)}
    out.parent.mkdir(parents=True, exist_ok=True)
    write_npz_atomic(out, arrays)
    written = [out]
    if ply is not None:
        ply.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_scene_ply(ply, arrays))
    scale_from = "--depth-scale" if args.depth_scale is not None else (
        "frames.json" if frames.layout == "tabletop" else f"the {frames.layout} layout's")
    say(args,
        f"fused {len(result.used)} frame(s) of {len(frames)} selected ({total} in {frames.folder}, layout "
        f"{frames.layout}, depth scale {frames.depth_scale:g}/m): {len(result.skipped)} skipped with no valid depth"
        + (f", {len(result.out_of_range)} with depth only beyond --depth-max" if result.out_of_range else "")
        + f", {len(pts.xyz)} points in {result.seconds:.2f} s")
    say(args, f"intrinsics: {_intrinsics_text(frames)}")
    say(args, f"depth scale: {frames.depth_scale:g} units per metre ({scale_from})")
    say(args, f"trajectory: {frames.trajectory}")
    say(args, f"depth filter: {describe_filter(filt)}")
    if level is not None:
        for line in level_lines(level, level_settings):
            say(args, line)
    else:
        say(args, f"level: off (--no-level): the cloud keeps the trajectory's frame ({TRANSFORM_KEY} = identity)")
    for path in written:
        say(args, f"wrote {path}")
    return 0


def register_fuse(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fuse",
        help="TSDF-fuse a folder of RGB-D frames (tabletop, TUM or Redwood layout) into a levelled TO-Scene .npz",
        description="Fuse a folder of RGB-D frames (8-bit colour, 16-bit depth PNG, intrinsics, T_world_from_camera) "
        "with Open3D's VoxelBlockGrid in frame order, then level it: the support plane (the lowest horizontal plane, "
        "found by RANSAC) to z = 0 with its normal +z. Layouts: tabletop (frames.json, as `write_frames` makes), tum "
        "(rgb.txt, depth.txt, groundtruth.txt; depth 5000/m), redwood (color/, depth/, a *.log trajectory, "
        "camera_intrinsic.json or another single intrinsics JSON; depth 1000/m). Writes xyz, color, normal and "
        f"{TRANSFORM_KEY} to --out (a TO-Scene test-split .npz).",
    )
    p.add_argument("input_dir", metavar="INPUT_DIR", help="folder of RGB-D frames")
    p.add_argument("--out", required=True, metavar="FILE.npz",
                   help=f"output TO-Scene test-split .npz (xyz, color, normal, {TRANSFORM_KEY})")
    p.add_argument("--layout", choices=("auto", "tabletop", "tum", "redwood"), default="auto",
                   help="folder layout (default: detected)")
    p.add_argument("--trajectory", default=None, metavar="FILE",
                   help="the camera poses: a Redwood *.log (redwood) or a groundtruth.txt-format file (tum); "
                   "needed when a redwood folder holds several *.log files (default: the folder's only one)")
    p.add_argument("--intrinsics", default=None, metavar="JSON|fr1|fr2|fr3",
                   help="intrinsics: a JSON file {fx, fy, cx, cy[, width, height]} (or Open3D's PinholeCameraIntrinsic "
                   "layout), or a TUM Freiburg calibration fr1|fr2|fr3 (default: the layout's; redwood: "
                   "camera_intrinsic.json, else the folder's one intrinsics JSON, else the built-in default)")
    p.add_argument("--depth-scale", type=positive(float), default=None, metavar="S",
                   help="depth PNG units per metre (default: the layout's: frames.json, TUM 5000, Redwood 1000)")
    p.add_argument("--voxel", type=positive(float), default=0.004, help="voxel size in metres (default 0.004)")
    p.add_argument("--trunc-voxels", type=positive(float), default=2.0,
                   help="truncation distance in voxels (default 2)")
    p.add_argument("--depth-max", type=positive(float), default=3.0,
                   help="ignore depth beyond this many metres (default 3.0)")
    p.add_argument("--min-views", type=positive(int), default=1,
                   help="keep surface points seen by at least this many frames (default 1)")
    p.add_argument("--depth-filter", choices=FILTER_CHOICES, default="bilateral",
                   help="depth pre-filter: bilateral (default; kernel 5, sigma 0.03 1/m, spatial 2 px, the generator's), "
                   "strong (7, 0.06, 3), off")
    p.add_argument("--filter-kernel", type=positive(int), default=None, metavar="PX",
                   help="bilateral window in pixels, odd (default: the preset's)")
    p.add_argument("--filter-sigma", type=positive(float), default=None, metavar="INV_M",
                   help="bilateral value sigma in inverse depth, 1/m (default: the preset's)")
    p.add_argument("--filter-spatial-sigma", type=positive(float), default=None, metavar="PX",
                   help="bilateral spatial sigma in pixels (default: the preset's)")
    p.add_argument("--level", action=argparse.BooleanOptionalAction, default=True,
                   help="move the cloud into TO-Scene's frame: the support plane (the lowest horizontal plane, the "
                   "floor when one is visible) to z = --plane-height with its normal +z (default: on; --no-level "
                   "keeps the trajectory's frame)")
    p.add_argument("--plane-height", type=float, default=None, metavar="M",
                   help="z of the support plane after levelling (default 0; for a scan that sees only a table top, "
                   "the table's height puts the unseen floor at z = 0)")
    p.add_argument("--level-distance", type=positive(float), default=0.01, metavar="M",
                   help="RANSAC inlier distance of the support plane in metres (default 0.01)")
    p.add_argument("--device", default="CPU:0", help="Open3D device, CPU:0 or CUDA:0 (default CPU:0)")
    p.add_argument("--ply", default=None, metavar="FILE.ply", help="also write the points as a PLY file")
    p.add_argument("--every", type=positive(int), default=1, metavar="N", help="use every N-th frame (default 1)")
    p.add_argument("--max-frames", type=positive(int), default=None, metavar="N",
                   help="use at most N frames (after --every)")
    add_progress_flags(p)
    p.set_defaults(func=run_fuse)
