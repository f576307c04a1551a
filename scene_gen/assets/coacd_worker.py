"""Runs one CoACD decomposition in its own process (`python -m scene_gen.assets.coacd_worker`).

CoACD can abort the whole process from C++ ("unexpected code path was hit") on some meshes;
isolating it turns that into an error the caller can handle. Input on stdin: an .npz with
`vertices`, `faces` and `settings` (JSON bytes). Output on stdout: an .npz with `vertices`,
`faces`, `vertex_counts`, `face_counts` of the convex parts.
"""

from __future__ import annotations

import io
import json
import sys

import numpy as np


def main() -> int:
    from scene_gen.assets.collision import DecompositionSettings, run_coacd_in_process
    from toolkit.io import npz_bytes

    with np.load(io.BytesIO(sys.stdin.buffer.read()), allow_pickle=False) as z:
        vertices, faces = z["vertices"], z["faces"]
        settings = DecompositionSettings(**json.loads(z["settings"].tobytes().decode()))
    hulls = run_coacd_in_process(vertices, faces, settings)
    sys.stdout.buffer.write(npz_bytes({
        "vertices": np.concatenate([v for v, _ in hulls]) if hulls else np.zeros((0, 3)),
        "faces": np.concatenate([f for _, f in hulls]) if hulls else np.zeros((0, 3), np.int32),
        "vertex_counts": np.array([len(v) for v, _ in hulls], np.int64),
        "face_counts": np.array([len(f) for _, f in hulls], np.int64),
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
