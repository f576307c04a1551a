"""`tabletop view PATH [--scene ID] [--save FILE.rrd] [--spawn] [--no-views] [--max-views N]`: a rerun
recording of one generated scene.

PATH is one of
    * a dataset root (what `tabletop generate --out DIR` made) with `--scene id3` (or `--scene 3`), or
      `DIR/id3` as every command takes it (`scene_gen.dataset.scene_ref`);
    * a sidecar folder `DIR/sidecar/TO-<variant>/id<N>` (or its scene.json / scene.npz);
    * a TO-Scene .npz (`DIR/TO-<variant>/<split>/id<N>.npz` or any other): its cloud and boxes only,
      no meshes and no cameras.

Entities (all static, no timeline; world frame, metres, z up):

    world                          rr.ViewCoordinates.RIGHT_HAND_Z_UP and the annotation context of every raw
                                   class id (names and colours of the 52 tabletop + NYU40 classes)
    world/meshes/<element>         rr.Mesh3D of every element of the Scene (background first, then objects),
                                   world-frame vertices with their colours; <element> is the element's node
                                   name in gt_meshes.glb plus its class: `e<index>_inst<instance>_cls<id>_<name>`
    world/cameras                  annotation context of the instance ids (names the instance images)
    world/cameras/<view>           every camera of scene.json (`view000`, ...): rr.Transform3D =
                                   T_world_from_camera (the true pose, not the tracked one) and rr.Pinhole (K,
                                   resolution, camera_xyz RDF, i.e. OpenCV axes)
    world/cameras/<view>/rgb       rr.Image, the colour the sensor reported          } re-rendered with
    world/cameras/<view>/depth     rr.DepthImage, noisy depth in metres (0 = none)   } scan_scene from the
    world/cameras/<view>/instance  rr.SegmentationImage of instance ids (65535 =      } recorded sensor config
                                   nothing hit)                                      } and the scene's seed
    world/cloud/rgb                rr.Points3D, the TO-Scene cloud with its colours
    world/cloud/class              the same points, class ids = raw semantic ids
    world/cloud/instance           the same points, class ids = instance ids (own annotation context)
    world/bboxes                   rr.Boxes3D of the TO-Scene bbox rows (axis-aligned), labelled by class
    info                           rr.TextDocument (markdown): source, scene id, seed, objects, sensor

The images are re-rendered deterministically: the sensor config is `scene.json["config"]["sensor"]`
and the seed `scene.json["seed"]`, so view i has the bytes the generator fused. The first
`--max-views N` views get images (default: all); `--no-views` renders none (the camera frusta are
still logged). The re-rendered camera poses must equal those recorded in scene.json (else the
generator has changed since the dataset was made, and the command stops: pass --no-views).

`--save FILE.rrd` writes the recording atomically (a temporary file beside it, renamed once complete
and readable); `--spawn` opens the rerun viewer; `--png FILE.png` writes a contact sheet of the scene
instead, no display or GL needed (`scene_gen.dataset.view_png`). Any of the three may be combined; one is
required.
Bad input (a missing scene, a file that is not TO-Scene, an unwritable --save path) is a one-line
error with exit status 2, and nothing is written.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scene_gen.dataset.scene_ref import is_dataset_root, listing, normalise_scene_id, scene_ids_under
from toolkit.errors import ConfigError, ContractError, FormatError
from toolkit.io import check_output_file
from toolkit.progress import quietable

if TYPE_CHECKING:  # pragma: no cover
    from loaders.toscene import TosceneScene
    from scene_gen.sensor.config import SensorConfig
    from toolkit.contracts import CameraIntrinsics, Scene

SIDECAR_FORMAT = "tabletop.scene_sidecar"
#: Largest allowed difference between a re-rendered camera pose and the recorded one (matrix entries).
POSE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ViewSource:
    """Where the data of one `tabletop view` comes from.

    name: scene id (sidecar) or file stem (cloud only). sidecar: the sidecar folder holding scene.json and
    scene.npz, or None for a cloud-only view. cloud: the TO-Scene .npz, or None. notes: remarks for the user.
    """

    name: str
    sidecar: Path | None
    cloud: Path | None
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class ViewInputs:
    """The loaded data: scene.json (`record`), the Scene contract and the TO-Scene cloud (each may be None)."""

    source: ViewSource
    record: dict[str, Any] | None = None
    scene: Scene | None = None
    cloud: TosceneScene | None = None


@dataclass
class ViewSummary:
    """What a recording holds (entity paths logged, and counts)."""

    entities: list[str] = field(default_factory=list)
    meshes: int = 0
    cameras: int = 0
    rendered: int = 0
    points: int = 0
    boxes: int = 0
    seconds: float = 0.0


# ----------------------------------------------------------------------------------------- input


def _is_sidecar(folder: Path) -> bool:
    return (folder / "scene.json").is_file()


def _sidecar_source(folder: Path, notes: tuple[str, ...] = ()) -> ViewSource:
    return ViewSource(name=folder.name, sidecar=folder, cloud=None, notes=notes)


def locate_source(path: str | os.PathLike[str], scene: str | None = None) -> ViewSource:
    """Resolve PATH (+ --scene) to a ViewSource; FormatError / ConfigError naming what is missing."""
    path = Path(path)
    if not path.exists() and scene is None and is_dataset_root(path.parent):  # DIR/idN, as every command takes
        return locate_source(path.parent, path.name)
    if not path.exists():
        raise FormatError(f"{path}: no such file or folder")
    if path.is_file():
        if scene is not None:
            raise ConfigError(f"--scene is for a dataset folder; {path} is a file")
        if path.name in ("scene.json", "scene.npz") and _is_sidecar(path.parent):
            return _sidecar_source(path.parent)
        if path.suffix.lower() != ".npz":
            raise FormatError(f"{path}: expected a dataset folder, a sidecar folder or a TO-Scene .npz file")
        notes: tuple[str, ...] = ()
        side = path.parent.parent.parent / "sidecar" / path.parent.parent.name / path.stem
        if _is_sidecar(side):
            notes = (f"{side} holds this scene's meshes and cameras: pass that folder to see them",)
        return ViewSource(name=path.stem, sidecar=None, cloud=path, notes=notes)
    if _is_sidecar(path):
        if scene is not None and normalise_scene_id(scene) != path.name:
            raise ConfigError(f"--scene {scene} does not match the sidecar folder {path}")
        return _sidecar_source(path)
    if scene is None:
        ids = scene_ids_under(path)
        if not ids:
            raise FormatError(
                f"{path}: not a dataset (no sidecar/TO-*/<scene>/scene.json and no TO-*/<split>/*.npz) and not "
                "a sidecar folder (no scene.json)"
            )
        raise ConfigError(f"{path} is a dataset folder: pass --scene ID (scenes: {listing(ids)})")
    scene_id = normalise_scene_id(scene)
    sidecars = sorted(p.parent for p in path.glob(f"sidecar/TO-*/{scene_id}/scene.json"))
    if len(sidecars) > 1:
        raise ConfigError(f"{path}: scene {scene_id} exists in several variants ({', '.join(map(str, sidecars))}); "
                          "pass the sidecar folder you mean")
    if sidecars:
        return _sidecar_source(sidecars[0])
    clouds = sorted(path.glob(f"TO-*/*/{scene_id}.npz"))
    if len(clouds) == 1:
        return ViewSource(name=scene_id, sidecar=None, cloud=clouds[0],
                          notes=(f"{path} has no sidecar for {scene_id}: showing its cloud only",))
    if len(clouds) > 1:
        raise ConfigError(f"{path}: several files hold scene {scene_id} ({', '.join(map(str, clouds))}); pass one")
    raise FormatError(f"{path}: no scene {scene_id} (no sidecar/TO-*/{scene_id}/scene.json, no TO-*/*/{scene_id}.npz); "
                      f"scenes here: {listing(scene_ids_under(path))}")


def _read_record(folder: Path) -> dict[str, Any]:
    path = folder / "scene.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise FormatError(f"{path}: unreadable scene sidecar ({exc})") from None
    if not isinstance(record, dict) or record.get("format") != SIDECAR_FORMAT:
        got = record.get("format") if isinstance(record, dict) else type(record).__name__
        raise FormatError(f"{path}: format is {got!r}, expected {SIDECAR_FORMAT!r}")
    for key in ("seed", "cameras", "config"):
        if key not in record:
            raise FormatError(f"{path}: missing key {key!r}")
    if not isinstance(record["seed"], int) or isinstance(record["seed"], bool):
        raise FormatError(f"{path}: 'seed' must be an integer, got {record['seed']!r}")
    if not isinstance(record["cameras"], list):
        raise FormatError(f"{path}: 'cameras' must be a list")
    return record


def _cloud_of_sidecar(folder: Path, record: dict[str, Any]) -> Path:
    files = record.get("files")
    rel = files.get("cloud") if isinstance(files, dict) else None
    if not isinstance(rel, str):
        raise FormatError(f"{folder / 'scene.json'}: missing key 'files.cloud'")
    # DIR/sidecar/TO-<variant>/id<N> -> DIR
    cloud = folder.parent.parent.parent / rel
    if not cloud.is_file():
        raise FormatError(f"{folder / 'scene.json'}: its cloud file {cloud} is missing (files.cloud = {rel!r})")
    return cloud


def load_inputs(source: ViewSource) -> ViewInputs:
    """Read what the source names: scene.json, the Scene (scene.npz) and the TO-Scene cloud."""
    from loaders.toscene import read_scene
    from toolkit.contracts import Scene, load

    if source.sidecar is None:
        assert source.cloud is not None
        return ViewInputs(source=source, cloud=read_scene(source.cloud))
    record = _read_record(source.sidecar)
    npz = source.sidecar / "scene.npz"
    if not npz.is_file():
        raise FormatError(f"{source.sidecar}: no scene.npz (the Scene with its meshes)")
    scene = load(Scene, npz)
    if record["seed"] != scene.seed:
        raise FormatError(f"{source.sidecar}: scene.json seed {record['seed']} differs from scene.npz seed {scene.seed}")
    cloud = read_scene(_cloud_of_sidecar(source.sidecar, record))
    return ViewInputs(source=source, record=record, scene=scene, cloud=cloud)


def sensor_config_of(record: Mapping[str, Any], where: Path | str = "scene.json") -> SensorConfig:
    """The SensorConfig a scene was scanned with (`record["config"]["sensor"]`, noise preset expanded)."""
    from scene_gen.sensor.config import SensorConfig, expand_sensor_presets
    from toolkit.config import config_from_dict

    config = record.get("config")
    sensor = config.get("sensor") if isinstance(config, Mapping) else None
    if not isinstance(sensor, Mapping):
        raise FormatError(f"{where}: missing key 'config.sensor'")
    data = expand_sensor_presets({"sensor": dict(sensor)})
    try:
        return config_from_dict(SensorConfig, data["sensor"], prefix="sensor.")
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


# ----------------------------------------------------------------------------------------- logging


def element_entity(index: int, element: Any) -> str:
    """The entity name of `scene.elements[index]`: its gt_meshes.glb node name plus its class name."""
    from scene_gen.export._common import node_name, safe_class_name

    return f"{node_name(index, element)}_{safe_class_name(element.class_id)}"


def _matrix(value: Any, where: str) -> np.ndarray:
    try:
        T = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise FormatError(f"{where}: expected a finite 4x4 matrix") from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise FormatError(f"{where}: expected a finite 4x4 matrix")
    return T


def _entity_part(name: Any) -> str:
    """`name` as one entity path part (anything outside [A-Za-z0-9_.-] becomes '_')."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", str(name)) or "_"


