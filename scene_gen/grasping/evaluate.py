"""Plan and validate grasps on generated scenes: per scene, and over a whole dataset.

`scene_jobs` plans grasps for every object of a scene from its fused cloud (ground-truth instance
labels, or predicted ones) and makes a `scene_gen.grasping.validate.ValidationJob` of the best `top`
candidates per object. `evaluate_dataset` does it for every scene of a dataset root and returns the
per-class summary that `tabletop grasp validate --dataset` prints.

Graspable classes: the issue's groups mapped to TO-Scene class names (`GRASPABLE_GROUPS`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scene_gen.assets.collision import DecompositionCache
from scene_gen.grasping.gripper import GripperGeometry, GripperModel
from scene_gen.grasping.planner import ObjectPlan, PlannerSettings, plan_scene
from scene_gen.grasping.scene_model import (
    Cloud,
    SceneFiles,
    SceneWorld,
    load_cloud,
    load_instances,
    load_scene_world,
    resolve_scene,
)
from scene_gen.grasping.trial import TrialSettings
from scene_gen.grasping.validate import GraspTask, ValidationJob, ValidationReport, summarize, validate_many
from toolkit.errors import FormatError

#: The graspable groups of the issue and the TO-Scene classes (toolkit.taxonomy names) in each.
GRASPABLE_GROUPS: dict[str, tuple[str, ...]] = {
    "can": ("can",),
    "bottle": ("bottle",),
    "mug": ("mug",),
    "bowl": ("bowl",),
    "book": ("book",),
    "box-like": ("charger", "eraser", "remote_control", "phone", "calculator"),
    "fruit": ("fruit",),
}
GRASPABLE_CLASSES: tuple[str, ...] = tuple(c for group in GRASPABLE_GROUPS.values() for c in group)


def group_of(class_name: str) -> str:
    """The graspable group of a class name, or "other"."""
    for g, classes in GRASPABLE_GROUPS.items():
        if class_name in classes:
            return g
    return "other"


@dataclass(frozen=True, eq=False)
class PlannedScene:
    """A scene's world, its cloud, the plans per instance id and whether the instances were ground truth."""

    files: SceneFiles
    world: SceneWorld
    cloud: Cloud
    plans: dict[int, ObjectPlan]
    ground_truth: bool
    instance_classes: dict[int, str] = field(default_factory=dict)


def scene_cloud(files: SceneFiles, instances: str | Path | None = None) -> Cloud:
    """The scene's fused cloud with its ground-truth instances, or with the predicted `instances` (.npz)."""
    cloud = load_cloud(files.cloud) if files.cloud is not None else None
    if instances is not None:
        cloud = load_instances(instances, cloud)
    if cloud is None:
        raise FormatError(f"{files.scene}: no fused cloud found beside this scene; pass --instances with xyz")
    return cloud


def plan_scene_files(files: SceneFiles, geometry: GripperGeometry, settings: PlannerSettings | None = None,
                     instances: str | Path | None = None, cache: DecompositionCache | None = None,
                     only: Sequence[int] | None = None, world: SceneWorld | None = None) -> PlannedScene:
    """Plans for the objects of a generated scene, from its fused cloud's instance labels (or `instances`)."""
    settings = settings or PlannerSettings()
    world = world or load_scene_world(files, cache)
    cloud = scene_cloud(files, instances)
    plans = plan_scene(cloud.xyz, cloud.instance, geometry, settings, support_height=world.scene.table_top_height,
                       instances=tuple(only) if only else None)
    classes: dict[int, str] = {}
    if instances is not None and files.cloud is not None:
        gt = load_cloud(files.cloud)
        if len(gt.instance) == len(cloud.instance):
            classes = predicted_instance_classes(gt.instance, cloud.instance, world)
    elif instances is not None:  # no ground truth beside the scene: the file's own per-point classes, if any
        classes = instance_classes_of_file(instances, cloud.instance)
    return PlannedScene(files, world, cloud, plans, ground_truth=instances is None, instance_classes=classes)


