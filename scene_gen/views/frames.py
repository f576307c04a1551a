"""`output.views: [frames]`: a scene's RGB-D frames with their labels, in the `tabletop` frame layout.

One folder per scene (`write_scene_frames`):

    frames.json              scene_gen.fusion.frames layout: intrinsics, depth_scale, per frame the colour,
                             the measured (noisy) depth and the pose fusion used (T_world_from_camera, tracked)
    color/NNNNNN.png         8-bit RGB as the sensor saw it
    depth/NNNNNN.png         16-bit measured depth, depth_scale units per metre, 0 = no measurement
    depth_clean/NNNNNN.png   16-bit noise-free depth of the true camera pose (same scale)
    instance/NNNNNN.png      16-bit instance ids: 0 = background (table, floor, room, nothing hit),
                             1..K = the scene's TO-Scene instance ids (instance_label of the cloud)
    semantic/NNNNNN.png      16-bit raw class ids (TO-Scene / NYU40 ids as in semantic_label), 0 = nothing hit
    labels.json              {"format": "tabletop.frame_labels", "version": 1, "depth_scale", per frame:
                             depth_clean, instance, semantic paths and T_world_from_camera (the true pose)}

`tabletop fuse` on the folder fuses the measured frames as the generator did (frames.json is the layout
`scene_gen.fusion.frames.write_frames` writes; `read_frames` reads it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scene_gen.fusion.frames import FRAMES_FILE, FRAMES_FORMAT, FRAMES_VERSION
from scene_gen.fusion.rgbd_images import encode_depth
from scene_gen.views.png import encode_png
from toolkit.contracts import RenderedView
from toolkit.errors import ContractError
from toolkit.io import json_dumps

LABELS_FILE = "labels.json"
LABELS_FORMAT = "tabletop.frame_labels"


def depth_scale_for(views: tuple[RenderedView, ...]) -> int:
    """Depth PNG units per metre: 10000 (0.1 mm) when every depth fits 16 bits at that scale, else 1000."""
    top = max((float(v.depth.max(initial=0.0)) for v in views), default=0.0)
    return 10000 if top * 10000 < 65535 else 1000


def fast_png(array: np.ndarray) -> bytes:
    """PNG bytes of an (H, W) uint8/uint16 or (H, W, 3) uint8 image (`scene_gen.views.png`: unfiltered, zlib 1)."""
    return encode_png(array)


def put(path: Path, data: bytes | str) -> Path:
    """Write a file inside a temporary view folder (made whole by the folder's rename, so no per-file
    rename or fsync); returns its path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        path.write_text(data)
    else:
        path.write_bytes(data)
    return path


def label_png(image: np.ndarray) -> bytes:
    """A 16-bit PNG of an int32 label image; negative values (nothing hit) become 0."""
    return fast_png(np.clip(image, 0, 65535).astype(np.uint16))


def write_scene_frames(folder: Path, measured: tuple[RenderedView, ...], clean: tuple[RenderedView, ...],
                       scale: int) -> list[Path]:
    """Write the frames folder of one scene (see the module docstring; depth at `scale` units per metre)
    into `folder`; returns the files written, frames.json last."""
    k = measured[0].camera.intrinsics
    entries, labels, files = [], [], []
    for i, (mv, cv) in enumerate(zip(measured, clean, strict=True)):
        if mv.camera.intrinsics != k:
            raise ContractError(f"{folder}: view {i} has intrinsics {mv.camera.intrinsics}, view 0 {k}; a frames folder "
                                "holds one camera model")
        rel = {sub: f"{sub}/{i:06d}.png" for sub in ("color", "depth", "depth_clean", "instance", "semantic")}
        files += [put(folder / rel["color"], fast_png(mv.color)),
                  put(folder / rel["depth"], fast_png(encode_depth(mv.depth, scale, f"view {i}"))),
                  put(folder / rel["depth_clean"], fast_png(encode_depth(cv.depth, scale, f"view {i} clean depth"))),
                  put(folder / rel["instance"], label_png(cv.instance)),
                  put(folder / rel["semantic"], label_png(cv.semantic))]
        entries.append({"name": mv.camera.name, "color": rel["color"], "depth": rel["depth"],
                        "T_world_from_camera": np.asarray(mv.camera.T_world_from_camera, np.float64).tolist()})
        labels.append({"name": cv.camera.name, "depth_clean": rel["depth_clean"], "instance": rel["instance"],
                       "semantic": rel["semantic"],
                       "T_world_from_camera": np.asarray(cv.camera.T_world_from_camera, np.float64).tolist()})
    files.append(put(folder / LABELS_FILE, json_dumps({"format": LABELS_FORMAT, "version": 1, "depth_scale": scale,
                                                       "frames": labels})))
    files.append(put(folder / FRAMES_FILE, json_dumps({
        "format": FRAMES_FORMAT, "version": FRAMES_VERSION,
        "intrinsics": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
        "depth_scale": scale, "frames": entries})))
    return files
