"""The README's pictures of the demo dataset (issue 20, Done-when 5), and the time the thumbnails add to a run.

    .venv/bin/python benchmarks/figure_pictures.py [--dataset out/demo] [--scene id0] [--out docs/figures]

Needs the demo dataset (`make demo`). Writes, with the same functions the commands call:
    demo_view_<scene>.png     what `tabletop view DATASET/<scene> --png FILE` writes (scene_gen.dataset.view_png)
    demo_grasps_<scene>.png   grasps on the scene's cloud by outcome (toolkit.vis.pictures.grasp_picture): the
                              best two planned grasps of every object validated in MuJoCo (success / failure),
                              its third candidate drawn as planned
    demo_thumbnails.png       the dataset card's thumbnails.png (scene_gen.dataset.bookkeeping.write_thumbnails)
and prints the seconds `write_thumbnails` takes (best of 3), per run and per thumbnail.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

PALETTE = 256


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default="out/demo")
    ap.add_argument("--scene", default="id0")
    ap.add_argument("--out", default="docs/figures")
    args = ap.parse_args(argv)
    root, out = Path(args.dataset), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from scene_gen.dataset.view_cli import load_inputs, locate_source
    from scene_gen.dataset.view_png import scene_picture
    from toolkit.vis.sheet import write_png

    # the figures are stored with a 256-colour palette (PALETTE) to stay small in the repository; the
    # commands write the exact pixels
    view_png = out / f"demo_view_{args.scene}.png"
    t0 = time.perf_counter()
    image, shown = scene_picture(load_inputs(locate_source(root, args.scene)))
    size = write_png(view_png, image, colors=PALETTE)
    print(f"{view_png}: {size / 1024:.0f} KB, {shown} views, {time.perf_counter() - t0:.2f} s")

    # grasps: plan from the cloud's instances, validate the best per object, draw all three ranks
    import numpy as np

    from scene_gen.grasping.evaluate import plan_scene_files, tasks_from_plans
    from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
    from scene_gen.grasping.scene_model import load_scene_world, resolve_scene
    from scene_gen.grasping.trial import TrialSettings
    from scene_gen.grasping.validate import ValidationJob, validate
    from toolkit.vis.pictures import grasp_picture

    t0 = time.perf_counter()
    gripper = ParallelJawGripper().model()
    geometry = measure_gripper(gripper)
    files = resolve_scene(str(root / args.scene))
    sw = load_scene_world(files)
    planned = plan_scene_files(files, geometry, world=sw)
    tasks = tasks_from_plans(planned, top=3)
    best = [t for t in tasks if t.info["rank"] <= 1]
    report = validate(ValidationJob(world=sw.world, gripper=gripper, tasks=tuple(best), settings=TrialSettings(),
                                    seed=0, geometry=geometry))
    outcome = {t.index: ("success" if r.reason == "success" else "failure")
               for t, r in zip(report.tasks, report.results, strict=True)}
    outcomes = [outcome.get(t.index, "planned") for t in tasks]
    cloud = planned.cloud
    with np.load(files.cloud, allow_pickle=False) as z:
        rgb = z["color"]
    img = grasp_picture(cloud.xyz, rgb, np.stack([t.pose for t in tasks]), geometry.boxes, outcomes,
                        instance=cloud.instance,
                        title=f"scene {args.scene}: the best two grasps per object validated, the third planned")
    grasp_png = out / f"demo_grasps_{args.scene}.png"
    size = write_png(grasp_png, img, colors=PALETTE)
    print(f"{grasp_png}: {size / 1024:.0f} KB, {len(tasks)} grasps "
          f"({outcomes.count('success')} success, {outcomes.count('failure')} failure, "
          f"{outcomes.count('planned')} planned), {time.perf_counter() - t0:.1f} s")

    # thumbnails: the card's picture and what it costs a run
    from scene_gen.dataset.bookkeeping import THUMBNAIL_SCENES, THUMBNAILS, write_thumbnails
    from scene_gen.dataset.config import GenerateConfig
    from scene_gen.dataset.runner import DatasetPaths, scene_jobs
    from toolkit.config import config_from_dict

    run = json.loads((root / "run.json").read_text())
    cfg = config_from_dict(GenerateConfig, run["config"])
    jobs = scene_jobs(run["num_scenes"], run["seed"], cfg)
    paths = DatasetPaths(root, cfg.output.variant)
    times = []
    for _ in range(3):
        t = time.perf_counter()
        write_thumbnails(root, paths, jobs)
        times.append(time.perf_counter() - t)
    n = min(THUMBNAIL_SCENES, sum(paths.done_marker(j).exists() for j in jobs))
    from PIL import Image

    write_png(out / "demo_thumbnails.png", np.asarray(Image.open(root / THUMBNAILS).convert("RGB")), colors=PALETTE)
    print(f"{out / 'demo_thumbnails.png'}: {(root / THUMBNAILS).stat().st_size / 1024:.0f} KB; write_thumbnails "
          f"{min(times):.2f} s for {n} scenes ({min(times) / max(n, 1):.3f} s per thumbnail), runs {[round(x, 2) for x in times]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
