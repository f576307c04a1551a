"""The Redwood / Open3D reconstruction-system layout (as Open3D's RGB-D sample folders ship it).

    color/ (or image/)   *.jpg | *.png, 8-bit colour
    depth/               *.png, 16-bit depth in mm (depth scale 1000), registered to colour
    *.log                trajectory: per frame a line "i j k", then the 4 rows of T_world_from_camera
    camera_intrinsic.json  Open3D PinholeCameraIntrinsic JSON {width, height, intrinsic_matrix column-major}

Colour and depth are paired in name order. Which trajectory: `trajectory=` (any path) wins; else the
folder's one *.log. Several *.log files (Open3D's samples hold the trajectory and an `odometry.log` of the
same format, which no content check can tell apart) are an error naming them all: pass --trajectory.
Which intrinsics: `intrinsics=` wins; else `scene_gen.fusion.intrinsics.find_intrinsics_file` (the
folder's camera_intrinsic.json, else its one intrinsics JSON of any name, else an error listing several);
with no intrinsics file at all, Open3D's PrimeSense default, named as the built-in default in the summary.
"""

from __future__ import annotations

import os
from pathlib import Path

from scene_gen.fusion.frameset import Frame, FrameSet, finish_frameset
from scene_gen.fusion.intrinsics import (
    DEFAULT_INTRINSICS_NAME,
    IntrinsicsSpec,
    default_intrinsics,
    describe_spec,
    find_intrinsics_file,
    load_json,
    parse_intrinsics,
    resolve_intrinsics,
)
from scene_gen.fusion.poses import make_camera, read_log_trajectory
from scene_gen.fusion.rgbd_images import image_size
from toolkit.errors import FormatError

#: Depth PNG units per metre of Redwood / Open3D folders (mm).
REDWOOD_DEPTH_SCALE = 1000.0
COLOR_SUFFIXES = (".png", ".jpg", ".jpeg")


def color_dir(folder: Path) -> Path | None:
    for name in ("color", "image"):
        if (folder / name).is_dir():
            return folder / name
    return None


def log_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.log") if p.is_file())


def choose_trajectory(folder: Path, trajectory: str | os.PathLike[str] | None) -> Path:
    """The trajectory file to read: `trajectory` if given (it must exist), else the folder's only *.log;
    FormatError when there is none or several (naming each)."""
    if trajectory is not None:
        path = Path(trajectory)
        if not path.is_file():
            raise FormatError(f"{path}: trajectory file not found (--trajectory expects a Redwood *.log file)")
        return path
    logs = log_files(folder)
    if not logs:
        raise FormatError(f"{folder}: no *.log trajectory (the redwood layout needs one, T_world_from_camera per "
                          "frame; or pass --trajectory FILE)")
    if len(logs) > 1:
        raise FormatError(
            f"{folder}: several *.log files ({', '.join(p.name for p in logs)}), e.g. a trajectory and an odometry "
            "log of the same format; pass --trajectory FILE to say which holds the camera poses"
        )
    return logs[0]


def read_redwood(folder: Path, intrinsics: IntrinsicsSpec, depth_scale: float | None,
                 trajectory: str | os.PathLike[str] | None = None) -> FrameSet:
    """The frames of a Redwood / Open3D folder (see the module docstring)."""
    cdir, depth_dir = color_dir(folder), folder / "depth"
    if cdir is None or not depth_dir.is_dir():
        raise FormatError(f"{folder}: the redwood layout needs color/ (or image/) and depth/ folders")
    colors = sorted(p for p in cdir.iterdir() if p.is_file() and p.suffix.lower() in COLOR_SUFFIXES)
    depths = sorted(p for p in depth_dir.iterdir() if p.is_file() and p.suffix.lower() == ".png")
    if not colors:
        raise FormatError(f"{cdir}: no colour images (expected *.jpg or *.png)")
    if not depths:
        raise FormatError(f"{depth_dir}: no depth images (expected 16-bit *.png)")
    if len(colors) != len(depths):
        raise FormatError(f"{folder}: {len(colors)} colour image(s) in {cdir.name}/ but {len(depths)} depth "
                          "image(s) in depth/; frames pair them in name order")
    log = choose_trajectory(folder, trajectory)
    poses = read_log_trajectory(log)
    if len(poses) != len(colors):
        raise FormatError(f"{log}: {len(poses)} pose(s) for {len(colors)} frame(s); expected one pose per frame")
    notes: tuple[str, ...] = ()
    k = resolve_intrinsics(intrinsics, image_size(depths[0]) if intrinsics is not None else None)
    if k is not None:
        source = describe_spec(intrinsics)
    else:
        found, notes = find_intrinsics_file(folder)
        if found is not None:
            k = parse_intrinsics(load_json(found, "camera intrinsics"), image_size(depths[0]), str(found))
            source = f"file {found}"
        else:
            k, source = default_intrinsics(), DEFAULT_INTRINSICS_NAME
    frames = [Frame(c.stem, c, d, make_camera(c.stem, k, T, f"{log}: entry {i}"))
              for i, (c, d, T) in enumerate(zip(colors, depths, poses, strict=True))]
    return finish_frameset(folder, "redwood", depth_scale or REDWOOD_DEPTH_SCALE, k, frames, notes, log, source, log)
