"""`tabletop grasp plan | validate`: plan grasps on generated scenes and validate them in MuJoCo.

    tabletop grasp plan --scene DIR/idN [--instances PRED.npz] --out GRASPS.json [--save FILE.rrd]
    tabletop grasp validate --mesh FILE --grasps G.npy [--out R.json]          # M x 4 x 4, mesh frame
    tabletop grasp validate --scene DIR/idN [--grasps G.json|G.npy|grasps.npz] [--instances PRED.npz]
                            [--out R.json] [--save FILE.rrd]
    tabletop grasp validate --dataset DIR [--instances PRED_DIR] [--scenes N] [--classes graspable] [--out R.json]

Grippers: the parametric parallel jaw (`--gripper-opt max_opening=0.1 force_limit=40 ...`) or any MJCF
gripper through its spec file (`--gripper SPEC.yaml`, see scene_gen/grasping/mjcf_gripper.py). Planner and
trial settings take KEY=VALUE overrides (`--planner antipodal=false`, `--trial lift_height=0.1
sim.timestep=0.001`). Results: JSON (summary + one row per grasp) and CSV beside it; the summary table
goes to stdout. Results are the same for any `--workers` and a given `--seed`. The results' `meta` records
the gripper (name and spec hash), the trial settings, the seed and each object's mass and friction used.

`--grasps` also takes a scene's stored labels (`sidecar/<variant>/idN/grasps.npz`, `generate grasps.enabled=true`):
each grasp targets its stored instance, the trials use the stored trial seed (unless `--seed` is given) and the
gripper must be the one that made them (same spec hash), so the stored outcomes are reproduced.

With `--dataset` and `--instances PRED_DIR`, every object is grasped from the predicted segment that
covers it best (point IoU >= 0.25; one segment serves one object), so the lifted share measures what a
robot would achieve from that segmentation; the rows then carry the segment's IoU, and objects without
a segment fail as "not_segmented" or "merged".
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from toolkit.progress import add_progress_flags, quietable

GRIPPER_HELP = "gripper spec file (YAML/JSON) of an MJCF gripper; default: the parametric parallel jaw"


def _gripper(args):
    from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
    from scene_gen.grasping.mjcf_gripper import load_gripper_spec
    from toolkit.config import load_config

    if args.gripper:
        if args.gripper_opt:
            from toolkit.errors import ConfigError

            raise ConfigError("--gripper-opt sets the parametric gripper's fields; it cannot be used with --gripper")
        model = load_gripper_spec(args.gripper)
    else:
        model = load_config(ParallelJawGripper, overrides=args.gripper_opt).model()
    return model, measure_gripper(model)


def _planner(args):
    from scene_gen.grasping.planner import PlannerSettings
    from toolkit.config import load_config

    over = list(args.planner) + [f"seed={_seed(args)}"]
    return load_config(PlannerSettings, overrides=over)


def _seed(args, default: int = 0) -> int:
    return default if args.seed is None else args.seed


def _trial(args):
    from scene_gen.grasping.trial import TrialSettings
    from toolkit.config import load_config

    over = list(args.trial)
    if getattr(args, "shake", False):
        over.append("shake=true")
    trial = load_config(TrialSettings, overrides=over)
    if getattr(args, "gravity", None):  # not as an override: YAML reads a bare on/off as a boolean
        trial = _trial_with(trial, gravity=args.gravity)
    return trial


def _check_workers(args) -> None:
    from toolkit.errors import ConfigError

    if args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")


def _out_paths(out: str) -> tuple[Path, Path]:
    from toolkit.errors import ConfigError

    p = Path(out)
    if p.suffix.lower() != ".json":
        raise ConfigError(f"--out must name a .json file (a .csv is written beside it), got {out}")
    from toolkit.io import ensure_writable_dir

    ensure_writable_dir(p.parent if str(p.parent) else Path("."))
    return p, p.with_suffix(".csv")


def save_grasp_recording(save: str | Path, cloud, grasps: list[tuple[object, str, tuple[int, ...]]], geometry,
                         names: dict[int, str] | None = None) -> None:
    """A rerun recording (`--save`) of a scene cloud coloured by instance and of grasps drawn as the
    gripper's boxes: `world/cloud/instance`, `world/grasps/g<k>`. grasps: (T_world_from_grasp, label, colour)."""
    import numpy as np

    from toolkit.vis.rerun_log import log_grasps, log_labelled_cloud, log_world, open_recording

    with open_recording(save) as rec:
        log_world(rec)
        log_labelled_cloud(rec, "world/cloud", np.asarray(cloud.xyz, np.float32),
                           instance=np.asarray(cloud.instance, np.int64), instance_names=names)
        if grasps:
            log_grasps(rec, "world/grasps", np.stack([np.asarray(g[0], np.float64) for g in grasps]), geometry.boxes,
                       labels=[g[1] for g in grasps], colors=[g[2] for g in grasps])
    print(f"wrote {save}", file=sys.stderr)