def predicted_instance_classes(gt: np.ndarray, pred: np.ndarray, world: SceneWorld) -> dict[int, str]:
    """Class name of each predicted instance: the class of the ground-truth object most of its points
    belong to ("background" when most are not an object). gt, pred: (N,) instance ids of the same points."""
    gt, pred = np.asarray(gt, np.int64), np.asarray(pred, np.int64)
    names = {o.instance_id: o.label for o in world.world.objects}
    out: dict[int, str] = {}
    for q in np.unique(pred[pred > 0]).tolist():
        ids, counts = np.unique(gt[pred == q], return_counts=True)
        g = int(ids[np.argmax(counts)])  # ties: the smaller id (np.unique sorts)
        out[q] = names.get(g, "background") if g > 0 else "background"
    return out


def instance_classes_of_file(path: str | Path, instance: np.ndarray) -> dict[int, str]:
    """Class name of each instance from the per-point classes stored beside the instance labels
    (`semantic_label` of a TO-Scene file, `semantic` of a `tabletop segment` prediction): the majority
    class of its points. {} when the file has none."""
    from toolkit.taxonomy import class_name

    with np.load(path, allow_pickle=False) as z:
        key = next((k for k in ("semantic_label", "semantic") if k in z.files), None)
        sem = np.asarray(z[key]).astype(np.int64) if key else None
    if sem is None or sem.shape != instance.shape:
        return {}
    out = {}
    for q in np.unique(instance[instance > 0]).tolist():
        ids, counts = np.unique(sem[instance == q], return_counts=True)
        out[q] = class_name(int(ids[np.argmax(counts)]))
    return out


def scene_object_outcomes(world: SceneWorld, report: ValidationReport | None,
                          visible: Sequence[int] | None = None) -> list[dict]:
    """One row per object of the scene (those in `visible` when given: the instance ids its cloud shows):
    instance, class, trials (how many targeted it), lifted (any of them succeeded) and reason: "success",
    the most frequent failure, or "no_grasp" when no trial targeted it. Trials whose target was inferred
    count for the object they found."""
    by_name: dict[str, list[str]] = {}
    if report is not None:
        for r in report.results:
            by_name.setdefault(r.target, []).append(r.reason)
    rows = []
    for o in world.world.objects:
        if visible is not None and o.instance_id not in visible:
            continue
        reasons = by_name.get(o.name, [])
        if "success" in reasons:
            reason = "success"
        elif reasons:
            reason = max(sorted(set(reasons)), key=reasons.count)
        else:
            reason = "no_grasp"
        rows.append({"instance": o.instance_id, "class": o.label, "group": group_of(o.label), "trials": len(reasons),
                     "lifted": reason == "success", "reason": reason})
    return rows


def object_headline(rows: Sequence[dict]) -> str:
    """'lifted 2 of 5 objects (40.0 %); 3 got no grasp' for `scene_object_outcomes` rows."""
    n, ok = len(rows), sum(r["lifted"] for r in rows)
    none = sum(r["reason"] == "no_grasp" for r in rows)
    text = f"lifted {ok} of {n} objects ({100 * ok / max(n, 1):.1f} %)"
    return text + (f"; {none} got no grasp" if none else "")


def tasks_from_plans(planned: PlannedScene, top: int = 1) -> list[GraspTask]:
    """The best `top` candidates of every object as tasks; an object without a candidate gets none."""
    tasks = []
    w = planned.world.world
    for iid, plan in sorted(planned.plans.items()):
        target = None
        cls = planned.instance_classes.get(iid, "")
        if planned.ground_truth:
            try:
                target = w.index_of(iid)
                cls = w.objects[target].label
            except Exception:
                target = None
        for rank, c in enumerate(plan.candidates[:top]):
            tasks.append(GraspTask(index=len(tasks), pose=c.pose, target=target,
                                   info={"instance": iid, "class": cls, "group": group_of(cls), "rank": rank,
                                         "source": c.source, "score": c.score, "width": c.width, "fit": plan.best_fit}))
    return tasks


