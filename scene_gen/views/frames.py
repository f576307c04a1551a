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

`tabletop fuse` on the folder fuses the measured frames as the generator did.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scene_gen.fusion.frames import write_frames
from scene_gen.fusion.rgbd_images import encode_depth, png_bytes
from toolkit.contracts import RenderedView
from toolkit.io import ensure_writable_dir, write_bytes_atomic, write_json_atomic

LABELS_FILE = "labels.json"
LABELS_FORMAT = "tabletop.frame_labels"


def depth_scale_for(views: tuple[RenderedView, ...]) -> int:
    """Depth PNG units per metre: 10000 (0.1 mm) when every depth fits 16 bits at that scale, else 1000."""
    top = max((float(v.depth.max(initial=0.0)) for v in views), default=0.0)
    return 10000 if top * 10000 < 65535 else 1000


def label_png(image: np.ndarray) -> bytes:
    """A 16-bit PNG of an int32 label image; negative values (nothing hit) become 0."""
    return png_bytes(np.clip(image, 0, 65535).astype(np.uint16))


def write_scene_frames(folder: Path, measured: tuple[RenderedView, ...], clean: tuple[RenderedView, ...]) -> list[Path]:
    """Write the frames folder of one scene (see the module docstring); returns the files written."""
    scale = depth_scale_for(measured + clean)
    for sub in ("depth_clean", "instance", "semantic"):
        ensure_writable_dir(folder / sub)
    entries, files = [], []
    for i, (_mv, cv) in enumerate(zip(measured, clean, strict=True)):
        rel = {sub: f"{sub}/{i:06d}.png" for sub in ("depth_clean", "instance", "semantic")}
        write_bytes_atomic(folder / rel["depth_clean"], png_bytes(encode_depth(cv.depth, scale, f"view {i} clean depth")))
        write_bytes_atomic(folder / rel["instance"], label_png(cv.instance))
        write_bytes_atomic(folder / rel["semantic"], label_png(cv.semantic))
        files += [folder / r for r in rel.values()]
        entries.append({"name": cv.camera.name, **rel,
                        "T_world_from_camera": np.asarray(cv.camera.T_world_from_camera, np.float64).tolist()})
    files.append(write_json_atomic(folder / LABELS_FILE, {"format": LABELS_FORMAT, "version": 1, "depth_scale": scale,
                                                          "frames": entries}))
    index = write_frames(measured, folder, depth_scale=scale)
    files += [folder / f"{sub}/{i:06d}.png" for i in range(len(measured)) for sub in ("color", "depth")]
    files.append(Path(index))
    return files