def _recorded_cameras(record: Mapping[str, Any], where: Path) -> list[tuple[str, np.ndarray]]:
    out = []
    for i, cam in enumerate(record["cameras"]):
        if not isinstance(cam, Mapping) or "name" not in cam or "T_world_from_camera" not in cam:
            raise FormatError(f"{where}: cameras[{i}] needs 'name' and 'T_world_from_camera'")
        out.append((_entity_part(cam["name"]), _matrix(cam["T_world_from_camera"], f"{where}: cameras[{i}].T_world_from_camera")))
    return out


def _recorded_intrinsics(record: Mapping[str, Any], where: Path) -> CameraIntrinsics | None:
    from toolkit.contracts import CameraIntrinsics

    k = record.get("intrinsics")
    if k is None:
        return None
    try:
        return CameraIntrinsics(**{name: k[name] for name in ("width", "height", "fx", "fy", "cx", "cy")})
    except (KeyError, TypeError, ValueError, ContractError) as exc:
        raise FormatError(f"{where}: invalid 'intrinsics' ({exc})") from None


def _instance_names(inputs: ViewInputs) -> dict[int, str]:
    from toolkit.taxonomy import class_name

    if inputs.scene is not None:
        return {o.instance_id: class_name(o.class_id) for o in inputs.scene.objects}
    cloud = inputs.cloud
    if cloud is None or cloud.instance is None or cloud.semantic is None:
        return {}
    ids, first = np.unique(cloud.instance, return_index=True)
    names = {}
    for i, j in zip(ids.tolist(), first.tolist(), strict=True):
        if i > 0:
            try:
                names[i] = class_name(int(cloud.semantic[j]))
            except KeyError:
                pass
    return names


