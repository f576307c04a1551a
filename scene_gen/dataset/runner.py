"""`tabletop generate`: scene -> views -> TSDF -> labelled cloud -> TO-Scene files, for N scenes.

Output layout under the dataset root DIR (variant "vanilla" shown):

    DIR/run.json                                  run settings: seed, preset, resolved config, versions
    DIR/TO-vanilla/{train,val}/id<N>.npz          TO-Scene scene files (exactly five keys)
    DIR/meta_data/TO-vanilla/{train,val}.txt      split lists (dataset line pattern)
    DIR/meta_data/means/TO-vanilla-means.npz      per-class mean box sizes (arr_0, (52, 3) float64)
    DIR/sidecar/TO-vanilla/id<N>/scene.json       scene description, cameras, seeds, config (human-readable)
    DIR/sidecar/TO-vanilla/id<N>/scene.npz        the full Scene contract (meshes included), `toolkit.contracts.load`
    DIR/sidecar/TO-vanilla/id<N>/gt_meshes.glb    ground-truth meshes in the world frame, one node per element
    DIR/sidecar/TO-vanilla/id<N>/timing.json      per-stage seconds (a run log: the only file that differs between runs)
    DIR/manifest.jsonl                            per scene: seed, split, status, sha256 of its files, seconds
    DIR/failures.jsonl                            scenes whose every attempt failed, and why
    DIR/dataset_card.json, DIR/README.md          counts, class histograms, settings, versions, license
    DIR/thumbnails.png                            the first scenes' clouds on a grid, linked from README.md
    DIR/sidecar/TO-vanilla/id<N>/visibility.npz   views that saw each cloud point (output.views / output.visibility)
    DIR/views/TO-vanilla/{frames,bop,coco}/...    per-view outputs of output.views (scene_gen.views.writer)

A scene is finished once its `scene.json` exists (it is written last); a rerun skips finished
scenes, so an interrupted run resumes. Scene k's seed is derive_seed(run seed, "scene", k).
"""

from __future__ import annotations

import importlib.metadata as md
import json
import shutil
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from loaders.toscene import split_line, variant_folder, write_class_means, write_scene_file, write_split_list
from scene_gen.assets.sources import source_kind
from scene_gen.dataset.backends import outcomes
from scene_gen.dataset.bookkeeping import (
    CARD_JSON,
    CARD_README,
    FAILURES,
    MANIFEST,
    THUMBNAILS,
    TIMING,
    dataset_card,
    reason_kind,
    sha256_of,
    write_card,
    write_records,
    write_thumbnails,
)
from scene_gen.dataset.config import GenerateConfig
from scene_gen.dataset.run_lock import run_lock
from scene_gen.dataset.settings_diff import RUN_KEYS, describe_diff, settings_diff
from scene_gen.export.glb import export_glb
from scene_gen.pipeline import label_points, scan_and_fuse, tsdf_settings_of  # noqa: F401 - re-exported
from scene_gen.scenes.build import SceneFailed, build_scene
from scene_gen.sensor.noise import describe as describe_noise
from scene_gen.sensor.scan import sensor_of
from toolkit import __version__
from toolkit.config import config_to_dict
from toolkit.contracts import Camera, LabelledCloud, Scene, save
from toolkit.errors import OutputError
from toolkit.io import (
    ensure_writable_dir,
    output_error,
    remove_stale_temporaries,
    write_json_atomic,
)
from toolkit.seeding import derive_seed
from toolkit.taxonomy import class_name

#: Per-scene stages in run order. "coacd": CoACD decompositions computed (cache misses) while composing or
#: settling, taken out of those two; 0 once the cache is warm (`tabletop assets warm` fills it ahead).
STAGES = ("compose", "coacd", "settle", "render", "noise", "fuse", "label", "views", "grasps", "write")
RUN_FILE = "run.json"
SIDECAR_VERSION = 1


@dataclass(frozen=True)
class SceneJob:
    """Which scene to make: its index, its seed, the table it is on, and that table's split."""

    index: int
    seed: int
    table_index: int
    split: str

    @property
    def scene_id(self) -> str:
        return f"id{self.index}"


