"""Reading a scene's `grasps.npz` (written by `scene_gen.grasping.labels`), checked; no torch.

One reader for every user of the file: the torch dataset (`loaders.torch.grasps`) and `tabletop grasp
validate --grasps grasps.npz` (`scene_gen.grasping`). Fields: pose (G, 4, 4) T_world_from_grasp, width /
instance / success / reason (G,), contact_indices + contact_offsets (CSR, G + 1 offsets), and scalars such
as format and gripper_hash (see scene_gen/grasping/labels.py).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from toolkit.errors import FormatError

GRASPS_FORMAT = "tabletop.scene_grasps"
#: Fields every grasps.npz holds.
REQUIRED = ("pose", "width", "instance", "success", "reason", "contact_indices", "contact_offsets")


def read_grasps_npz(path: str | os.PathLike[str], points: int | None = None,
                    required: tuple[str, ...] = REQUIRED) -> dict[str, np.ndarray]:
    """The arrays of a grasps.npz; FormatError naming the file and the field that is missing or wrong.
    `points`: the cloud's point count (contact indices must index it). `required`: fields beyond which the
    caller needs (REQUIRED is always checked)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise FormatError(f"{path}: cannot read grasps ({exc})") from exc
    fmt = np.asarray(a.get("format", ""))
    if fmt.size != 1 or fmt.reshape(-1)[0].item() != GRASPS_FORMAT:
        raise FormatError(f"{path}: field 'format' must be {GRASPS_FORMAT!r}")
    for key in dict.fromkeys(REQUIRED + tuple(required)):
        if key not in a:
            raise FormatError(f"{path}: missing field {key!r}")
    g = len(a["pose"])
    if a["pose"].shape != (g, 4, 4):
        raise FormatError(f"{path}: field 'pose' must be (G, 4, 4), got {a['pose'].shape}")
    for key in ("width", "instance", "success", "reason"):
        if a[key].shape != (g,):
            raise FormatError(f"{path}: field {key!r} must be ({g},) like pose, got {a[key].shape}")
    off, idx = a["contact_offsets"], a["contact_indices"]
    if off.shape != (g + 1,) or off[0] != 0 or off[-1] != len(idx) or np.any(np.diff(off) < 0):
        raise FormatError(f"{path}: field 'contact_offsets' must be ({g + 1},), non-decreasing from 0 to {len(idx)}")
    if points is not None and len(idx) and (idx.min() < 0 or idx.max() >= points):
        raise FormatError(f"{path}: field 'contact_indices' must index the scene's {points} cloud points")
    return a
