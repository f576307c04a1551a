"""Extra cost of `generate grasps.enabled=true` per scene per core (issue 19 Done-when 1: <= 3 s).

    python benchmarks/bench_grasp_labels.py [--scenes 5] [--seed 0] [--preset vanilla] [--collision convex]
                                            [--per-scene 200] [--protocol label|full] [--agreement] [KEY=VALUE ...]

Scenes are made by the real pipeline (`scene_gen.dataset.runner.make_scene`, grasps off; small images by
default, `sensor.*` overrides change that: the labeller's cost depends on the objects and the cloud, not on
the image size), then `scene_gen.grasping.labels.label_scene` runs on each, single-threaded. Reported per
scene: objects, grasps tried, CPU seconds of this process (one core; other load on the machine changes it
little) split into planning (sampling on the true meshes and the fused cloud, collision checks), MuJoCo
trials and contact indices; then the median, mean and max over the scenes against the 3 s target.
Run it with OMP_NUM_THREADS=1 (and the other *_NUM_THREADS) so that numpy stays on one core.
`--protocol` picks the labels' trial protocol (`scene_gen.grasping.labels.label_trial`: "label", the default,
or "full", the validator's); `--agreement` also tries every grasp with the full protocol (not counted in the
cost) and prints how often the two outcomes agree.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

SMALL = ("sensor.width=424", "sensor.height=240", "sensor.num_views=6")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--preset", default="vanilla")
    ap.add_argument("--collision", default="convex")
    ap.add_argument("--per-scene", type=int, default=200)
    ap.add_argument("--protocol", default="label", choices=("label", "full"))
    ap.add_argument("--agreement", action="store_true", help="also try every grasp with the full protocol")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()

    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import make_scene, scene_jobs
    from scene_gen.grasping.labels import LabelSettings, gripper_of, label_scene, label_trial
    from scene_gen.scenes.build import SceneFailed

    cfg = resolve_generate_config(args.preset, None, (*SMALL, f"physics.collision={args.collision}", *args.overrides))
    settings = LabelSettings(per_scene=args.per_scene, protocol=args.protocol)
    agree, tried = 0, 0
    gripper_of(settings.gripper)  # measured once per process (not per scene)
    rows = []
    print(f"{args.preset}, collision {args.collision}, {args.per_scene} grasps per scene at least")
    print(f"{'scene':<6} {'objects':>7} {'grasps':>6} {'lifted':>6}  {'plan s':>7} {'trials s':>8} {'contact s':>9}"
          f"  {'CPU s':>6} {'wall s':>6} {'scene s':>7}")
    for job in scene_jobs(args.scenes, args.seed, cfg):
        t0 = time.perf_counter()
        try:
            made = make_scene(job, cfg)
        except SceneFailed:
            print(f"{job.scene_id:<6} failed to settle (skipped)")
            continue
        scene_s = time.perf_counter() - t0
        c0, w0 = time.process_time(), time.perf_counter()
        g = label_scene(made.scene, made.cloud, settings, job.seed, collision=cfg.physics.collision)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        share = cpu / max(wall, 1e-9)
        sec = {k: v * share for k, v in g.seconds.items()}  # wall split scaled to CPU time
        rows.append(cpu)
        if args.agreement:
            full = label_scene(made.scene, made.cloud, settings, job.seed, collision=cfg.physics.collision,
                               trial=label_trial("full"))
            agree += int((full.reason == g.reason).sum())
            tried += len(g)
        print(f"{job.scene_id:<6} {len(made.scene.objects):>7} {len(g):>6} {int(g.success.sum()):>6}  {sec['plan']:>7.2f} "
              f"{sec['trials']:>8.2f} {sec['contacts']:>9.2f}  {cpu:>6.2f} {wall:>6.2f} {scene_s:>7.1f}")
    if rows:
        print(f"CPU s per scene: median {statistics.median(rows):.2f}, mean {np.mean(rows):.2f}, max {max(rows):.2f} "
              f"(target <= 3.0: {'met' if statistics.median(rows) <= 3.0 else 'NOT met'} at the median); "
              f"protocol {args.protocol}")
    if tried:
        print(f"outcome (reason code) the same as with the full protocol: {agree} of {tried} trials ({agree / tried:.1%})")


if __name__ == "__main__":
    main()
