"""Compile the numba kernels once, at set-up, so that a first run does not pay for it.

    python -m scene_gen.precompile        (run by `make setup`; about 15 s on one core)

The ray caster, noise model, fusion colouring and background thinning are numba kernels cached on
disk (`cache=True`, beside their modules or under NUMBA_CACHE_DIR). Compiling them takes longer
than making several scenes, so a new user's first `tabletop generate` would spend most of its first
scene on it. This makes one tiny scene of the default pipeline (and one headlight view) in a
temporary folder, which compiles every kernel with the argument types real runs use.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


def precompile() -> float:
    """Run the tiny scene; returns the seconds it took."""
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset
    from scene_gen.scenes.compose import compose_scene
    from scene_gen.sensor.renderer import make_renderer
    from scene_gen.sensor.scan import scan_scene

    t = time.perf_counter()
    small = ("sensor.width=160", "sensor.height=120", "sensor.num_views=3")
    with tempfile.TemporaryDirectory() as tmp:
        generate_dataset(Path(tmp) / "d", 1, seed=0, cfg=resolve_generate_config("vanilla", None, small),
                         progress=False, workers=1)
    cfg = resolve_generate_config("vanilla", None, (*small, "scene.headlight=true", "sensor.num_views=1"))
    scene = compose_scene("id0", 0, cfg.scene).scene
    for _ in scan_scene(scene, cfg.sensor, 0, make_renderer(cfg.sensor.renderer, scene)):
        pass
    return time.perf_counter() - t


def main() -> int:
    seconds = precompile()
    print(f"numba kernels compiled and cached ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