def _info_markdown(inputs: ViewInputs, summary: ViewSummary, max_views: int | None) -> str:
    src = inputs.source
    lines = [f"# {src.name}", ""]
    if src.sidecar is not None:
        lines.append(f"- sidecar: `{src.sidecar}`")
    if src.cloud is not None or inputs.cloud is not None:
        lines.append(f"- cloud: `{inputs.cloud.path if inputs.cloud is not None else src.cloud}`")
    rec = inputs.record
    if rec is not None:
        lines += [f"- seed: {rec.get('seed')} (run seed {rec.get('run_seed')}, preset {rec.get('preset')})",
                  f"- split: {rec.get('split')}"]
        sensor = rec.get("sensor")
        if isinstance(sensor, Mapping):
            lines.append(f"- sensor: {sensor.get('camera')}, renderer {sensor.get('renderer')}")
        shown = "none" if max_views == 0 else ("all" if max_views is None else f"the first {max_views}")
        lines.append(f"- cameras: {summary.cameras} (images re-rendered: {shown} -> {summary.rendered})")
    if inputs.scene is not None:
        from toolkit.taxonomy import class_name

        lines += ["", "| instance | class | asset |", "|---|---|---|"]
        lines += [f"| {o.instance_id} | {class_name(o.class_id)} | {o.asset.name} |" for o in inputs.scene.objects]
    if inputs.cloud is not None:
        lines += ["", f"{summary.points} points, {summary.boxes} boxes"]
    return "\n".join(lines) + "\n"