def _instance_names(world) -> dict[int, str]:
    return {o.instance_id: o.label for o in world.world.objects}


# ---------------------------------------------------------------------------------------- plan


def plan_record(planned, gripper_name: str, settings, top: int) -> dict:
    """The JSON record `tabletop grasp plan` writes (format tabletop.grasp_plan, version 1)."""
    from toolkit.config import config_to_dict

    objects = []
    w = planned.world.world
    for iid, plan in sorted(planned.plans.items()):
        cls = ""
        if planned.ground_truth:
            try:
                cls = w.objects[w.index_of(iid)].label
            except Exception:
                cls = ""
        objects.append({
            "instance": iid, "class": cls, "best_fit": plan.best_fit,
            "support_height": round(float(plan.support_height), 6),
            "fits": [{"kind": f.kind, "center": [round(float(x), 6) for x in f.center],
                      "size": [round(float(x), 6) for x in f.size], "residual": round(f.residual, 6), "hollow": f.hollow}
                     for f in plan.fits],
            "generated": plan.generated, "rejected": plan.rejected,
            "grasps": [c.as_dict() for c in plan.candidates[:top]],
        })
    return {"format": "tabletop.grasp_plan", "version": 1, "scene": planned.files.scene_id,
            "instances": "ground_truth" if planned.ground_truth else "predicted", "gripper": gripper_name,
            "frame": "world; grasp frame: TCP origin, +z approach, +x closing (scene_gen.grasping.frames)",
            "planner": config_to_dict(settings), "objects": objects}


def _plan_csv(record: dict) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["instance", "class", "rank", "source", "score", "width", "x", "y", "z", "approach_x", "approach_y",
                "approach_z", "closing_x", "closing_y", "closing_z"])
    for o in record["objects"]:
        for rank, g in enumerate(o["grasps"]):
            T = g["pose"]
            w.writerow([o["instance"], o["class"], rank, g["source"], g["score"], g["width"], T[0][3], T[1][3], T[2][3],
                        T[0][2], T[1][2], T[2][2], T[0][0], T[1][0], T[2][0]])
    return buf.getvalue()


def _run_plan(args: argparse.Namespace) -> int:
    from scene_gen.grasping.evaluate import plan_scene_files
    from scene_gen.grasping.scene_model import resolve_scene
    from toolkit.errors import ConfigError
    from toolkit.io import write_json_atomic, write_text_atomic

    if args.top < 1:
        raise ConfigError(f"--top must be >= 1, got {args.top}")
    out, out_csv = _out_paths(args.out)
    gripper, geometry = _gripper(args)
    settings = _planner(args)
    planned = plan_scene_files(resolve_scene(args.scene), geometry, settings, instances=args.instances,
                               only=args.instance or None)
    record = plan_record(planned, gripper.name, settings, args.top)
    write_json_atomic(out, record)
    write_text_atomic(out_csv, _plan_csv(record))
    if args.save:
        from toolkit.vis.rerun_log import GRASP_PLANNED

        grasps = [(g["pose"], f"instance {o['instance']} {o['class']} #{r} {g['source']} score {g['score']:.2f}",
                   GRASP_PLANNED) for o in record["objects"] for r, g in enumerate(o["grasps"])]
        save_grasp_recording(args.save, planned.cloud, grasps, geometry,
                             _instance_names(planned.world) if planned.ground_truth else None)
    n = sum(1 for o in record["objects"] if o["grasps"])
    print(f"{planned.files.scene_id}: grasps for {n} of {len(record['objects'])} objects -> {out} (and {out_csv.name})")
    return 0


# ---------------------------------------------------------------------------------------- validate


