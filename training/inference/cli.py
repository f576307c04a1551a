"""`tabletop segment --model CKPT INPUT... --out DIR`: semantic + instance predictions per scene.

INPUT: TO-Scene .npz files, Pointcept scene folders, or folders searched recursively for both
(files inside `meta_data/` and `sidecar/` folders are skipped). For each scene `<name>` the command
writes `DIR/<name>.npz` in the prediction format of `training.evaluation.predictions` (raw ids, full
resolution), which `tabletop evaluate --pred DIR --gt ...` reads, and finally `DIR/segment.json`
(settings and per-scene counts).
Single RGB-D frames (a folder with color/, depth/ and an intrinsics JSON, or `--color F --depth F
--intrinsics F`) are back-projected, levelled as `fuse` levels and written as `DIR/<name>.npz` (with the
points' `xyz` and `pixel`) plus a 16-bit instance mask `DIR/<name>_instances.png` (`training.inference.frames`).
`--model geometric` is the non-learned baseline (`training.baselines.geometric`). `--save FILE.rrd` also records every scene's cloud for rerun: its
colours, the predicted classes and the predicted instances (`world/<name>/prediction/{rgb,class,instance}`).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from loaders.names import NameAllocator, check_inside, show
from toolkit.config import config_to_dict
from toolkit.errors import ConfigError, FormatError
from toolkit.io import ensure_writable_dir, write_json_atomic
from training.scene_files import find_scene_paths, scene_name


def scene_inputs(inputs: list[str]) -> list[tuple[str, Path]]:
    """(name, path) of every scene the inputs name, in order (`training.scene_files`); FormatError on
    missing or duplicate names."""
    found = [q for text in inputs for q in find_scene_paths(text)]
    named = [(scene_name(q), q) for q in found]
    seen: dict[str, Path] = {}
    for name, q in named:
        if name in seen and seen[name] != q:
            raise FormatError(
                f"two input scenes share the name {name!r} ({seen[name]} and {q}); outputs would collide"
            )
        seen[name] = q
    return list(dict.fromkeys(named))


def output_names(scenes: list[tuple[str, Path]]) -> tuple[list[tuple[str, Path]], dict[str, str]]:
    """The scenes with names safe as output file names (`loaders.names`: no '.', '..', separators, control
    characters or invalid UTF-8; unique), and {source path: new name} of those that had to be renamed."""
    names = NameAllocator()
    kept = [names.reserve("out", name, ".npz") for name, _ in scenes]
    out, renamed = [], {}
    for (name, path), ok in zip(scenes, kept, strict=True):
        if not ok:
            name = names.allocate("out", name, ".npz")
            renamed[str(path)] = name
        out.append((name, path))
    return out, renamed


def _segment_one(seg, name: str, path: Path, out: Path, rec, detail) -> dict:
    """Predict one scene, write `out/<name>.npz` (and log it to `rec` when given); its run record."""
    from loaders.torch.dataset import load_sample
    from toolkit.taxonomy import class_name
    from training.evaluation.predictions import write_prediction

    t0 = time.perf_counter()
    sample = load_sample(path)
    pred = seg.predict(sample["coord"], sample["color"])
    write_prediction(check_inside(out, out / f"{name}.npz"), pred.semantic, pred.instance, pred.scores, pred.classes)
    if rec is not None:
        from toolkit.vis.rerun_log import log_labelled_cloud

        names = {k + 1: class_name(int(c)) for k, c in enumerate(pred.classes)}
        rgb = np.clip(np.rint(sample["color"]), 0, 255).astype(np.uint8)  # load_sample: float 0-255
        log_labelled_cloud(rec, f"world/{name}/prediction", sample["coord"], color=rgb, semantic=pred.semantic,
                           instance=pred.instance, instance_names=names)
    detail(f"{name}: {len(pred.semantic)} points ({pred.num_voxels} voxels), {len(pred.scores)} instances, "
           f"{time.perf_counter() - t0:.2f} s")
    return {"name": name, "source": str(path), "points": len(pred.semantic), "voxels": pred.num_voxels,
            "instances": len(pred.scores)}


def _segment_frame(seg, name: str, item, out: Path, level, rec, detail) -> dict:
    """Predict one RGB-D frame, write `out/<name>.npz` and `out/<name>_instances.png`; its run record."""
    from training.inference.frames import load_frame_points, predict_points, write_frame_outputs

    t0 = time.perf_counter()
    _, points = load_frame_points(item, level)
    pred = predict_points(seg, points)
    check_inside(out, out / f"{name}_instances.png")
    npz, png = write_frame_outputs(out, name, points, pred)
    if rec is not None:
        from toolkit.vis.rerun_log import log_labelled_cloud

        log_labelled_cloud(rec, f"world/{name}/prediction", points.xyz, color=points.color, semantic=pred.semantic,
                           instance=pred.instance, instance_names={k + 1: "object" for k in range(len(pred.scores))})
    detail(f"{name}: frame of {len(points.xyz)} points, {len(pred.scores)} instances, {time.perf_counter() - t0:.2f} s")
    lev = points.level
    return {"name": name, "source": str(item.color), "frame": True, "depth": str(item.depth),
            "intrinsics": str(item.intrinsics), "points": len(points.xyz), "voxels": pred.num_voxels,
            "instances": len(pred.scores), "mask": png.name,
            "T_world_from_camera": np.asarray(points.T_world_from_camera).tolist(),
            "level_planes": None if lev is None else len(lev.planes)}


def frame_inputs(args: argparse.Namespace) -> tuple[list[str], list]:
    """(the scene inputs, the FrameInputs) of the command line: folders with color/ and depth/ are frame
    folders; --color/--depth/--intrinsics name one more frame."""
    from loaders.rgbd.frame import is_frame_folder
    from training.inference.frames import FrameInput, folder_frames

    trio = (args.color, args.depth, args.intrinsics)
    frames, scenes = [], []
    for text in args.inputs:
        if is_frame_folder(text):
            frames += folder_frames(text, args.depth_scale, args.intrinsics)
        else:
            scenes.append(text)
    if any(t is not None for t in trio[:2]):
        if not all(t is not None for t in trio):
            raise ConfigError("--color, --depth and --intrinsics go together (one RGB-D frame)")
        frames.append(FrameInput(Path(args.color).stem, Path(args.color), Path(args.depth), args.intrinsics,
                                 args.depth_scale))
    elif args.intrinsics is not None and not frames:
        raise ConfigError("--intrinsics is for RGB-D frames: give --color and --depth, or a frame folder")
    if args.depth_scale is not None and not args.depth_scale > 0:
        raise ConfigError(f"--depth-scale must be > 0 (depth units per metre), got {args.depth_scale}")
    if not scenes and not frames:
        raise ConfigError("nothing to segment: give INPUT scenes or folders, or --color/--depth/--intrinsics")
    return scenes, frames


def _segmenter(args: argparse.Namespace):
    """(the segmenter of --model, its learned instance settings or None for the geometric baseline, the
    --combine mode in effect: geometric or none)."""
    from training.inference.consensus import ConsensusSegmenter, with_combine
    from training.inference.segment import Segmenter
    from training.models_zoo import resolve_model

    if str(args.model) == GEOMETRIC:
        from training.baselines.geometric import GeometricSegmenter

        return GeometricSegmenter(), None, "none"
    seg = Segmenter.from_checkpoint(resolve_model(args.model), device=args.device, scorenet=args.scorenet)
    # the defaults scaled to the model's voxel size and the checkpoint's own, then what the command line sets
    cfg = seg.instances
    cfg = dataclasses.replace(cfg, nms_iou=args.nms_iou, clustering=dataclasses.replace(
        cfg.clustering, method=args.method or cfg.clustering.method, class_agnostic=args.class_agnostic))
    if args.min_points is not None:
        cfg = dataclasses.replace(cfg, min_points=args.min_points,
                                  clustering=dataclasses.replace(cfg.clustering, min_points=args.min_points))
    seg = with_combine(dataclasses.replace(seg, instances=cfg), args.combine)
    return seg, cfg, GEOMETRIC if isinstance(seg, ConsensusSegmenter) else "none"


#: `--model geometric`: the support-plane + Euclidean-clustering baseline, no checkpoint.
GEOMETRIC = "geometric"


def run_segment(args: argparse.Namespace) -> int:
    from loaders.rgbd.level import LevelSettings
    from toolkit.progress import progress, progress_mode, resolve_mode, say

    if not 0.0 <= args.nms_iou <= 1.0:
        raise ConfigError(f"--nms-iou must be in [0, 1], got {args.nms_iou}")
    if args.min_points is not None and args.min_points < 1:
        raise ConfigError(f"--min-points must be >= 1, got {args.min_points}")
    scene_args, frames = frame_inputs(args)
    items = [("scene", name, path) for name, path in (scene_inputs(scene_args) if scene_args else [])]
    items += [("frame", f.name, f) for f in frames]
    named, renamed = output_names([(name, Path(f.color) if kind == "frame" else f) for kind, name, f in items])
    items = [(kind, name, f) for (kind, _, f), (name, _) in zip(items, named, strict=True)]
    seg, cfg, combine = _segmenter(args)  # a refused model leaves no output folder behind
    out = ensure_writable_dir(args.out)
    for source, name in renamed.items():
        print(f"segment: {show(source)}: its name cannot be a file name; written as {name}.npz", file=sys.stderr)
    level = None if args.no_level else LevelSettings(plane_height=args.plane_height)
    with contextlib.ExitStack() as stack:
        rec = None
        if args.save:
            from toolkit.vis.rerun_log import log_world, open_recording

            rec = stack.enter_context(open_recording(args.save))
            log_world(rec)  # z up and the class annotation context
        mode = progress_mode(args)
        # one line per scene unless quiet; on a terminal the bar shows the scene instead
        bar_mode = resolve_mode(mode) == "bar"
        records = []
        detail = (lambda text: None) if bar_mode or args.quiet else (lambda text: print(text, file=sys.stderr))
        with progress(total=len(items), desc="segment", unit="scene", mode=mode, min_total=2) as bar:
            for kind, name, item in items:
                bar.set_postfix_str(name)
                if kind == "frame":
                    records.append(_segment_frame(seg, name, item, out, level, rec, detail))
                else:
                    records.append(_segment_one(seg, name, item, out, rec, detail))
                bar.update(1)
    write_json_atomic(
        out / "segment.json",
        {
            "format": "tabletop.segment_run",
            "version": 1,
            "model": str(args.model),
            "scorenet": None if args.scorenet is None else str(args.scorenet),
            "label_map": "objects" if cfg is None else seg.label_map.name,
            "voxel_size": seg.settings.voxel if cfg is None else seg.voxel_size,
            "method": GEOMETRIC if cfg is None else cfg.clustering.method,
            "combine": combine,
            "nms_iou": args.nms_iou,
            "min_points": seg.settings.min_points if cfg is None else cfg.min_points,
            "clustering": config_to_dict(seg.settings if cfg is None else cfg.clustering),
            "level": None if level is None else config_to_dict(level),
            "scenes": records,
            "renamed": renamed,
            "recording": None if args.save is None else str(args.save),
        },
    )
    say(args, f"segmented {len(records)} scene(s) into {out}")
    return 0


def register_segment(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "segment",
        help="predict semantics and instances of scenes with a trained model (files for `tabletop evaluate`)",
        description=(
            "Run a trained checkpoint on scenes at full resolution (voxelised as in training, mapped back to "
            "every "
            "point) and cluster the predicted object points into instances (ScoreNet + NMS)."
        ),
    )
    p.add_argument(
        "inputs", nargs="*", metavar="INPUT", help=".npz scenes, Pointcept scene folders or folders of them, or RGB-D "
        "frame folders (color/, depth/ paired by file name, and an intrinsics JSON)"
    )
    p.add_argument("--model", required=True, help="training checkpoint (checkpoints/best.pt or last.pt), the name of a "
                   "shipped model (`default`, `objects`: see training/models_zoo/*.md), or `geometric` (support-plane "
                   "removal + Euclidean clustering, no learning)")
    p.add_argument("--color", default=None, metavar="F", help="one RGB-D frame: its 8-bit colour image")
    p.add_argument("--depth", default=None, metavar="F", help="its 16-bit depth PNG (0 = no measurement)")
    p.add_argument("--intrinsics", default=None, metavar="F", help="its intrinsics JSON ({fx, fy, cx, cy[, width, "
                   "height][, depth_scale]} or Open3D's); for frame folders, overrides their JSON")
    p.add_argument("--depth-scale", type=float, default=None, metavar="S", help="depth units per metre (default: "
                   "the intrinsics JSON's depth_scale, else 1000)")
    p.add_argument("--plane-height", type=float, default=0.0, metavar="M", help="frames: the height the lowest "
                   "support surface (the floor when seen, else the table top) is levelled to (default 0)")
    p.add_argument("--no-level", action="store_true", help="frames: keep the camera frame (no levelling)")
    p.add_argument("--out", required=True, help="output folder for <scene>.npz predictions")
    p.add_argument(
        "--scorenet", default=None, help="ScoreNet file (save_scorenet); default: mean class confidence"
    )
    p.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:N (default auto)")
    p.add_argument(
        "--method", default=None, choices=("boundary", "dual"),
        help="clustering (default: the model's, boundary unless its checkpoint says otherwise)"
    )
    p.add_argument("--combine", default="model", choices=("model", "geometric", "none"),
                   help="combine the model's instances with the geometric baseline's (training/inference/consensus.py): "
                   "`model` does what the checkpoint records (the shipped `objects` model: geometric), `none` keeps the "
                   "model's own")
    p.add_argument("--nms-iou", type=float, default=0.3, help="NMS mask-IoU threshold (default 0.3)")
    p.add_argument("--class-agnostic", action="store_true",
                   help="cluster object points whatever their predicted class (instances take the majority class)")
    p.add_argument("--min-points", type=int, default=None,
                   help="smallest instance, in voxels (default 50 at 4 mm voxels, fewer for coarser models)")
    p.add_argument("--save", default=None, metavar="FILE.rrd",
                   help="also write a rerun recording of the clouds with predicted classes and instances")
    from toolkit.progress import add_progress_flags

    add_progress_flags(p)  # a bar over the scenes; --no-progress keeps the per-scene lines, --quiet drops all
    p.set_defaults(func=run_segment)