@dataclass(frozen=True, eq=False)
class DatasetEvaluation:
    """Per-object outcomes of the best planned grasp over a dataset.

    rows: one dict per object: scene, instance, class, group, reason ("no_grasp" when planning found
    none), detail, source, score.  reports: the validation reports per scene.
    """

    rows: tuple[dict, ...]
    reports: tuple[ValidationReport, ...]

    def table(self, key: str = "class", classes: Sequence[str] | None = None) -> str:
        """Rows per `key` value: objects, lifted share, and a count per outcome (no_grasp included)."""
        from scene_gen.grasping.trial import REASONS

        cols = ["no_grasp", *REASONS[1:]]
        cols += [c for c in ("not_segmented", "merged") if any(r["reason"] == c for r in self.rows)]  # predicted
        by: dict[str, list[dict]] = {}
        for r in self.rows:
            if classes is not None and r["class"] not in classes:
                continue
            by.setdefault(str(r[key]), []).append(r)
        head = f"{key:<16} {'objects':>7} {'lifted':>7}  " + " ".join(f"{c:>17}" for c in cols)
        lines = [head]
        everything = [r for v in by.values() for r in v]
        for name, rows in [*sorted(by.items()), ("all", everything)]:
            n = len(rows)
            ok = sum(r["reason"] == "success" for r in rows)
            counts = {c: sum(r["reason"] == c for r in rows) for c in cols}
            lines.append(f"{name:<16} {n:>7} {100 * ok / max(n, 1):>6.1f}%  " + " ".join(f"{counts[c]:>17}" for c in cols))
        return "\n".join(lines)

    def success_rate(self, classes: Sequence[str] | None = None) -> float:
        rows = [r for r in self.rows if classes is None or r["class"] in classes]
        return sum(r["reason"] == "success" for r in rows) / max(len(rows), 1)


#: A ground-truth object counts as segmented when a predicted instance covers it with at least this point IoU.
MIN_SEGMENT_IOU = 0.25


def match_segments(gt: np.ndarray, pred: np.ndarray, objects: Sequence[int],
                   min_iou: float = MIN_SEGMENT_IOU) -> dict[int, tuple[int, float, str]]:
    """Which predicted instance a robot would grasp each ground-truth object by.

    gt, pred: (N,) instance ids of the same points (0 / -1: no object). For each id of `objects`:
    (predicted id, point IoU, "") for the predicted instance with the highest IoU with it, or
    (0, best IoU, reason) with reason "not_segmented" (no prediction reaches `min_iou`) or "merged"
    (its best prediction is matched to another object with a higher IoU: one segment, one grasp).
    """
    gt, pred = np.asarray(gt, np.int64), np.asarray(pred, np.int64)
    both = (gt > 0) & (pred > 0)
    g_ids, g_size = np.unique(gt[gt > 0], return_counts=True)
    p_ids, p_size = np.unique(pred[pred > 0], return_counts=True)
    pairs, inter = np.unique(np.stack([gt[both], pred[both]], 1), axis=0, return_counts=True)
    gsz, psz = dict(zip(g_ids.tolist(), g_size.tolist(), strict=True)), dict(zip(p_ids.tolist(), p_size.tolist(), strict=True))
    best: dict[int, tuple[int, float]] = {}
    for (g, q), n in zip(pairs.tolist(), inter.tolist(), strict=True):
        iou = n / (gsz[g] + psz[q] - n)
        if iou > best.get(g, (0, -1.0))[1] or (iou == best[g][1] and q < best[g][0]):
            best[g] = (q, iou)
    owner: dict[int, tuple[int, float]] = {}  # predicted id -> (gt id, iou) of its strongest claim
    for g in sorted(objects):
        q, iou = best.get(g, (0, 0.0))
        if q and iou >= min_iou and iou > owner.get(q, (0, -1.0))[1]:
            owner[q] = (g, iou)
    out: dict[int, tuple[int, float, str]] = {}
    for g in objects:
        q, iou = best.get(g, (0, 0.0))
        if not q or iou < min_iou:
            out[g] = (0, iou, "not_segmented")
        elif owner[q][0] != g:
            out[g] = (0, iou, "merged")
        else:
            out[g] = (q, iou, "")
    return out