def read_grasps(path: str | Path):
    """Grasps from a file: (M, 4, 4) poses (.npy) -> (poses, None); a plan .json or a scene's grasps.npz
    (`scene_gen.grasping.labels`) -> (poses, instance ids)."""
    import numpy as np

    from scene_gen.grasping.frames import check_grasp_poses
    from toolkit.errors import FormatError

    path = Path(path)
    if path.suffix.lower() == ".npz":
        from scene_gen.grasping.labels import read_scene_grasps

        arrays = read_scene_grasps(path)
        try:
            poses = check_grasp_poses(np.asarray(arrays["pose"], np.float64), f"{path}: field 'pose'")
        except Exception as exc:
            raise FormatError(str(exc)) from exc
        return poses, [int(i) for i in arrays["instance"]]
    if path.suffix.lower() == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise FormatError(f"{path}: cannot read grasp poses ({exc})") from exc
        try:
            return check_grasp_poses(arr, str(path)), None
        except Exception as exc:
            raise FormatError(str(exc)) from exc
    if path.suffix.lower() == ".json":
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise FormatError(f"{path}: cannot read a grasp plan ({exc})") from exc
        if record.get("format") != "tabletop.grasp_plan":
            raise FormatError(f"{path}: not a grasp plan (format {record.get('format')!r}, expected tabletop.grasp_plan)")
        poses, ids = [], []
        for o in record.get("objects", []):
            for g in o.get("grasps", []):
                poses.append(g["pose"])
                ids.append(int(o["instance"]) if record.get("instances") == "ground_truth" else None)
        if not poses:
            raise FormatError(f"{path}: the plan holds no grasps")
        return check_grasp_poses(np.asarray(poses, np.float64), str(path)), ids
    raise FormatError(f"{path}: grasps must be a .npy (M x 4 x 4 poses), a plan .json or a scene's grasps.npz")


def _print_report(record: dict, seconds: float, n: int, workers: int) -> None:
    from scene_gen.grasping.validate import Summary

    s = record["summary"]
    summary = Summary(s["total"], s["reasons"], s["success_rate"], s["groups"])
    print(summary.table("class"))
    rate = n / seconds if seconds > 0 else float("inf")
    print(f"{n} trials in {seconds:.1f} s ({rate:.1f} trials/s with {workers} worker(s))", file=sys.stderr)