def _log_views(rec: Any, inputs: ViewInputs, max_views: int | None, summary: ViewSummary) -> None:
    from scene_gen.sensor.scan import intrinsics_of, scan_scene
    from toolkit.vis import rerun_log as rl

    assert inputs.record is not None and inputs.scene is not None and inputs.source.sidecar is not None
    where = inputs.source.sidecar / "scene.json"
    recorded = _recorded_cameras(inputs.record, where)
    if not recorded:
        return
    count = len(recorded) if max_views is None else min(max_views, len(recorded))
    k = _recorded_intrinsics(inputs.record, where)
    cfg = None
    if count > 0 or k is None:  # the sensor config is needed to render, or for intrinsics not recorded
        try:
            cfg = sensor_config_of(inputs.record, where)
        except (ConfigError, FormatError) as exc:
            hint = "" if count == 0 else "; the dataset may come from another version: pass --no-views"
            raise type(exc)(f"{exc}{hint}") from None
        k = k or intrinsics_of(cfg)
    rl.log_annotations(rec, "world/cameras", rl.instance_descriptions([], _instance_names(inputs)))
    for name, T in recorded:
        path = f"world/cameras/{name}"
        rl.log_camera(rec, path, k.K, k.width, k.height, T)
        summary.entities.append(path)
        summary.cameras += 1
    if count == 0:
        return
    assert cfg is not None
    seed = inputs.record["seed"]
    for view in itertools.islice(scan_scene(inputs.scene, cfg, seed), count):
        name, T = recorded[view.index]
        cam = view.clean.camera
        if _entity_part(cam.name) != name or not np.allclose(cam.T_world_from_camera, T, rtol=0.0, atol=POSE_TOLERANCE):
            raise FormatError(
                f"{where}: camera {name} re-rendered at another pose than recorded (the scan code or the config "
                "has changed since this dataset was made); pass --no-views to see the scene without images"
            )
        ki = cam.intrinsics
        if (ki.width, ki.height) != (k.width, k.height) or not np.allclose(ki.K, k.K):
            raise FormatError(f"{where}: camera {name} re-rendered with other intrinsics than recorded; "
                              "pass --no-views to see the scene without images")
        path = f"world/cameras/{name}"
        summary.entities += rl.log_camera_images(rec, path, rgb=view.measured.color, depth=view.measured.depth,
                                                 instance=view.clean.instance)
        summary.rendered += 1


def log_view(rec: Any, inputs: ViewInputs, max_views: int | None = None) -> ViewSummary:
    """Log everything of `inputs` into the recording stream `rec` (entities in the module docstring).

    max_views: how many views get re-rendered images (None: all, 0: none)."""
    from toolkit.vis import rerun_log as rl

    t0 = time.perf_counter()
    summary = ViewSummary()
    rl.log_world(rec, "world")
    summary.entities.append("world")
    if inputs.scene is not None:
        for i, element in enumerate(inputs.scene.elements):
            path = f"world/meshes/{element_entity(i, element)}"
            rl.log_mesh(rec, path, element.world_vertices(), element.asset.faces, element.asset.vertex_colors)
            summary.entities.append(path)
            summary.meshes += 1
    if inputs.record is not None and inputs.scene is not None:
        _log_views(rec, inputs, max_views, summary)
    cloud = inputs.cloud
    if cloud is not None:
        summary.entities += rl.log_labelled_cloud(rec, "world/cloud", cloud.xyz, color=cloud.color,
                                                  semantic=cloud.semantic, instance=cloud.instance,
                                                  instance_names=_instance_names(inputs))
        summary.points = cloud.num_points
        if cloud.bbox is not None:
            rl.log_boxes(rec, "world/bboxes", cloud.bbox)
            summary.entities.append("world/bboxes")
            summary.boxes = len(cloud.bbox)
    summary.seconds = time.perf_counter() - t0
    rl.log_text(rec, "info", _info_markdown(inputs, summary, max_views))
    summary.entities.append("info")
    return summary


