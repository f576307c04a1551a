"""Folders of RGB-D frames: read three on-disk layouts as posed views (`read_frames`), and write our own.

A frame is an 8-bit RGB colour image (PNG/JPG), a 16-bit single-channel depth PNG in `depth_scale`
units per metre (0 = no measurement, registered to the colour image: same size, same camera), the
pinhole intrinsics (OpenCV: pixel centres at integer coordinates) and the pose T_world_from_camera
(4x4, metres, camera axes OpenCV: +x right, +y down, +z forward).

Layouts (`read_frames(folder, layout="auto")` detects them in this order):

* `tabletop` (ours, `write_frames`): `frames.json` =
  {"format": "tabletop.rgbd_frames", "version": 1, "intrinsics": {width, height, fx, fy, cx, cy},
  "depth_scale": <units per metre>, "frames": [{"name", "color": "color/000000.png",
  "depth": "depth/000000.png", "T_world_from_camera": 4x4 nested list}]}.
* `tum` (TUM RGB-D benchmark): `scene_gen.fusion.tum`.
* `redwood` (Open3D reconstruction system / Redwood): `scene_gen.fusion.redwood` (which *.log trajectory
  and which intrinsics file are used, and when that is an error).

The modules: `frameset` (Frame, FrameSet), `rgbd_images` (image reading, depth decoding), `intrinsics`,
`poses` (checks, quaternions, .log files), `tum`, `redwood`, and this one (our layout, detection, entry).
Every problem with the input (missing file, image size != intrinsics, depth not 16-bit, unreadable
pose line, no frames, ambiguous trajectory or intrinsics files) raises a FormatError naming the file and
what was expected. Fusion of a FrameSet: `scene_gen.fusion.cli.fuse_frames`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from scene_gen.fusion.frameset import Frame, FrameSet, finish_frameset
from scene_gen.fusion.intrinsics import (
    DEFAULT_INTRINSICS,
    DEFAULT_INTRINSICS_NAME,
    DEFAULT_SIZE,
    FREIBURG_INTRINSICS,
    IntrinsicsSpec,
    describe_spec,
    load_json,
    number,
    parse_intrinsics,
    resolve_intrinsics,
)
from scene_gen.fusion.poses import check_pose, make_camera, quaternion_matrix, read_log_trajectory
from scene_gen.fusion.redwood import REDWOOD_DEPTH_SCALE, color_dir, log_files, read_redwood
from scene_gen.fusion.rgbd_images import decode_depth, encode_depth, png_bytes, read_color, read_depth_png
from scene_gen.fusion.tum import TUM_DEPTH_SCALE, TUM_MAX_DIFFERENCE, associate, read_tum
from toolkit.contracts import CameraIntrinsics, RenderedView
from toolkit.errors import ContractError, FormatError
from toolkit.io import ensure_writable_dir, write_bytes_atomic, write_json_atomic

__all__ = [
    "DEFAULT_DEPTH_SCALE", "DEFAULT_INTRINSICS", "DEFAULT_INTRINSICS_NAME", "DEFAULT_SIZE", "FREIBURG_INTRINSICS",
    "FRAMES_FILE", "FRAMES_FORMAT", "FRAMES_VERSION", "LAYOUTS", "TUM_MAX_DIFFERENCE", "Frame", "FrameSet",
    "associate", "decode_depth", "detect_layout", "encode_depth", "quaternion_matrix", "read_color",
    "read_depth_png", "read_frames", "read_log_trajectory", "resolve_intrinsics", "write_frames",
]

FRAMES_FORMAT = "tabletop.rgbd_frames"
FRAMES_VERSION = 1
FRAMES_FILE = "frames.json"
LAYOUTS = ("tabletop", "tum", "redwood")
#: Default depth units per metre of each layout (tabletop files state theirs in frames.json).
DEFAULT_DEPTH_SCALE = {"tabletop": 10000.0, "tum": TUM_DEPTH_SCALE, "redwood": REDWOOD_DEPTH_SCALE}
_LAYOUT_NEEDS = (
    "tabletop (frames.json), tum (rgb.txt and depth.txt, plus groundtruth.txt), redwood (color/ and depth/ "
    "folders and a *.log trajectory or --trajectory, plus camera_intrinsic.json or --intrinsics)"
)


def write_frames(views: Iterable[RenderedView], folder: str | os.PathLike[str], depth_scale: float = 10000) -> Path:
    """Write views as a `tabletop` frame folder; returns the path of its frames.json.

    Colour goes to color/NNNNNN.png (8-bit RGB), depth to depth/NNNNNN.png (16-bit, rounded to the
    nearest 1/depth_scale m; 0 = invalid), poses at full float64 precision. Each file is written
    atomically, frames.json last, so a folder with a frames.json is complete. All views must share
    one set of intrinsics. Labels and normals are not written.
    """
    scale = float(depth_scale)
    if not (math.isfinite(scale) and scale > 0):
        raise ContractError(f"write_frames: depth_scale must be a finite number > 0, got {depth_scale}")
    root = ensure_writable_dir(folder)
    ensure_writable_dir(root / "color")
    ensure_writable_dir(root / "depth")
    intrinsics: CameraIntrinsics | None = None
    entries = []
    for i, view in enumerate(views):
        k = view.camera.intrinsics
        if intrinsics is None:
            intrinsics = k
        elif k != intrinsics:
            raise ContractError(
                f"write_frames: view {i} ({view.camera.name!r}) has intrinsics {k} but view 0 has {intrinsics}; "
                "a frame folder holds one camera model"
            )
        color_rel, depth_rel = f"color/{i:06d}.png", f"depth/{i:06d}.png"
        raw = encode_depth(view.depth, scale, f"write_frames: view {i} ({view.camera.name!r})")
        write_bytes_atomic(root / color_rel, png_bytes(np.ascontiguousarray(view.color)))
        write_bytes_atomic(root / depth_rel, png_bytes(raw))
        entries.append({
            "name": view.camera.name,
            "color": color_rel,
            "depth": depth_rel,
            "T_world_from_camera": np.asarray(view.camera.T_world_from_camera, np.float64).tolist(),
        })
    if intrinsics is None:
        raise ContractError("write_frames: no views to write")
    k = intrinsics
    doc = {
        "format": FRAMES_FORMAT,
        "version": FRAMES_VERSION,
        "intrinsics": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
        "depth_scale": int(scale) if scale.is_integer() else scale,
        "frames": entries,
    }
    return write_json_atomic(root / FRAMES_FILE, doc)


def _read_tabletop(folder: Path, intrinsics: IntrinsicsSpec, depth_scale: float | None) -> FrameSet:
    """The frames of a `tabletop` folder (frames.json); `intrinsics` / `depth_scale` override the file's."""
    path = folder / FRAMES_FILE
    doc = load_json(path, "frames.json (the tabletop layout's index)")
    if not isinstance(doc, dict):
        raise FormatError(f"{path}: expected a JSON object")
    if doc.get("format") != FRAMES_FORMAT:
        raise FormatError(f"{path}: 'format' is {doc.get('format')!r}; expected {FRAMES_FORMAT!r}")
    if doc.get("version") != FRAMES_VERSION:
        raise FormatError(f"{path}: 'version' is {doc.get('version')!r}; this reader knows version {FRAMES_VERSION}")
    k = resolve_intrinsics(intrinsics)
    source = describe_spec(intrinsics) if k is not None else f"file {path} ('intrinsics')"
    if k is None:
        if "intrinsics" not in doc:
            raise FormatError(f"{path}: missing 'intrinsics' ({{width, height, fx, fy, cx, cy}})")
        k = parse_intrinsics(doc["intrinsics"], None, f"{path}: 'intrinsics'")
    if depth_scale is None:
        if "depth_scale" not in doc:
            raise FormatError(f"{path}: missing 'depth_scale' (depth PNG units per metre)")
        depth_scale = number(doc["depth_scale"], f"{path}: 'depth_scale'")
    entries = doc.get("frames")
    if not isinstance(entries, list):
        raise FormatError(f"{path}: 'frames' must be a list of {{name, color, depth, T_world_from_camera}}")
    frames = []
    for i, entry in enumerate(entries):
        where = f"{path}: frames[{i}]"
        if not isinstance(entry, dict):
            raise FormatError(f"{where}: expected an object with name, color, depth, T_world_from_camera")
        missing = [key for key in ("color", "depth", "T_world_from_camera") if key not in entry]
        if missing:
            raise FormatError(f"{where}: missing {', '.join(repr(m) for m in missing)}")
        for key in ("color", "depth"):
            if not isinstance(entry[key], str):
                raise FormatError(f"{where}: {key!r} must be a path relative to the folder, got {entry[key]!r}")
        try:
            T = np.array(entry["T_world_from_camera"], np.float64)
        except (TypeError, ValueError):
            raise FormatError(f"{where}: 'T_world_from_camera' must be a 4x4 list of numbers") from None
        T = check_pose(T, f"{where}: 'T_world_from_camera'")
        name = str(entry.get("name", f"frame{i:06d}"))
        frames.append(Frame(name, folder / entry["color"], folder / entry["depth"],
                            make_camera(name, k, T, f"{where}: 'T_world_from_camera'")))
    return finish_frameset(folder, "tabletop", float(depth_scale), k, frames, (), path, source, path)


