"""Compose a tabletop scene by hand, settle it in MuJoCo, scan it with the D435i model, fuse it and write
it in TO-Scene format; then read the file back as any TO-Scene user would.

    python examples/compose_by_hand.py [--out out/by_hand] [KEY=VALUE ...]   # e.g. sensor.num_views=4

Two objects stand where we put them (a mug and a can, side by side), two more (a bowl and a book) are
placed by the generator's collision-free placement around them. Takes about 10 s on a laptop CPU.
"""

from __future__ import annotations

import argparse

import numpy as np

from loaders.toscene import read_scene
from scene_gen import api
from toolkit.taxonomy import class_name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/by_hand", help="output folder (default out/by_hand)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="generator settings (see tabletop generate)")
    opts = ap.parse_args()

    cfg = api.config(*opts.overrides)
    top = api.table(style="four_legs", size=(1.0, 0.7), height=0.74, seed=opts.seed)
    objects = [
        api.Placed(api.asset("mug", seed=1, cfg=cfg), x=-0.12, y=0.05, yaw=0.5),
        api.Placed(api.asset("can", seed=2, cfg=cfg), x=0.05, y=0.05),
        api.asset("bowl", seed=3, cfg=cfg),   # placed automatically, clear of the two above
        api.asset("book", seed=4, cfg=cfg),
    ]
    scene = api.compose(top, objects, seed=opts.seed, cfg=cfg, scene_id="by_hand")
    settled = api.settle(scene, cfg)
    scanned = api.scan(settled, cfg, seed=opts.seed)
    files = api.write(settled, scanned, opts.out)

    cloud = read_scene(files["cloud"])  # the file as TO-Scene's own loaders read it
    classes = sorted({class_name(int(c)) for c in np.unique(cloud.semantic) if c > 0})
    print(f"wrote {files['cloud']} ({len(cloud.xyz)} points; classes: {', '.join(classes)}) and {files['scene']}")
    for e in settled.objects:
        x, y, z = e.T_world_from_object[:3, 3]
        print(f"  instance {e.instance_id}: {class_name(e.class_id):<8} at x={x:+.3f} y={y:+.3f} z={z:.3f} m")


if __name__ == "__main__":
    main()
