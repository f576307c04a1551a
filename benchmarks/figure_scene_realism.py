"""The figures of docs/figures/: one scene's RGB views with the old look (headlight, no room) and the new
defaults (lights, shadows, room), and its fused cloud coloured by RGB.

    python benchmarks/figure_scene_realism.py [--seed 3] [--out docs/figures]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from scene_gen.dataset.config import resolve_generate_config  # noqa: E402
from scene_gen.dataset.runner import SceneJob, make_scene  # noqa: E402
from scene_gen.scenes.compose import compose_scene  # noqa: E402
from scene_gen.sensor.renderer import make_renderer  # noqa: E402
from scene_gen.sensor.scan import scan_scene  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default="docs/figures")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, extra in (("before", ("scene.room=false", "scene.headlight=true")), ("after", ())):
        cfg = resolve_generate_config("vanilla", None, ("sensor.noise.preset=ideal", *extra))
        scene = compose_scene(f"id{args.seed}", args.seed, cfg.scene).scene
        views = list(scan_scene(scene, cfg.sensor, args.seed, make_renderer(cfg.sensor.renderer, scene)))
        Image.fromarray(np.concatenate([views[0].clean.color, views[3].clean.color], 1)).save(out / f"scene_{name}_issue16.png")
    cfg = resolve_generate_config("vanilla", None, ())
    cloud = make_scene(SceneJob(index=args.seed, seed=args.seed, table_index=args.seed, split="train"), cfg).cloud
    fig = plt.figure(figsize=(9, 6), dpi=110)
    ax = fig.add_subplot(projection="3d")
    ax.scatter(*cloud.xyz.T, c=cloud.color / 255.0, s=0.3, linewidths=0)
    ax.view_init(elev=40, azim=-60)
    ax.set_box_aspect(np.ptp(cloud.xyz, axis=0))
    ax.set_axis_off()
    ax.set_title(f"fused cloud, coloured by RGB ({len(cloud):,} points)")
    fig.savefig(out / "cloud_rgb_issue16.png", bbox_inches="tight")
    print(f"wrote {out}/scene_before_issue16.png, scene_after_issue16.png, cloud_rgb_issue16.png")


if __name__ == "__main__":
    main()