def detect_layout(folder: str | os.PathLike[str], trajectory: str | os.PathLike[str] | None = None) -> str:
    """"tabletop", "tum" or "redwood" from the files in `folder` (with a `trajectory` given, a redwood folder
    needs no *.log of its own); FormatError when none fits."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FormatError(f"{folder}: not a folder (expected a folder of RGB-D frames)")
    if (folder / FRAMES_FILE).is_file():
        return "tabletop"
    if (folder / "rgb.txt").is_file() and (folder / "depth.txt").is_file():
        return "tum"
    if color_dir(folder) is not None and (folder / "depth").is_dir() and (trajectory is not None or log_files(folder)):
        return "redwood"
    raise FormatError(f"{folder}: cannot tell the layout of this frame folder; expected one of {_LAYOUT_NEEDS}")


def read_frames(folder: str | os.PathLike[str], layout: str = "auto", intrinsics: IntrinsicsSpec = None,
                depth_scale: float | None = None, trajectory: str | os.PathLike[str] | None = None) -> FrameSet:
    """The frames of a folder in one of LAYOUTS ("auto" detects it); images are read lazily.

    intrinsics: overrides the layout's (see `resolve_intrinsics`). depth_scale: depth units per metre,
    overrides the layout's (tabletop: frames.json; tum 5000; redwood 1000). trajectory: the poses file
    (redwood: a *.log, tum: a groundtruth.txt-format file); the tabletop layout keeps its poses in
    frames.json and refuses one. Image headers (size, bit depth) of every frame are checked here, so a
    bad frame fails before fusion starts.
    """
    folder = Path(folder)
    if layout == "auto":
        layout = detect_layout(folder, trajectory)
    elif layout not in LAYOUTS:
        raise FormatError(f"layout {layout!r} is unknown; expected auto or one of {', '.join(LAYOUTS)}")
    elif not folder.is_dir():
        raise FormatError(f"{folder}: not a folder (expected a folder of RGB-D frames)")
    if depth_scale is not None:
        depth_scale = float(depth_scale)
        if not (math.isfinite(depth_scale) and depth_scale > 0):
            raise FormatError(f"depth_scale must be a finite number > 0, got {depth_scale}")
    if layout == "tabletop":
        if trajectory is not None:
            raise FormatError(f"{folder / FRAMES_FILE}: the tabletop layout keeps its poses in frames.json; "
                              f"--trajectory {trajectory} is for redwood and tum folders")
        return _read_tabletop(folder, intrinsics, depth_scale)
    reader = read_tum if layout == "tum" else read_redwood
    return reader(folder, intrinsics, depth_scale, trajectory)