def _run_validate(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    from scene_gen.grasping.validate import (
        GraspTask,
        ValidationJob,
        results_record,
        validate,
        write_results_csv,
    )
    from toolkit.errors import ConfigError
    from toolkit.io import write_json_atomic

    _check_workers(args)
    given = [k for k in ("mesh", "scene", "dataset") if getattr(args, k)]
    if len(given) != 1:
        raise ConfigError("give exactly one of --mesh, --scene or --dataset")
    if args.save and not args.scene:
        raise ConfigError("--save draws the grasps in their scene: it needs --scene")
    if args.png:
        from scene_gen.dataset.view_png import check_png_path

        if not args.scene:
            raise ConfigError("--png draws the grasps in their scene: it needs --scene")
        check_png_path(Path(args.png))
    out = _out_paths(args.out) if args.out else None
    gripper, geometry = _gripper(args)
    trial = _trial(args)
    from scene_gen.grasping.labels import gripper_hash

    seed = _seed(args)
    meta = {"gripper": gripper.name, "gripper_hash": gripper_hash(gripper), "seed": seed, "trial": _config(trial)}
    t0 = time.perf_counter()
    if args.dataset:
        return _run_dataset(args, gripper, geometry, trial, out, meta)
    if args.mesh:
        if not args.grasps:
            raise ConfigError("--mesh needs --grasps FILE.npy (M x 4 x 4 poses in the mesh frame)")
        from scene_gen.grasping.scene_model import mesh_world

        world, T_world_mesh = mesh_world(args.mesh, mass=args.mass, friction=args.friction, class_name_=args.class_name,
                                         collision=args.collision, support=not args.no_support)
        poses, _ = read_grasps(args.grasps)
        if args.no_support and not args.gravity:
            trial = _trial_with(trial, gravity="after_close")
            meta["trial"] = _config(trial)
        tasks = [GraspTask(index=i, pose=T_world_mesh @ P, target=0, info={"class": world.objects[0].label or "mesh"})
                 for i, P in enumerate(poses)]
        job = ValidationJob(world=world, gripper=gripper, tasks=tuple(tasks), settings=trial, seed=seed,
                            geometry=geometry)
        meta.update({"mesh": str(args.mesh), "T_world_from_mesh": np.round(T_world_mesh, 9).tolist()})
    else:
        from scene_gen.grasping.evaluate import plan_scene_files, tasks_from_plans
        from scene_gen.grasping.scene_model import load_scene_world, resolve_scene

        files = resolve_scene(args.scene)
        sw = load_scene_world(files)
        if args.grasps:
            poses, ids = read_grasps(args.grasps)
            if Path(args.grasps).suffix.lower() == ".npz":
                seed, trial = _stored_labels_replay(args, meta["gripper_hash"], trial)
                meta["seed"], meta["trial"] = seed, _config(trial)
            tasks = []
            for i, P in enumerate(poses):
                iid = ids[i] if ids else None
                target = sw.world.index_of(iid) if iid is not None else None
                cls = sw.world.objects[target].label if target is not None else ""
                tasks.append(GraspTask(index=i, pose=P, target=target, info={"instance": iid, "class": cls}))
        else:
            if args.top < 1:
                raise ConfigError(f"--top must be >= 1, got {args.top}")
            planned = plan_scene_files(files, geometry, _planner(args), instances=args.instances, world=sw)
            tasks = tasks_from_plans(planned, top=args.top)
        job = ValidationJob(world=sw.world, gripper=gripper, tasks=tuple(tasks), settings=trial, seed=seed,
                            geometry=geometry)
        meta.update({"scene": files.scene_id, "convex_fallback": list(sw.convex_fallback)})
    meta["objects"] = [{"name": o.name, "instance": o.instance_id, "class": o.label, "mass": o.mass,
                        "friction": o.friction} for o in job.world.objects]
    report = validate(job, args.workers)
    record = results_record([report], meta)
    objects = None
    if args.scene:
        from scene_gen.grasping.evaluate import scene_object_outcomes
        from scene_gen.grasping.scene_model import load_cloud

        visible = set(np.unique(load_cloud(files.cloud).instance).tolist()) if files.cloud is not None else None
        objects = scene_object_outcomes(sw, report, visible)
        record["objects"] = objects
        record["summary"]["objects"] = len(objects)
        record["summary"]["objects_lifted"] = sum(o["lifted"] for o in objects)
    if args.save:
        from scene_gen.grasping.evaluate import scene_cloud
        from toolkit.vis.rerun_log import GRASP_FAILURE, GRASP_SUCCESS

        cloud = scene_cloud(files, args.instances)
        grasps = [(t.pose, f"{t.info.get('class') or 'grasp'} #{t.index}: {r.reason}",
                   GRASP_SUCCESS if r.reason == "success" else GRASP_FAILURE)
                  for t, r in zip(report.tasks, report.results, strict=True)]
        save_grasp_recording(args.save, cloud, grasps, geometry, _instance_names(sw))
    if args.png:
        _grasp_png(args.png, files, args.instances, report, geometry)
    if out:
        write_json_atomic(out[0], record)
        write_results_csv(out[1], [report])
        print(f"wrote {out[0]} and {out[1].name}", file=sys.stderr)
    _print_report(record, time.perf_counter() - t0, len(job.tasks), args.workers)
    if objects is not None:
        from scene_gen.grasping.evaluate import object_headline

        print(f"{files.scene_id}: {object_headline(objects)} (an object without a grasp counts as not lifted)")
    return 0


def _stored_labels_replay(args, current_hash: str, trial):
    """(trial seed, trial settings) to replay a scene's stored grasps.npz with: its trial seed (or --seed) and
    its stored protocol (field `trial`), unless trial settings were given on the command line (`--trial`,
    `--shake`, `--gravity`: then those, with a note on stderr when they differ from the stored ones, as the
    outcomes may then differ). ConfigError when another gripper made them."""
    from scene_gen.grasping.labels import read_scene_grasps, scalar
    from toolkit.errors import ConfigError

    z = read_scene_grasps(args.grasps)
    stored_hash = str(scalar(z["gripper_hash"]))
    stored_seed = int(scalar(z["trial_seed"])) if "trial_seed" in z else 0
    stored_name = str(scalar(z["gripper"])) if "gripper" in z else "?"
    if stored_hash != current_hash:
        raise ConfigError(f"{args.grasps}: field 'gripper_hash' says gripper {stored_name!r} ({stored_hash[:12]}) made "
                          f"these grasps, but this run uses another one ({current_hash[:12]}); pass the same --gripper")
    if "trial" in z:
        from scene_gen.grasping.labels import trial_json
        from scene_gen.grasping.trial import TrialSettings
        from toolkit.config import config_from_dict

        stored = str(scalar(z["trial"]))
        given = bool(args.trial) or getattr(args, "shake", False) or bool(getattr(args, "gravity", None))
        if not given:
            try:
                trial = config_from_dict(TrialSettings, json.loads(stored), prefix="trial.")
            except (ValueError, ConfigError) as exc:
                raise ConfigError(f"{args.grasps}: field 'trial' is not a TrialSettings record ({exc})") from None
        elif stored != trial_json(trial):
            print(f"note: {args.grasps} was labelled with other trial settings (field 'trial') than the ones given; "
                  "outcomes may differ", file=sys.stderr)
    return _seed(args, stored_seed), trial


def _grasp_png(path: str, files, instances, report, geometry) -> None:
    """The scene's cloud (RGB) with every validated grasp drawn in its outcome's colour, as a PNG."""
    import numpy as np

    from scene_gen.grasping.evaluate import scene_cloud
    from toolkit.vis.pictures import grasp_picture
    from toolkit.vis.sheet import write_png

    cloud = scene_cloud(files, instances)
    rgb = None
    if files.cloud is not None:
        with np.load(files.cloud, allow_pickle=False) as z:
            rgb = z["color"] if len(z["color"]) == len(cloud.xyz) else None
    poses = np.stack([t.pose for t in report.tasks]) if report.tasks else np.zeros((0, 4, 4))
    outcomes = ["success" if r.reason == "success" else "failure" for r in report.results]
    write_png(path, grasp_picture(cloud.xyz, rgb, poses, geometry.boxes, outcomes, instance=cloud.instance,
                                  title=f"scene {files.scene_id}: {outcomes.count('success')} of {len(outcomes)} "
                                        "grasps lifted"))
    print(f"wrote {path}", file=sys.stderr)


def _config(obj) -> dict:
    from toolkit.config import config_to_dict

    return config_to_dict(obj)


def _trial_with(trial, **changes):
    from dataclasses import replace

    return replace(trial, **changes)


def _run_dataset(args, gripper, geometry, trial, out, meta) -> int:
    import time

    from scene_gen.grasping.evaluate import GRASPABLE_CLASSES, dataset_scene_refs, evaluate_scenes
    from toolkit.errors import ConfigError
    from toolkit.io import write_json_atomic, write_text_atomic

    t0 = time.perf_counter()
    refs = dataset_scene_refs(args.dataset, args.scenes)
    if args.classes == "graspable":
        classes = GRASPABLE_CLASSES
    elif args.classes == "all":
        classes = None
    else:
        classes = tuple(c.strip() for c in args.classes.split(",") if c.strip())
        if not classes:
            raise ConfigError("--classes must be graspable, all, or a comma-separated list of class names")
    from toolkit.progress import progress, progress_mode

    with progress(total=len(refs), desc="grasp", unit="scene", mode=progress_mode(args)) as bar:
        ev = evaluate_scenes(refs, gripper, geometry, _planner(args), trial, workers=args.workers, seed=_seed(args),
                             classes=classes, predictions=args.instances, progress=lambda _name: bar.update(1))
    print(ev.table("class"))
    print()
    print(ev.table("group"))
    n = len(ev.rows)
    print(f"{n} objects in {len(refs)} scenes in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    if out:
        record = {"format": "tabletop.grasp_evaluation", "version": 1, "meta": {**meta, "dataset": str(args.dataset),
                  "scenes": len(refs), "classes": list(classes) if classes else "all",
                  "instances": str(args.instances) if args.instances else "ground_truth"},
                  "lifted": round(ev.success_rate(), 6), "objects": list(ev.rows)}
        write_json_atomic(out[0], record)
        import csv
        import io

        buf = io.StringIO()
        keys = ["scene", "instance", "class", "group", "reason", "source", "score", "lift", "detail"]
        if args.instances:
            keys.insert(4, "iou")
        w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n", extrasaction="ignore")
        w.writeheader()
        for r in ev.rows:
            w.writerow({k: "" if r.get(k) is None else r.get(k) for k in keys})
        write_text_atomic(out[1], buf.getvalue())
        print(f"wrote {out[0]} and {out[1].name}", file=sys.stderr)
    return 0


# ---------------------------------------------------------------------------------------- parsers


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gripper", default=None, help=GRIPPER_HELP)
    p.add_argument("--gripper-opt", nargs="*", default=[], metavar="KEY=VALUE",
                   help="fields of the parametric gripper (max_opening=0.08 force_limit=70 ...)")
    p.add_argument("--planner", nargs="*", default=[], metavar="KEY=VALUE", help="planner settings (PlannerSettings)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the antipodal sampling and the trial noise (default 0; a grasps.npz: its trial seed)")


def register_grasp(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("grasp", help="plan grasps on generated scenes and validate them in MuJoCo",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    gsub = p.add_subparsers(dest="grasp_command", metavar="plan|validate", parser_class=type(p))
    gsub.required = True

    pl = gsub.add_parser("plan", help="plan grasps for the objects of a scene from its fused cloud")
    pl.add_argument("--scene", required=True, help="DIR/idN (DIR a dataset root), a sidecar folder or a scene.npz")
    pl.add_argument("--instances", default=None, help="predicted instances (.npz with instance_label, optional xyz)")
    pl.add_argument("--out", required=True, help="output .json (a .csv of the grasps is written beside it)")
    pl.add_argument("--top", type=int, default=10, help="grasps written per object (default 10)")
    pl.add_argument("--instance", type=int, action="append", default=[], help="plan only this instance id (repeatable)")
    pl.add_argument("--save", default=None, metavar="FILE.rrd", help="also write a rerun recording of the cloud and grasps")
    _common(pl)
    add_progress_flags(pl)
    pl.set_defaults(func=quietable(_run_plan))

    va = gsub.add_parser("validate", help="validate grasps in MuJoCo (a mesh, a scene, or a whole dataset)")
    va.add_argument("--mesh", default=None, help="a single mesh file (any format trimesh reads)")
    va.add_argument("--scene", default=None, help="DIR/idN (DIR a dataset root), a sidecar folder or a scene.npz")
    va.add_argument("--dataset", default=None, help="a dataset root: plan and validate the best grasp per object")
    va.add_argument("--grasps", default=None, help="M x 4 x 4 poses (.npy; mesh frame with --mesh), a plan .json, "
                    "or a scene's grasps.npz (stored labels: replayed with their trial seed)")
    va.add_argument("--instances", default=None, help="predicted instances to plan from: a .npz with --scene (no "
                    "--grasps), or with --dataset a `tabletop segment` output folder (<scene>.npz per scene)")
    va.add_argument("--top", type=int, default=1, help="planned grasps validated per object (default 1)")
    va.add_argument("--out", default=None, help="output .json (a .csv is written beside it)")
    va.add_argument("--save", default=None, metavar="FILE.rrd",
                    help="--scene: also write a rerun recording of the cloud and the grasps, coloured by outcome")
    va.add_argument("--png", default=None, metavar="FILE.png",
                    help="--scene: also draw the grasps on the cloud, coloured by outcome, as a PNG (no display needed)")
    va.add_argument("--workers", type=int, default=1, help="worker processes (default 1); results do not depend on it")
    va.add_argument("--trial", nargs="*", default=[], metavar="KEY=VALUE", help="trial settings (TrialSettings)")
    va.add_argument("--shake", action="store_true", help="shake the lifted object")
    va.add_argument("--gravity", choices=("on", "off", "after_close"), default=None, help="gravity (default on)")
    va.add_argument("--no-support", action="store_true", help="--mesh: no ground plane (gravity after closing)")
    va.add_argument("--mass", type=float, default=None, help="--mesh: mass in kg (default: from the class density)")
    va.add_argument("--friction", type=float, default=None, help="--mesh: friction coefficient")
    va.add_argument("--class", dest="class_name", default=None, help="--mesh: TO-Scene class for density/friction")
    va.add_argument("--collision", default="auto", help="--mesh: auto, convex or a CoACD preset (default auto)")
    va.add_argument("--scenes", type=int, default=None, help="--dataset: only the first N scenes")
    va.add_argument("--classes", default="graspable", help="--dataset: graspable (default), all, or a comma list")
    _common(va)
    add_progress_flags(va)
    va.set_defaults(func=quietable(_run_validate))
