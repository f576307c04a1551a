"""`tabletop view PATH --png FILE.png`: one scene's contact sheet as a PNG, no display and no GL needed.

The sheet (`toolkit.vis.pictures.scene_sheet`) shows a few views (default 3, spread evenly over the
scan; `--max-views N` for N, `--no-views` for none), each as
    RGB        the colour the sensor reported          } re-rendered, as `tabletop view` does, from the
    depth      noisy depth, colour-mapped, one scale   } recorded sensor config and the scene's seed with
    instances  the clean instance ids                  } the project's renderer (view i has the bytes the
                                                       } generator fused; its pose must match scene.json)
then the fused TO-Scene cloud rendered offscreen (numpy z-buffered splatting, `toolkit.vis.splat`) by
RGB, by class and by instance, and a legend of its classes. A cloud-only source (a TO-Scene .npz
without sidecar) gives the cloud row only. Same scene, same bytes.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from toolkit.errors import FormatError
from toolkit.io import check_output_file

#: Views shown when --max-views is not given.
DEFAULT_VIEWS = 3


def check_png_path(path: Path) -> None:
    """Refuse a --png path that cannot be written, before any work (nothing is created here)."""
    check_output_file(path, ".png", "--png")


def spread_indices(total: int, count: int) -> list[int]:
    """`count` view indices spread evenly over 0..total-1 (first and last included), in order."""
    count = max(0, min(count, total))
    if count == 0:
        return []
    if count == 1:
        return [0]
    return sorted({int(round(x)) for x in np.linspace(0, total - 1, count)})


def render_views(inputs, indices: list[int]):
    """ViewImages of the scene's views `indices` (measured RGB and depth, clean instance ids), rendered
    with the recorded sensor config and seed; FormatError when a pose differs from scene.json."""
    from scene_gen.dataset.view_cli import POSE_TOLERANCE, _entity_part, _recorded_cameras, sensor_config_of
    from scene_gen.sensor.noise import apply_noise, view_rng
    from scene_gen.sensor.renderer import make_renderer
    from scene_gen.sensor.scan import material_by_instance, plan_cameras, sensor_of
    from toolkit.vis.pictures import ViewImages

    if not indices:
        return []
    where = inputs.source.sidecar / "scene.json"
    recorded = _recorded_cameras(inputs.record, where)
    cfg = sensor_config_of(inputs.record, where)
    seed = inputs.record["seed"]
    cameras, tracked = plan_cameras(inputs.scene, cfg, seed)
    if len(cameras) != len(recorded):
        raise FormatError(f"{where}: {len(recorded)} cameras recorded but the scan plans {len(cameras)} (the scan "
                          "code or config has changed since this dataset was made); pass --no-views")
    renderer = make_renderer(cfg.renderer, inputs.scene)
    sensor, materials = sensor_of(cfg), material_by_instance(inputs.scene, cfg)
    out = []
    for i in indices:
        name, T = recorded[i]
        cam = cameras[i]
        if _entity_part(cam.name) != name or not np.allclose(cam.T_world_from_camera, T, rtol=0.0, atol=POSE_TOLERANCE):
            raise FormatError(f"{where}: camera {name} re-rendered at another pose than recorded (the scan code or "
                              "the config has changed since this dataset was made); pass --no-views")
        clean = renderer.render(cam)
        measured = apply_noise(clean, sensor, cfg.noise, view_rng(seed, i), materials)
        out.append(ViewImages(name=name, rgb=measured.color, depth=measured.depth, instance=clean.instance))
    return out


def scene_picture(inputs, max_views: int | None = None) -> tuple[np.ndarray, int]:
    """(the contact sheet (H, W, 3) uint8, views shown) of loaded `tabletop view` inputs."""
    from toolkit.vis.pictures import CloudArrays, scene_sheet

    views = []
    if inputs.record is not None and inputs.scene is not None and inputs.source.sidecar is not None:
        total = len(inputs.record["cameras"])
        views = render_views(inputs, spread_indices(total, DEFAULT_VIEWS if max_views is None else max_views))
    cloud = None
    if inputs.cloud is not None:
        c = inputs.cloud
        cloud = CloudArrays(c.xyz, c.color, c.semantic, c.instance)
    title = f"scene {inputs.source.name}"
    if inputs.record is not None:
        rec = inputs.record
        title += (f"  (seed {rec.get('seed')}, {len(rec.get('objects', []))} objects, split {rec.get('split')}, "
                  f"{len(rec['cameras'])} views: {len(views)} shown)")
    return scene_sheet(views, cloud, title=title), len(views)


def write_scene_png(inputs, path: str | os.PathLike[str], max_views: int | None = None) -> tuple[int, int, float]:
    """Write the contact sheet to `path` (atomically; missing parent folders made); returns (bytes, views
    shown, seconds)."""
    from toolkit.vis.sheet import write_png

    t0 = time.perf_counter()
    image, shown = scene_picture(inputs, max_views)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)  # only once the picture is made
    size = write_png(path, image)
    return size, shown, time.perf_counter() - t0
