"""Single measured RGB-D views as labelled point clouds, exactly as `tabletop segment`'s frame path sees them.

A generated scene's sidecar (`sidecar/TO-<variant>/idN/scene.npz` + `scene.json`: the Scene, its seed and
sensor config) is rescanned with the generator's own scan (`scene_gen.sensor.scan.scan_scene`, same seed,
so the views are the ones the dataset fused; the sensor's noise model on) without composing or settling
again (`sidecar_views`). Each MEASURED view (colour + noisy depth) becomes one cloud (`frame_cloud`):

    points  = loaders.rgbd.frame.frame_points(RGBDFrame(colour, depth, intrinsics))
              (back-projected, OpenCV camera axes, then levelled: z up, the lowest support surface at z = 0,
              the camera above x = y = 0: what `tabletop segment --color/--depth/--intrinsics` does)
    labels  = the renderer's clean instance / semantic images at the same pixels (`points.pixel`):
              instance 0 background, 1..K the scene's instance ids, -1 nothing hit (ignore);
              semantic raw TO-Scene / NYU40 ids, -1 nothing hit
    normals = the renderer's world-frame normals rotated into the levelled frame

The result is a `LabelledCloud` (float32 metres, levelled frame; the contract's dtypes), written with
`loaders.toscene.write_scene_file` as a TO-Scene `.npz` that `tabletop train` / `segment` / `evaluate`
read unchanged (`write_frame_cloud`). A view whose levelling finds no support plane is a `LevelError`
(callers skip and count it). Everything is deterministic: the scan's noise comes from the scene's seed and
the levelling's RANSAC from its fixed seed, so the same sidecar gives the same bytes.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toolkit.contracts import LabelledCloud, RenderedView
from toolkit.errors import FormatError


@dataclass(frozen=True, eq=False)
class SidecarView:
    """One measured view of a sidecar scene.

    Attributes:
        name: `<sidecar folder>_v<view index>` (e.g. `id3_v0`).
        index: the view's index in the scan.
        scene: the Scene (`toolkit.contracts.Scene`) of the sidecar.
        record: the sidecar's scene.json (dict).
        view: the measured RenderedView (noisy colour + depth; clean instance / semantic / normal images).
    """

    name: str
    index: int
    scene: object
    record: dict
    view: RenderedView


def sidecar_classes(sidecar: str | os.PathLike[str]) -> set[str]:
    """The class names of a sidecar scene's objects (its scene.json `objects[*].class_name`)."""
    path = Path(sidecar) / "scene.json"
    try:
        record = json.loads(path.read_text())
        return {str(o["class_name"]) for o in record["objects"]}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise FormatError(f"{path}: cannot read objects[*].class_name ({exc})") from None


def sidecar_views(sidecar: str | os.PathLike[str], views: Iterable[int] | None = None) -> Iterator[SidecarView]:
    """The chosen measured views (None: all) of one sidecar scene folder, in scan order.

    Rescans with the scene's own seed and sensor config (`scene.json`'s `seed`, `config.sensor`);
    FormatError naming the folder when scene.npz / scene.json are missing."""
    from scene_gen.dataset.view_cli import sensor_config_of
    from scene_gen.sensor.scan import scan_scene
    from toolkit.contracts import Scene, load

    folder = Path(sidecar)
    for f in ("scene.npz", "scene.json"):
        if not (folder / f).is_file():
            raise FormatError(f"{folder}: no {f} (a sidecar scene folder holds scene.npz and scene.json)")
    record = json.loads((folder / "scene.json").read_text())
    scene = load(Scene, folder / "scene.npz")
    cfg = sensor_config_of(record, folder / "scene.json")
    wanted = None if views is None else set(int(v) for v in views)
    stream = scan_scene(scene, cfg, int(record["seed"]))
    if wanted is not None:
        stream = itertools.islice(stream, max(wanted) + 1 if wanted else 0)
    for scanned in stream:
        if wanted is None or scanned.index in wanted:
            yield SidecarView(f"{folder.name}_v{scanned.index}", scanned.index, scene, record, scanned.measured)


def frame_cloud(view: RenderedView, level: bool = True, settings=None) -> LabelledCloud:
    """The frame path's cloud of one measured view, with the renderer's labels (module docstring).

    Args:
        view: a measured RenderedView (colour (H, W, 3) uint8, depth (H, W) float32 m, 0 = none).
        level: level to the support plane as `tabletop segment` does (False: the camera frame).
        settings: `loaders.rgbd.level.LevelSettings` (None: the defaults `segment` uses).
    Returns:
        LabelledCloud: xyz (N, 3) float32 m, color (N, 3) uint8, normal (N, 3) float32, semantic / instance
        (N,) int32, one point per valid depth pixel in increasing pixel order.
    """
    from loaders.rgbd.frame import RGBDFrame, frame_points

    frame = RGBDFrame(view.color, view.depth, view.camera.intrinsics, view.camera.name)
    pts = frame_points(frame, level=level, settings=settings)
    instance = view.instance.ravel()[pts.pixel].astype(np.int32)
    semantic = view.semantic.ravel()[pts.pixel].astype(np.int32)
    # world normals -> camera -> levelled frame: n_level = R_level @ R_world_from_camera^T @ n_world
    r_wc = np.asarray(view.camera.T_world_from_camera, np.float64)[:3, :3]
    r = np.asarray(pts.T_world_from_camera, np.float64)[:3, :3] @ r_wc.T
    normal = (view.normal.reshape(-1, 3)[pts.pixel].astype(np.float64) @ r.T).astype(np.float32)
    return LabelledCloud(pts.xyz, pts.color, normal, semantic, instance)


def write_frame_cloud(path: str | os.PathLike[str], cloud: LabelledCloud) -> Path:
    """Write one frame cloud as a TO-Scene `.npz` (atomic, parent folders made; ignore labels become 0 on
    disk)."""
    from loaders.toscene import write_scene_file

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return Path(write_scene_file(path, cloud))