def _relabelled_by_prediction(cloud: Cloud, pred: Cloud, matches: dict[int, tuple[int, float, str]]) -> Cloud:
    """The cloud with each matched object's points replaced by its predicted segment (other points: 0)."""
    inst = np.zeros(len(cloud.instance), np.int64)
    for g, (q, _, _) in matches.items():
        if q:
            inst[pred.instance == q] = g
    return Cloud(cloud.xyz, inst, pred.source)


def prediction_file(predictions: str | Path, scene_id: str) -> Path:
    """`predictions/<scene_id>.npz` (a `tabletop segment` output folder); FormatError when missing."""
    path = Path(predictions) / f"{scene_id}.npz"
    if not path.is_file():
        raise FormatError(f"{path}: no predicted instances for scene {scene_id} (run `tabletop segment` on the "
                          f"dataset with --out {predictions})")
    return path


def evaluate_scene(ref: str | Path, gripper: GripperModel, geometry: GripperGeometry, planner: PlannerSettings,
                   trial: TrialSettings, seed: int = 0, cache_root: str | None = None,
                   classes: Sequence[str] | None = None,
                   predictions: str | None = None) -> tuple[list[dict], ValidationReport | None]:
    """Plan and validate the best grasp of each object of one scene, in this process: (one row per
    object, the validation report or None when no object is of `classes`).

    Ground-truth instances by default. With `predictions` (a `tabletop segment` folder), each object is
    grasped from the predicted segment that covers it best (`match_segments`; the rows get its `iou`);
    an object no segment covers fails as "not_segmented" or "merged", and the trial targets the object
    the segment was matched to, so a grasp on a wrong or merged segment fails in simulation.
    """
    cache = DecompositionCache(cache_root) if cache_root is not None else None
    files = resolve_scene(ref)
    world = load_scene_world(files, cache)
    only = [o.instance_id for o in world.world.objects if classes is None or o.label in classes]
    if not only:
        return [], None
    matches: dict[int, tuple[int, float, str]] = {}
    if predictions is None:
        planned = plan_scene_files(files, geometry, planner, cache=cache, only=only if classes else None, world=world)
    else:
        if files.cloud is None:
            raise FormatError(f"{files.scene}: no fused cloud beside this scene to align predictions with")
        cloud = load_cloud(files.cloud)
        pred = load_instances(prediction_file(predictions, files.scene_id), cloud)
        seen = set(np.unique(cloud.instance).tolist())
        only = [g for g in only if g in seen]  # the objects the ground-truth evaluation plans for
        matches = match_segments(cloud.instance, pred.instance, only)
        segmented = [g for g in only if matches[g][0]]
        relabelled = _relabelled_by_prediction(cloud, pred, matches)
        plans = plan_scene(relabelled.xyz, relabelled.instance, geometry, planner,
                           support_height=world.scene.table_top_height, instances=tuple(segmented)) if segmented else {}
        # the trial targets the matched object (ground_truth=True: instance ids are the scene's own)
        planned = PlannedScene(files, world, relabelled, plans, ground_truth=True)
    tasks = tasks_from_plans(planned, top=1)
    job = ValidationJob(world=world.world, gripper=gripper, tasks=tuple(tasks), settings=trial, seed=seed,
                        geometry=geometry)
    report = validate_many([job], 1)[0]
    by_instance = {t.info["instance"]: (t, r) for t, r in zip(report.tasks, report.results, strict=True)}
    rows = []
    for iid in sorted(set(planned.plans) | set(matches)):
        k = world.world.index_of(iid)
        cls = world.world.objects[k].label
        row = {"scene": files.scene_id, "instance": iid, "class": cls, "group": group_of(cls)}
        if matches:
            row["iou"] = round(float(matches[iid][1]), 6)
        if matches and not matches[iid][0]:
            row.update({"reason": matches[iid][2], "detail": f"best predicted segment IoU {matches[iid][1]:.2f}",
                        "source": "", "score": None, "lift": None})
        elif iid in by_instance:
            t, r = by_instance[iid]
            row.update({"reason": r.reason, "detail": r.detail, "source": t.info["source"],
                        "score": round(float(t.info["score"]), 6),
                        "lift": None if not np.isfinite(r.lift) else round(r.lift, 6)})
        else:
            row.update({"reason": "no_grasp", "detail": f"no candidate survived planning ({planned.plans[iid].rejected})",
                        "source": "", "score": None, "lift": None})
        rows.append(row)
    return rows, report