def scene_jobs(num_scenes: int, run_seed: int, cfg: GenerateConfig) -> list[SceneJob]:
    """Jobs for scenes 0..num_scenes-1; each scene stands on its own table (table index = scene index)."""
    every, test_every = cfg.split.val_every, cfg.split.test_every
    jobs = []
    for k in range(num_scenes):
        if test_every > 0 and k % test_every == test_every - 1:
            split = "test"
        else:
            split = "val" if every > 0 and k % every == every - 1 else "train"
        jobs.append(SceneJob(index=k, seed=derive_seed(run_seed, "scene", k), table_index=k, split=split))
    return jobs


@dataclass(frozen=True, eq=False)
class SceneResult:
    """Everything made for one scene, before writing."""

    job: SceneJob
    scene: Scene
    cameras: tuple[Camera, ...]
    cloud: LabelledCloud
    skipped: tuple[str, ...]
    seconds: dict[str, float] = field(default_factory=dict)
    attempt: int = 0
    failures: tuple[str, ...] = ()
    removed: tuple[str, ...] = ()
    tracked_cameras: tuple[Camera, ...] = ()  # the poses fusion used (== cameras without pose error)
    quality: dict[str, Any] | None = None  # CloudQuality.as_dict() when output.quality_report is on
    views: Any = None  # scene_gen.views.writer.SceneViews when output.views / output.visibility ask for it
    grasps: Any = None  # scene_gen.grasping.labels.SceneGrasps when grasps.enabled


def make_scene(job: SceneJob, cfg: GenerateConfig) -> SceneResult:
    """Run every stage for one scene in memory (nothing is written): build (compose + settle), then
    `scene_gen.pipeline.scan_and_fuse` (scan, fuse, label, crop, resample)."""
    built = build_scene(job.scene_id, job.seed, cfg)
    want_views = cfg.output.wants_visibility
    scanned = scan_and_fuse(built.scene, cfg, job.seed, keep_views=want_views)
    seconds: dict[str, float] = {**built.seconds, **scanned.seconds}
    views = None
    if want_views:  # issue 18: per-view outputs and visibility (scene_gen.views)
        from scene_gen.views.writer import scene_views

        views = scene_views(built.scene, scanned.views, scanned.clean_views, scanned.cloud, cfg)
        seconds["views"] = views.seconds
    grasps = None
    if cfg.grasps.enabled:  # issue 19: grasps tried in the settled clutter (scene_gen.grasping.labels)
        from scene_gen.grasping.labels import label_scene_for_run

        t0 = time.perf_counter()
        grasps = label_scene_for_run(built.scene, scanned.cloud, cfg, job.seed)
        seconds["grasps"] = time.perf_counter() - t0
    return SceneResult(job=job, scene=built.scene, cameras=scanned.cameras, cloud=scanned.cloud,
                       tracked_cameras=scanned.tracked_cameras, quality=scanned.quality, views=views, grasps=grasps,
                       skipped=built.skipped,
                       seconds=seconds, attempt=built.attempt, failures=built.failures,
                       removed=built.settle.removed if built.settle is not None else ())


# ----------------------------------------------------------------------------------------- paths


@dataclass(frozen=True)
class DatasetPaths:
    root: Path
    variant: str

    @property
    def folder(self) -> str:
        return variant_folder(self.variant)

    def cloud(self, job: SceneJob) -> Path:
        return self.root / self.folder / job.split / f"{job.scene_id}.npz"

    def sidecar(self, job: SceneJob) -> Path:
        return self.root / "sidecar" / self.folder / job.scene_id

    def done_marker(self, job: SceneJob) -> Path:
        return self.sidecar(job) / "scene.json"

    def split_list(self, split: str) -> Path:
        return self.root / "meta_data" / self.folder / f"{split}.txt"

    def means(self) -> Path:
        return self.root / "meta_data" / "means" / f"{self.folder}-means.npz"

    def owned(self) -> list[Path]:
        """What a run owns under the root (removed by --overwrite)."""
        return [self.root / RUN_FILE, self.root / self.folder, self.root / "meta_data", self.root / "sidecar",
                self.root / "views",
                *(self.root / name for name in (MANIFEST, FAILURES, CARD_JSON, CARD_README, THUMBNAILS))]


