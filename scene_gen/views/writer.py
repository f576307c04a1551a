"""Per-view outputs of a generated scene: what `write_scene` writes for `output.views` / `output.visibility`.

Layout under the dataset root DIR (variant "vanilla"; split = the scene's TO-Scene split):

    DIR/sidecar/TO-vanilla/id<N>/visibility.npz         views_seen (N,) uint8: views that saw each cloud point
    DIR/views/TO-vanilla/frames/<split>/id<N>/          scene_gen.views.frames (frames.json, labels.json, PNGs)
    DIR/views/TO-vanilla/coco/parts/<split>/id<N>.json  scene_gen.views.coco (this scene's images, annotations)
    DIR/views/TO-vanilla/coco/images/<split>/id<N>/     colour images for coco when frames is not written
    DIR/views/TO-vanilla/coco/<split>.json              merged at the end of every run (finished scenes only)
    DIR/views/TO-vanilla/bop/<split>/<index 6>/         scene_gen.views.bop (scenewise BOP; scene_gt.json and
    DIR/views/TO-vanilla/bop/models/                    models/ written at the end of every run: object ids)

Atomicity: a scene's view folder is written under `<name>.tmp-<pid>` and renamed into place; the scene is
finished only when its sidecar scene.json (written after, listing every view file with the manifest's
hashes) exists, so a killed run leaves nothing that a resume trusts; the unfinished scene is rewritten.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scene_gen.views.bop import finalize_bop, scene_folder, write_scene_bop
from scene_gen.views.coco import merge_coco, scene_coco
from scene_gen.views.frames import depth_scale_for, fast_png, put, write_scene_frames
from scene_gen.views.visibility import (
    ObjectInView,
    instance_visibility,
    objects_in_views,
    views_seeing_points,
)
from toolkit.contracts import LabelledCloud, RenderedView, Scene
from toolkit.io import pid_alive, temporary_owner, write_json_atomic, write_npz_atomic

VISIBILITY_FILE = "visibility.npz"


@dataclass(frozen=True, eq=False)
class SceneViews:
    """What the per-view writers need of one scene, computed in memory before writing.

    measured / clean: the views as the sensor reported them / as rendered at the true poses.
    per_view: per view, per object (instance order) its ObjectInView. views_seen: (N,) uint8 per cloud point.
    visibility: the per-instance records of scene.json. formats: the `output.views` entries.
    """

    measured: tuple[RenderedView, ...]
    clean: tuple[RenderedView, ...]
    per_view: tuple[tuple[ObjectInView, ...], ...]
    views_seen: np.ndarray
    visibility: list[dict[str, Any]]
    formats: tuple[str, ...]
    seconds: float = 0.0


def scene_views(scene: Scene, measured, clean, cloud: LabelledCloud, cfg) -> SceneViews:
    """Visibility of every object in every view and of every cloud point (tolerances of `cfg.labels`)."""
    t0 = time.perf_counter()
    per_view = objects_in_views(scene, tuple(clean), tuple(measured))
    seen = views_seeing_points(cloud.xyz, tuple(clean), cfg.labels.vote_tolerance, cfg.labels.vote_tolerance_z2)
    return SceneViews(tuple(measured), tuple(clean), per_view, seen, instance_visibility(scene, per_view, cloud),
                      tuple(cfg.output.views), time.perf_counter() - t0)


def views_root(root: Path, folder: str) -> Path:
    return root / "views" / folder


def _fresh(final: Path) -> Path:
    """A temporary folder beside `final` (`<name>.tmp-<pid>`); removes `final` (an unfinished scene's) and dead
    writers' temporaries of it first."""
    final.parent.mkdir(parents=True, exist_ok=True)
    for old in final.parent.glob(f"{final.name}.tmp-*"):
        owner = temporary_owner(old)
        if owner is not None and (owner == os.getpid() or not pid_alive(owner)):
            shutil.rmtree(old, ignore_errors=True)
    if final.exists():
        shutil.rmtree(final)
    tmp = final.with_name(f"{final.name}.tmp-{os.getpid()}")
    tmp.mkdir()
    return tmp


def _folder(final: Path, write) -> list[Path]:
    """Run `write(tmp) -> files` on a fresh temporary folder and rename it to `final`; on any error the
    temporary is removed and `final` does not exist. Returns the files at their final paths."""
    tmp = _fresh(final)
    try:
        files = write(tmp)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [final / Path(f).relative_to(tmp) for f in files]


def write_scene_views(sv: SceneViews, scene: Scene, scene_index: int, split: str, root: Path, folder: str,
                      sidecar: Path) -> dict[str, str]:
    """Write one scene's visibility sidecar and view folders; returns {name: path relative to root} of
    every file written (for scene.json's `files` and the manifest's hashes), and of the scene's BOP
    scene_gt.json, which `finalize_views` writes at the end of the run before the manifest is made."""
    written: list[Path] = [write_npz_atomic(sidecar / VISIBILITY_FILE, {"views_seen": sv.views_seen})]
    vroot = views_root(root, folder)
    sid = scene.scene_id
    names = [f"{i:06d}.png" for i in range(len(sv.clean))]
    scale = depth_scale_for(sv.measured + sv.clean)
    frames = None
    if "frames" in sv.formats:
        frames = vroot / "frames" / split / sid
        written += _folder(frames, lambda tmp: write_scene_frames(tmp, sv.measured, sv.clean, scale))
        file_names = [f"frames/{split}/{sid}/color/{n}" for n in names]
    if "coco" in sv.formats:
        if "frames" not in sv.formats:
            final = vroot / "coco" / "images" / split / sid
            written += _folder(final, lambda tmp: [put(tmp / n, fast_png(v.color))
                                                   for n, v in zip(names, sv.measured, strict=True)])
            file_names = [f"coco/images/{split}/{sid}/{n}" for n in names]
        part = vroot / "coco" / "parts" / split / f"{sid}.json"
        part.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_json_atomic(part, scene_coco(scene, scene_index, sv.clean, sv.per_view, file_names)))
    if "bop" in sv.formats:
        final = scene_folder(vroot, split, scene_index)
        written += _folder(final, lambda tmp: write_scene_bop(tmp, scene, sv.clean, sv.measured, sv.per_view, scale,
                                                              frames))
        later = final / "scene_gt.json"  # written by finalize_views (object ids), hashed in the manifest after it
    out = {}
    if "bop" in sv.formats:
        written.append(later)
    for p in written:
        rel = Path(p).relative_to(root).as_posix()
        out["visibility" if rel.endswith(VISIBILITY_FILE) else rel.split(f"{folder}/", 1)[-1]] = rel
    return out


def finalize_views(root: Path, folder: str, jobs, marker, formats: tuple[str, ...]) -> list[Path]:
    """The run-level view files from the finished scenes (`marker(job)`: a scene's done marker, its scene.json):
    coco/<split>.json merged from the parts (one per split with a finished scene), and for bop the object ids,
    each scene's scene_gt.json and models/. Returns the files written."""
    vroot = views_root(root, folder)
    done = [job for job in jobs if marker(job).exists()]
    out: list[Path] = []
    if "coco" in formats:
        by_split: dict[str, list[Path]] = {}
        for job in done:
            by_split.setdefault(job.split, []).append(vroot / "coco" / "parts" / job.split / f"{job.scene_id}.json")
        out += [merge_coco(parts, vroot / "coco" / f"{split}.json", split) for split, parts in sorted(by_split.items())]
    if "bop" in formats and done:
        out += finalize_bop(root, vroot, [(job, json.loads(marker(job).read_text())) for job in done])
    return out