def evaluate_scenes(refs: Sequence[str | Path], gripper: GripperModel, geometry: GripperGeometry,
                    planner: PlannerSettings | None = None, trial: TrialSettings | None = None,
                    workers: int = 1, seed: int = 0, cache: DecompositionCache | None = None,
                    classes: Sequence[str] | None = None, progress=None,
                    predictions: str | Path | None = None) -> DatasetEvaluation:
    """`evaluate_scene` for every scene, spread over `workers` processes (one scene per task); the rows
    are in scene order and the same for any worker count.

    `classes`: only objects of these class names are planned for and counted (all when None).
    `predictions`: a `tabletop segment` output folder to plan from instead of ground-truth instances.
    `progress(scene_id)` is called as scenes finish.
    """
    planner = planner or PlannerSettings()
    trial = trial or TrialSettings()
    cache_root = str(cache.root) if cache is not None else None
    pred = str(predictions) if predictions is not None else None
    args = [(ref, gripper, geometry, planner, trial, seed, cache_root, tuple(classes) if classes else None, pred)
            for ref in refs]
    outcomes: list = [None] * len(args)
    if workers <= 1 or len(args) <= 1:
        for i, a in enumerate(args):
            outcomes[i] = evaluate_scene(*a)
            if progress:
                progress(Path(a[0]).name)
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(evaluate_scene, *a): i for i, a in enumerate(args)}
            for fut in as_completed(futures):
                outcomes[futures[fut]] = fut.result()
                if progress:
                    progress(Path(args[futures[fut]][0]).name)
    rows = [row for rs, _ in outcomes for row in rs]
    reports = [rep for _, rep in outcomes if rep is not None]
    return DatasetEvaluation(rows=tuple(rows), reports=tuple(reports))


def dataset_scene_refs(root: str | Path, limit: int | None = None) -> list[Path]:
    """`root/idN` references of every finished scene of a dataset root, in index order."""
    root = Path(root)
    ids = sorted({p.parent.name for p in root.glob("sidecar/TO-*/id*/scene.npz")}, key=lambda s: int(s[2:]))
    if not ids:
        raise FormatError(f"{root}: no generated scenes (expected sidecar/TO-<variant>/id<N>/scene.npz)")
    refs = [root / i for i in ids]
    return refs[:limit] if limit else refs


__all__ = ["GRASPABLE_CLASSES", "GRASPABLE_GROUPS", "DatasetEvaluation", "PlannedScene", "dataset_scene_refs",
           "evaluate_scene", "evaluate_scenes", "group_of", "object_headline", "plan_scene_files", "predicted_instance_classes",
           "scene_object_outcomes", "summarize", "tasks_from_plans"]