# ----------------------------------------------------------------------------------------- CLI


def check_save_path(path: Path) -> None:
    """Refuse a --save path that cannot be written, before any work (nothing is created here)."""
    check_output_file(path, ".rrd", "--save")


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def run_view(args: argparse.Namespace) -> int:
    from toolkit.vis.rerun_log import open_recording

    save = Path(args.save) if args.save else None
    png = Path(args.png) if getattr(args, "png", None) else None
    if save is None and not args.spawn and png is None:
        raise ConfigError("nothing to show the recording in: pass --save FILE.rrd to write it (servers have no "
                          "viewer), --spawn to open the rerun viewer, or --png FILE.png for a contact sheet")
    if save is not None:
        check_save_path(save)
    if png is not None:
        from scene_gen.dataset.view_png import check_png_path

        check_png_path(png)
    if args.no_views and args.max_views is not None:
        raise ConfigError("--no-views and --max-views exclude each other")
    max_views = 0 if args.no_views else args.max_views
    source = locate_source(args.path, args.scene)
    for note in source.notes:
        print(f"note: {note}", file=sys.stderr)
    inputs = load_inputs(source)
    if png is not None:  # scene_gen.dataset.view_png: RGB/depth/instances of a few views and the cloud, as a PNG
        from scene_gen.dataset.view_png import write_scene_png

        size, shown, seconds = write_scene_png(inputs, png, max_views)
        print(f"wrote {png}: scene {source.name}, {shown} views and the cloud, {size / 1024:.0f} KB in {seconds:.1f} s")
        if save is None and not args.spawn:
            return 0
    with open_recording(save, spawn=args.spawn, recording_id=f"tabletop-view-{source.name}") as rec:
        summary = log_view(rec, inputs, max_views)
    parts = [f"{summary.meshes} meshes", f"{summary.cameras} cameras ({summary.rendered} with images)",
             f"{summary.points} points", f"{summary.boxes} boxes"]
    where = f"wrote {save}" if save is not None else "sent to the viewer"
    print(f"{where}: scene {source.name}, " + ", ".join(parts) + f" in {summary.seconds:.1f} s")
    return 0


def register_view(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="rerun recording of one generated scene: meshes, cameras with re-rendered images, labelled cloud, boxes",
        description="Build a rerun recording of one scene: every mesh of the Scene, every camera (pose and "
        "intrinsics) with RGB, noisy depth and instance images re-rendered from the recorded sensor config and "
        "seed, the TO-Scene cloud coloured by RGB, class and instance, and its boxes. PATH is a dataset folder "
        "(with --scene), a sidecar folder (DIR/sidecar/TO-vanilla/id3) or a TO-Scene .npz (cloud and boxes only). "
        "Entity paths: world/meshes/<element>, world/cameras/<view>[/rgb|/depth|/instance], world/cloud/rgb, "
        "world/cloud/class, world/cloud/instance, world/bboxes, info.",
    )
    p.add_argument("path", metavar="PATH", help="dataset folder, sidecar folder, or TO-Scene .npz")
    p.add_argument("--scene", default=None, metavar="ID", help="scene of a dataset folder: id3 (or 3)")
    p.add_argument("--save", default=None, metavar="FILE.rrd", help="write the recording to this file (atomically)")
    p.add_argument("--spawn", action="store_true", help="open the rerun viewer (needs a display)")
    p.add_argument("--png", default=None, metavar="FILE.png",
                   help="write a contact sheet instead (or as well): RGB, depth and instances of a few views "
                        "(--max-views, default 3) and the cloud by RGB, class and instance, rendered offscreen")
    p.add_argument("--no-views", action="store_true", help="no re-rendered images (camera poses are still shown)")
    p.add_argument("--max-views", type=_non_negative_int, default=None, metavar="N",
                   help="re-render images for the first N views only (default: all)")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    p.set_defaults(func=quietable(run_view))