# ----------------------------------------------------------------------------------------- writing


def provenance(asset) -> dict[str, Any]:
    """Where an object's mesh came from: the scene source (procedural, ycb, library + its folder), the mesh
    id and origin, the import scale, the licence and the materials of its parts."""
    kind, name = source_kind(asset)
    return {"source": kind, **({"library": name} if kind == "library" else {}), "mesh_id": asset.name,
            "origin": asset.source.split("|", 1)[-1], "scale": asset.scale, "license": asset.license or "unknown",
            "textured": asset.texture is not None,
            "materials": [{"name": m.name, "roughness": m.roughness, "specular": m.specular, "metallic": m.metallic}
                          for m in asset.materials]}


def _matrix(T: np.ndarray) -> list[list[float]]:
    return [[float(x) for x in row] for row in T]


def sidecar_record(result: SceneResult, cfg: GenerateConfig, run_seed: int, preset: str, paths: DatasetPaths) -> dict[str, Any]:
    job, scene, cloud = result.job, result.scene, result.cloud
    k = result.cameras[0].intrinsics if result.cameras else None
    return {
        "format": "tabletop.scene_sidecar",
        "version": SIDECAR_VERSION,
        "scene_id": job.scene_id,
        "index": job.index,
        "seed": job.seed,
        "run_seed": run_seed,
        "preset": preset,
        "split": job.split,
        "table_index": job.table_index,
        "config": config_to_dict(cfg),
        "table": {"top_height": scene.table_top_height, "top_size": list(scene.table_top_size),
                  "shape": scene.table_top_shape},
        "lights": [{"position": list(li.position), "intensity": li.intensity, "color": list(li.color),
                    "temperature": li.temperature, "shadows": li.shadows} for li in scene.lights],
        "ambient": scene.ambient if scene.lights else None,
        "objects": [
            {
                "instance_id": o.instance_id,
                "class_id": o.class_id,
                "class_name": class_name(o.class_id),
                "asset": o.asset.name,
                **provenance(o.asset),
                "extents": [float(x) for x in o.asset.extents],
                "T_world_from_object": _matrix(o.T_world_from_object),
            }
            for o in scene.objects
        ],
        "background": [
            {"class_id": b.class_id, "class_name": class_name(b.class_id), "asset": b.asset.name,
             "T_world_from_object": _matrix(b.T_world_from_object)}
            for b in scene.background
        ],
        "skipped_objects": list(result.skipped),
        "fell_off_table": list(result.removed),
        "attempt": result.attempt,
        "failed_attempts": list(result.failures),
        "intrinsics": None if k is None else {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
        "sensor": {"camera": cfg.sensor.camera, "baseline": sensor_of(cfg.sensor).baseline,
                   "renderer": cfg.sensor.renderer, "noise": describe_noise(cfg.sensor.noise)},
        # T_world_from_camera: where the camera was (rendered); T_world_from_camera_tracked: the pose fusion used
        "cameras": [{"name": c.name, "T_world_from_camera": _matrix(c.T_world_from_camera),
                     "T_world_from_camera_tracked": _matrix(t.T_world_from_camera)}
                    for c, t in zip(result.cameras, result.tracked_cameras or result.cameras, strict=True)],
        "points": len(cloud),
        "files": {
            "cloud": paths.cloud(job).relative_to(paths.root).as_posix(),
            "scene": (paths.sidecar(job) / "scene.npz").relative_to(paths.root).as_posix(),
            **({"gt_meshes": (paths.sidecar(job) / "gt_meshes.glb").relative_to(paths.root).as_posix()}
               if cfg.output.write_gt_meshes else {}),
            **({"quality": (paths.sidecar(job) / "quality.json").relative_to(paths.root).as_posix()}
               if result.quality is not None else {}),
        },
    }


def write_scene(result: SceneResult, cfg: GenerateConfig, run_seed: int, preset: str, paths: DatasetPaths) -> float:
    """Write one scene's files (cloud first, sidecar marker last); returns the seconds it took."""
    t0 = time.perf_counter()
    view_files: dict[str, str] = {}
    job = result.job
    cloud_path = paths.cloud(job)
    cloud_path.parent.mkdir(parents=True, exist_ok=True)
    write_scene_file(cloud_path, result.cloud)
    side = paths.sidecar(job)
    side.mkdir(parents=True, exist_ok=True)
    save(result.scene, side / "scene.npz")
    if cfg.output.write_gt_meshes:
        export_glb(result.scene, side / "gt_meshes.glb")
    if result.quality is not None:
        write_json_atomic(side / "quality.json", result.quality)
    if result.views is not None:  # issue 18: visibility sidecar and view folders (scene_gen.views.writer)
        from scene_gen.views.writer import write_scene_views

        view_files = write_scene_views(result.views, result.scene, job.index, job.split, paths.root, paths.folder, side)
    grasp_files: dict[str, str] = {}
    if result.grasps is not None:  # issue 19: grasps.npz + grasps.csv (scene_gen.grasping.labels)
        from scene_gen.grasping.labels import write_scene_grasps

        written = write_scene_grasps(result.grasps, side)
        grasp_files = {k: p.relative_to(paths.root).as_posix() for k, p in written.items()}
    seconds = {**result.seconds, "write": time.perf_counter() - t0}
    write_json_atomic(side / TIMING, {k: round(v, 4) for k, v in seconds.items()})  # run log, not data
    record = sidecar_record(result, cfg, run_seed, preset, paths)
    if result.views is not None:
        record["visibility"] = result.views.visibility
        record["files"].update(view_files)
    if result.grasps is not None:
        record["grasps"] = result.grasps.summary()
        record["files"].update(grasp_files)
    write_json_atomic(paths.done_marker(job), record)
    return time.perf_counter() - t0


def finalize(paths: DatasetPaths, jobs: list[SceneJob], cfg: GenerateConfig) -> tuple[Counter[str], dict[str, str]]:
    """Split lists and class means from every finished scene (rewritten whole, atomically), and the run-level
    view files (COCO per split, BOP models and object ids) when `output.views` asks for them.

    Reads each finished cloud once; returns (its points per class name, {run-level view file relative to the
    root: sha256}) for the dataset card: those files belong to no one scene, so the per-scene manifest cannot
    list them.
    """
    by_split: dict[str, list[str]] = defaultdict(list)
    sizes: dict[int, list[np.ndarray]] = defaultdict(list)
    points: Counter[str] = Counter()
    for job in jobs:
        if not paths.done_marker(job).exists():
            continue
        by_split[job.split].append(split_line(job.index, job.table_index, cfg.fusion.voxel_size))
        with np.load(paths.cloud(job), allow_pickle=False) as npz:
            if job.split == "train":
                for row in npz["bbox"]:
                    sizes[int(row[6])].append(row[3:6].astype(np.float64))
            ids, counts = np.unique(npz["semantic_label"], return_counts=True)
        for i, c in zip(ids.tolist(), counts.tolist(), strict=True):
            points[class_name(int(i)) if i > 0 else "unannotated"] += c
    for split in ("train", "val", "test") if cfg.split.test_every > 0 else ("train", "val"):
        write_split_list(paths.split_list(split), by_split.get(split, []))
    write_class_means(paths.means(), sizes)
    if cfg.output.views:  # issue 18: the per-split COCO files from the finished scenes' parts
        from scene_gen.views.writer import finalize_views

        written = finalize_views(paths.root, paths.folder, jobs, paths.done_marker, cfg.output.views)
        run_files = {f.relative_to(paths.root).as_posix(): sha256_of(f) for f in sorted(written)
                     if f.is_file() and f.name != "scene_gt.json"}  # scene_gt.json: in its scene's manifest entry
        return points, run_files
    return points, {}


# ----------------------------------------------------------------------------------------- the run


@dataclass
class RunSummary:
    written: int = 0
    skipped_existing: int = 0
    failed: int = 0
    points: int = 0
    objects: int = 0
    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    wall_seconds: float = 0.0
    failure_kinds: dict[str, int] = field(default_factory=dict)
    peak_rss_mb: float = 0.0

    def table(self) -> str:
        total = sum(self.seconds.values()) or 1.0
        rate = f" ({3600 * self.written / self.wall_seconds:.0f} scenes/hour, {self.wall_seconds / self.written:.2f} s/scene)" \
            if self.written and self.wall_seconds else ""
        lines = [
            f"scenes written: {self.written}, already done (skipped): {self.skipped_existing}, failed: {self.failed}"
            + (" (reasons in failures.jsonl)" if self.failed else ""),
            f"objects: {self.objects}, points: {self.points}",
            f"wall time: {self.wall_seconds:.1f} s{rate}" + (f", peak memory {self.peak_rss_mb:.0f} MB" if self.peak_rss_mb else ""),
            "stage     seconds   share   (summed over workers)",
        ]
        lines += [f"{s:<9} {self.seconds.get(s, 0.0):>7.2f}  {100 * self.seconds.get(s, 0.0) / total:>5.1f} %"
                  for s in STAGES]
        if self.seconds.get("coacd", 0.0) > 0:
            lines.append("(coacd: convex decompositions computed into the cache; none once it is warm, "
                         "see `tabletop assets warm`)")
        if self.failure_kinds:
            lines.append("failures by reason:")
            lines += [f"  {n:>4}  {kind}" for kind, n in sorted(self.failure_kinds.items(), key=lambda kv: -kv[1])]
        return "\n".join(lines)


def _versions() -> dict[str, str]:
    out = {"tabletop-toolkit": __version__}
    for dist in ("numpy", "open3d", "open3d-cpu", "trimesh", "python-fcl", "manifold3d"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            pass
    return out


def _run_record(num_scenes: int, seed: int, preset: str, cfg: GenerateConfig) -> dict[str, Any]:
    return {"format": "tabletop.generate_run", "version": 1, "seed": seed, "preset": preset,
            "num_scenes": num_scenes, "config": config_to_dict(cfg)}


def prepare_output(root: Path, record: dict[str, Any], paths: DatasetPaths, overwrite: bool) -> None:
    """Make `root` ready: writable, and either empty of a run, the same run (resume) or overwritten."""
    ensure_writable_dir(root)
    run_file = root / RUN_FILE
    if overwrite:
        for p in paths.owned():
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    elif run_file.exists():
        try:
            old = json.loads(run_file.read_text())
        except (OSError, ValueError) as exc:
            raise OutputError(f"{run_file} is unreadable ({exc}); pass --overwrite to start over") from exc
        diff = settings_diff(old if isinstance(old, dict) else {}, record, RUN_KEYS,
                             defaults={"config": config_to_dict(GenerateConfig())})
        if diff:
            raise OutputError(f"{root} holds a run with other settings ({describe_diff(diff)}; earlier -> now, from "
                              f"{run_file}); pass --overwrite to replace that run, or --out another folder")
    remove_stale_temporaries(root)
    write_json_atomic(run_file, {**record, "versions": _versions()})


@dataclass(frozen=True)
class JobOutcome:
    """What making one scene produced, small enough to send back from a worker process."""

    scene_id: str
    seed: int
    seconds: dict[str, float]
    points: int = 0
    objects: int = 0
    failure: tuple[str, ...] | None = None


def run_job(job: SceneJob, cfg: GenerateConfig, run_seed: int, preset: str, root: Path) -> JobOutcome:
    """Make and write one scene (in this process or a worker). A SceneFailed becomes a failure outcome."""
    paths = DatasetPaths(root=root, variant=cfg.output.variant)
    try:
        result = make_scene(job, cfg)
    except SceneFailed as exc:  # every attempt failed its physics check: record why, go on
        return JobOutcome(job.scene_id, job.seed, {}, failure=exc.reasons)
    seconds = dict(result.seconds)
    seconds["write"] = write_scene(result, cfg, run_seed, preset, paths)
    return JobOutcome(job.scene_id, job.seed, seconds, len(result.cloud), len(result.scene.objects))


def _peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def generate_dataset(
    out: str | Path,
    num_scenes: int,
    seed: int,
    cfg: GenerateConfig,
    preset: str = "vanilla",
    overwrite: bool = False,
    progress: str | bool | None = None,
    workers: int = 1,
    ray: bool | str = False,
) -> RunSummary:
    """Make `num_scenes` scenes under `out`; resumes a run with the same settings.

    progress: a `toolkit.progress` mode ("auto", "bar", "lines", "off"); None = "auto", False = "off".
    workers: processes of the local pool (1 = this process). ray: False for the local pool, True for a
    local Ray cluster of `workers` CPUs, or a Ray address ("auto", "ray://host:10001").
    A write failure (disk full, read-only folder) stops the run with an OutputError after recording the
    scenes finished so far; rerunning the same command completes it.
    """
    root = Path(out)
    ensure_writable_dir(root)
    with run_lock(root):  # one run per folder: a second one is refused naming this one (run_lock.py)
        return _generate_locked(root, num_scenes, seed, cfg, preset, overwrite, progress, workers, ray)


def _generate_locked(root: Path, num_scenes: int, seed: int, cfg: GenerateConfig, preset: str, overwrite: bool,
                     progress: str | bool | None, workers: int, ray: bool | str) -> RunSummary:
    """generate_dataset's run, with the folder's run lock held."""
    from toolkit.progress import progress as progress_bar

    paths = DatasetPaths(root=root, variant=cfg.output.variant)
    record = _run_record(num_scenes, seed, preset, cfg)
    prepare_output(root, record, paths, overwrite)
    jobs = scene_jobs(num_scenes, seed, cfg)
    summary = RunSummary()
    failures: dict[str, list[str]] = {}
    start = time.perf_counter()
    todo = [job for job in jobs if not paths.done_marker(job).exists()]
    summary.skipped_existing = len(jobs) - len(todo)
    bar = progress_bar(total=len(jobs), initial=summary.skipped_existing, desc="scenes", unit="scene",
                       mode="auto" if progress is None else progress)
    stopped: OutputError | None = None
    try:
        for outcome in outcomes(run_job, todo, (cfg, seed, preset, root), workers, ray):
            bar.update(1)
            if outcome.failure is not None:
                failures[outcome.scene_id] = list(outcome.failure)
                kind = reason_kind(outcome.failure[-1])
                summary.failure_kinds[kind] = summary.failure_kinds.get(kind, 0) + 1
                continue
            for stage, sec in outcome.seconds.items():
                summary.seconds[stage] = summary.seconds.get(stage, 0.0) + sec
            summary.written += 1
            summary.points += outcome.points
            summary.objects += outcome.objects
            bar.set_postfix(points=outcome.points, objects=outcome.objects)
    except OutputError as exc:
        stopped = exc
    except OSError as exc:  # a write outside atomic_path (a folder's mkdir): the same clean stop
        stopped = output_error(exc.filename or root, exc)
    finally:
        bar.close()
    try:
        point_histogram, run_view_files = finalize(paths, jobs, cfg)
        write_records(root, paths, jobs, failures)
        card = dataset_card(paths, jobs, record, _versions(), point_histogram)
        if run_view_files:
            card["view_files"] = run_view_files
        card["thumbnails"] = write_thumbnails(root, paths, jobs)  # DIR/thumbnails.png, linked from README.md
        write_card(root, card)
    except OutputError as exc:
        stopped = stopped or exc
    except OSError as exc:  # e.g. inodes run out in a split list's mkdir
        stopped = stopped or output_error(exc.filename or root, exc)
    if stopped is not None:
        done = sum(paths.done_marker(j).exists() for j in jobs)
        raise OutputError(f"run stopped: {stopped} ({done} of {len(jobs)} scenes are finished and intact; "
                          "free space or fix the folder, then rerun the same command to complete it)") from stopped
    summary.failed = len(failures)
    summary.wall_seconds = time.perf_counter() - start
    summary.peak_rss_mb = _peak_rss_mb()
    return summary
