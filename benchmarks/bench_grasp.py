"""Grasp trials per second per core, for one object and in a cluttered settled scene; and physics checks.

    python benchmarks/bench_grasp.py [--trials 200] [--scenes 3] [--seed 0] [--collision convex|auto]
                                     [--trial KEY=VALUE ...]

Single object: a box and a cylinder on the ground, grasped by the default (Franka-like) parametric
gripper with poses that succeed (so every trial runs the whole protocol). Clutter: settled vanilla and
crowd scenes of graspable classes (composed and settled here, no rendering), grasps planned from
points sampled on the objects' collision hulls, the best five per object. Rates are trials per CPU second of this process (one core), so
other load on the machine does not change them much; wall-clock rates are printed too.

The physics checks print what grasps that must fail do: beside the object (missed), wider than the
opening (initial collision), a heavy object with a weak grip (slipped or dropped), zero friction.
Targets (issue 11): >= 50 trials/s/core for one object, >= 20 trials/s/core in clutter.

    python benchmarks/bench_grasp.py --fidelity 2000 [--crowd-scenes 20] [--seed 0]

Fidelity (issue 19): N random grasps on single objects of five families (box, upright and lying
cylinder, sphere, capsule; random size, mass 0.05-0.6 kg, friction 0.3-1.0; top-down and side
grasps with random offset, depth and yaw, so that many fail), then the crowd scenes; per family / class
the simulated success rate, the agreement of the analytic check (`scene_gen.grasping.analytic`) with
the simulated outcome, the reason codes, and the count of blow-ups ("unstable" trials).
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np
import trimesh

from scene_gen.grasping.frames import grasp_pose
from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
from scene_gen.grasping.trial import TrialSettings, run_trial
from scene_gen.grasping.world import GraspWorld, RigidObject, build_sim
from toolkit.config import load_config

DOWN = (0.0, 0.0, -1.0)


def _mesh_object(mesh: trimesh.Trimesh, name: str, mass=0.3, friction=0.6) -> RigidObject:
    return RigidObject(name, ((mesh.vertices, mesh.faces),), np.eye(4), mass=mass, friction=friction)


def _box(size=(0.05, 0.07, 0.1)):
    m = trimesh.creation.box(size)
    m.apply_translation([0, 0, size[2] / 2])
    return m


def _cylinder(r=0.03, h=0.12):
    m = trimesh.creation.cylinder(radius=r, height=h, sections=32)
    m.apply_translation([0, 0, h / 2])
    return m


def _rate(trials: int, cpu: float, wall: float) -> str:
    return f"{trials / cpu:7.1f} trials/s/core (CPU time)   {trials / wall:7.1f} trials/s wall"


def bench_single(n: int, settings: TrialSettings, gripper, geo) -> None:
    rng = np.random.default_rng(0)
    for label, mesh, z_top in (("box 5x7x10 cm", _box(), 0.1), ("cylinder r3 h12 cm", _cylinder(), 0.12)):
        sim = build_sim(GraspWorld((_mesh_object(mesh, "o"),), ground_height=0.0), gripper, geo, settings.sim)
        poses = []
        for _ in range(n):
            yaw = rng.uniform(-0.2, 0.2) if label.startswith("box") else rng.uniform(0, np.pi)
            poses.append(grasp_pose([0, 0, z_top - rng.uniform(0.015, 0.03)], DOWN, [np.cos(yaw), np.sin(yaw), 0]))
        run_trial(sim, poses[0], 0, settings)  # warm-up
        c0, w0 = time.process_time(), time.perf_counter()
        reasons = Counter(run_trial(sim, p, 0, settings).reason for p in poses)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        print(f"  single {label:<22} {_rate(n, cpu, wall)}   {dict(reasons)}")


def bench_clutter(scenes: int, seed: int, collision: str, settings: TrialSettings, gripper, geo,
                  preset: str = "vanilla", table: bool = False, per_object: int = 5) -> None:
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.grasping.planner import PlannerSettings, plan_scene
    from scene_gen.grasping.scene_model import scene_world
    from scene_gen.scenes.build import build_scene
    from toolkit.seeding import derive_seed

    # objects a Franka-like hand can lift, so that most trials run the whole protocol
    classes = "[can,bottle,mug,bowl,fruit,charger,phone,remote_control,eraser]"
    cfg = resolve_generate_config(preset, None, (f"physics.collision={collision}", f"scene.classes={classes}"))
    total_cpu = total_wall = full_cpu = 0.0
    total = full = 0
    reasons: Counter = Counter()
    by_class: dict = {}
    for k in range(scenes):
        built = build_scene(f"id{k}", derive_seed(seed, "scene", k), cfg)
        sw = scene_world(built.scene, collision)
        xyz, inst = [], []
        for o in sw.world.objects:  # points on the collision hulls: what the physics sees
            T = o.T_world_from_object
            for h, (v, f) in enumerate(o.hulls):
                mesh = trimesh.Trimesh(v @ T[:3, :3].T + T[:3, 3], f, process=False)
                n = max(50, int(3000 * mesh.area / sum(trimesh.Trimesh(a, b).area for a, b in o.hulls)))
                p, _ = trimesh.sample.sample_surface(mesh, n, seed=int(o.instance_id) * 100 + h)
                xyz.append(p)
                inst.append(np.full(len(p), o.instance_id))
        g = np.arange(-0.5, 0.5, 0.005)
        X, Y = np.meshgrid(g, g)
        xyz.append(np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, built.scene.table_top_height)]))
        inst.append(np.zeros(X.size, int))
        plans = plan_scene(np.concatenate(xyz), np.concatenate(inst), geo, PlannerSettings(seed=seed),
                           support_height=built.scene.table_top_height)
        tasks = [(sw.world.index_of(i), c.pose) for i, plan in plans.items() for c in plan.candidates[:per_object]]
        sim = build_sim(sw.world, gripper, geo, settings.sim)
        c0, w0 = time.process_time(), time.perf_counter()
        for target, pose in tasks:
            t0 = time.process_time()
            r = run_trial(sim, pose, target, settings)
            reasons[r.reason] += 1
            by_class.setdefault(sw.world.objects[target].label or "object", []).append(r)
            if r.reason != "initial_collision":
                full_cpu += time.process_time() - t0
                full += 1
        total_cpu += time.process_time() - c0
        total_wall += time.perf_counter() - w0
        total += len(tasks)
        print(f"  {preset} scene id{k}: {len(built.scene.objects)} objects, {len(tasks)} trials")
    if total:
        print(f"  clutter ({scenes} {preset} scenes, {collision})  {_rate(total, total_cpu, total_wall)}   {dict(reasons)}")
    if full:
        print(f"  clutter, trials past the collision check: {full / full_cpu:7.1f} trials/s/core (CPU time)")
    if by_class and table:
        _table(by_class, f"{preset} class")


def _family(name: str, rng: np.random.Generator):
    """(mesh standing on z = 0, height) of one random object of a family."""
    if name == "box":
        size = (rng.uniform(0.03, 0.06), rng.uniform(0.03, 0.08), rng.uniform(0.05, 0.15))
        return _box(size), size[2]
    if name == "cylinder":
        r, h = rng.uniform(0.015, 0.037), rng.uniform(0.06, 0.16)
        return _cylinder(r, h), h
    if name == "lying_cylinder":
        r, h = rng.uniform(0.015, 0.035), rng.uniform(0.08, 0.2)
        m = trimesh.creation.cylinder(radius=r, height=h, sections=32)
        m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        m.apply_translation([0, 0, r])
        return m, 2 * r
    if name == "sphere":
        r = rng.uniform(0.02, 0.037)
        m = trimesh.creation.icosphere(subdivisions=3, radius=r)
        m.apply_translation([0, 0, r])
        return m, 2 * r
    r, h = rng.uniform(0.015, 0.03), rng.uniform(0.04, 0.1)
    m = trimesh.creation.capsule(height=h, radius=r, count=[16, 16])
    m.apply_translation([0, 0, h / 2 + r])
    return m, h + 2 * r


FAMILIES = ("box", "cylinder", "lying_cylinder", "sphere", "capsule")


def _table(rows: dict, title: str) -> None:
    from scene_gen.grasping.trial import REASONS

    print(f"| {title} | grasps | sim success | analytic agreement (both judged) | agreement (all) | "
          + " | ".join(REASONS) + " | analytic: cone / off_pad / load | sim holds, analytic not | analytic holds, sim not |")
    print("|" + "---|" * (8 + len(REASONS)))
    for key in sorted(rows):
        rs = rows[key]
        n = len(rs)
        succ = sum(r.reason == "success" for r in rs)
        judged = [r for r in rs if getattr(r, "analytic_holds", None) is not None]
        agree = sum((r.reason == "success") == r.analytic_holds for r in judged)
        agree_all = agree + sum(r.reason != "success" for r in rs if getattr(r, "analytic_holds", None) is None)
        c = Counter(r.reason for r in rs)
        a = Counter(getattr(r, "analytic_reason", "") for r in judged)
        ja = f"{agree / len(judged):.1%} of {len(judged)}" if judged else "-"
        print(f"| {key} | {n} | {succ / n:.1%} | {ja} | {agree_all / n:.1%} | " + " | ".join(str(c[k]) for k in REASONS)
              + f" | {a['cone']} / {a['off_pad']} / {a['load']} | "
              + f"{sum(r.reason == 'success' and not r.analytic_holds for r in judged)} | "
              + f"{sum(r.reason != 'success' and r.analytic_holds for r in judged)} |")


def bench_fidelity(n: int, seed: int, settings: TrialSettings, gripper, geo) -> dict:
    """n random single-object grasps (20 per object); their results by family."""
    rng = np.random.default_rng(seed)
    rows: dict = {f: [] for f in FAMILIES}
    per = 20
    c0 = time.process_time()
    for k in range(int(np.ceil(n / per))):
        fam = FAMILIES[k % len(FAMILIES)]
        mesh, height = _family(fam, rng)
        obj = _mesh_object(mesh, "o", mass=rng.uniform(0.05, 0.6), friction=rng.uniform(0.3, 1.0))
        sim = build_sim(GraspWorld((obj,), ground_height=0.0), gripper, geo, settings.sim)
        for _ in range(min(per, n - k * per)):
            yaw = rng.uniform(0, np.pi)
            if rng.uniform() < 0.6:  # top-down, at a random depth below the top
                c = [rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), height - rng.uniform(0.005, 0.035)]
                T = grasp_pose(c, DOWN, [np.cos(yaw), np.sin(yaw), 0])
            else:  # from the side, horizontal, closing tilted by a random angle about the approach
                a = rng.uniform(0, 2 * np.pi)
                approach = np.array([np.cos(a), np.sin(a), 0.0])
                tilt = rng.uniform(-0.6, 0.6)
                up = np.array([0.0, 0.0, 1.0])
                side = np.cross(up, approach)
                closing = np.cos(tilt) * side + np.sin(tilt) * up
                c = [rng.uniform(-0.015, 0.015), rng.uniform(-0.015, 0.015), max(rng.uniform(0.4, 0.7) * height, 0.016)]
                c = np.asarray(c) + rng.uniform(-0.01, 0.01) * approach
                T = grasp_pose(c, approach, closing)
            rows[fam].append(run_trial(sim, T, 0, settings))
    cpu = time.process_time() - c0
    total = sum(len(v) for v in rows.values())
    blowups = sum(r.reason == "unstable" for v in rows.values() for r in v)
    for fam, v in rows.items():
        for r in v:
            if r.reason == "unstable":
                print(f"    unstable {fam} #{r.index}: {r.detail}")
    print(f"  {total} single-object grasps in {cpu:.0f} s CPU ({total / cpu:.1f} trials/s/core); unstable (blow-ups): {blowups}")
    _table(rows, "family")
    return rows


def physics_checks(settings: TrialSettings, gripper, geo) -> None:
    box = GraspWorld((_mesh_object(_box(), "o"),), ground_height=0.0)
    wide = GraspWorld((_mesh_object(_box((0.09, 0.05, 0.1)), "o"),), ground_height=0.0)
    heavy = GraspWorld((_mesh_object(_box(), "o", mass=5.0),), ground_height=0.0)
    slippery = GraspWorld((_mesh_object(_box(), "o", friction=0.0),), ground_height=0.0)
    weak_model = ParallelJawGripper(force_limit=10.0).model()
    weak = (weak_model, measure_gripper(weak_model))
    good = grasp_pose([0, 0, 0.08], DOWN, [1, 0, 0])
    cases = [
        ("good top-down grasp on a box", box, (gripper, geo), good, "success"),
        ("grasp 15 cm beside the box", box, (gripper, geo), grasp_pose([0.15, 0, 0.08], DOWN, [1, 0, 0]), "missed"),
        ("9 cm box across an 8 cm opening", wide, (gripper, geo), good, "initial_collision"),
        ("5 kg box, 10 N grip", heavy, weak, good, "slipped/dropped"),
        ("friction 0", slippery, (gripper, geo), good, "slipped/dropped"),
    ]
    for label, world, (g, gg), pose, expected in cases:
        r = run_trial(build_sim(world, g, gg, settings.sim), pose, 0, settings)
        ok = r.reason in expected.split("/")
        print(f"  {'ok  ' if ok else 'FAIL'} {label:<34} -> {r.reason:<17} (expected {expected}; lift {r.lift:.3f} m)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200, help="single-object trials per shape")
    ap.add_argument("--scenes", type=int, default=3, help="cluttered vanilla scenes")
    ap.add_argument("--crowd-scenes", type=int, default=2, help="cluttered crowd scenes (10-25 objects)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--collision", default="convex", help="scene collision geometry: convex, auto or a CoACD preset")
    ap.add_argument("--trial", nargs="*", default=[], metavar="KEY=VALUE", help="TrialSettings overrides")
    ap.add_argument("--per-object", type=int, default=5, help="planned grasps tried per object in clutter")
    ap.add_argument("--fidelity", type=int, default=0, metavar="N",
                    help="only the fidelity run: N single-object grasps, then --crowd-scenes crowd scenes, with tables")
    args = ap.parse_args()
    settings = load_config(TrialSettings, overrides=args.trial)
    gripper = ParallelJawGripper().model()
    geo = measure_gripper(gripper)
    s = settings.sim
    print(f"timestep {s.timestep * 1e3:g} ms, protocol {settings.nominal_time:.2f} s + closing (<= {settings.close_time} s), "
          f"solver Newton {s.iterations}/{s.ls_iterations}, impratio {s.impratio}, multiccd {s.multiccd}, sleep {s.sleep}")
    print(f"gripper {gripper.name}: pads {geo.pad_y[1] - geo.pad_y[0]:.3f} x {geo.pad_z[1] - geo.pad_z[0]:.3f} m, "
          f"opening {geo.opening:.3f} m, measured squeeze {getattr(geo, 'squeeze', float('nan')):.1f} N")
    if args.fidelity:
        bench_fidelity(args.fidelity, args.seed, settings, gripper, geo)
        if args.crowd_scenes:
            bench_clutter(args.crowd_scenes, args.seed, args.collision, settings, gripper, geo, "crowd", table=True,
                          per_object=args.per_object)
        return
    print("physics checks:")
    physics_checks(settings, gripper, geo)
    print("throughput:")
    bench_single(args.trials, settings, gripper, geo)
    bench_clutter(args.scenes, args.seed, args.collision, settings, gripper, geo, "vanilla")
    if args.crowd_scenes:
        bench_clutter(args.crowd_scenes, args.seed, args.collision, settings, gripper, geo, "crowd")


if __name__ == "__main__":
    main()
