"""Compose a tabletop scene by hand from Python, then settle, scan, fuse and write it.

Every function here calls the stage functions `tabletop generate` calls (`scene_gen.scenes.*` to compose
and settle, `scene_gen.pipeline.scan_and_fuse` to scan, fuse and label, `loaders.toscene` to write), so a
scene made by hand is scanned, labelled and written exactly as a generated one. Units metres, z up, the
table top centred on x = y = 0 at z = its height (conventions: docs/conventions.md).

    from scene_gen import api

    cfg = api.config("sensor.num_views=6")                 # the generator's defaults, any overrides
    top = api.table(style="round", size=(0.9, 0.9), height=0.74)
    mug = api.asset("mug", seed=1)                          # procedural; source="ycb" or a library folder
    scene = api.compose(top, [api.Placed(mug, x=0.1, y=0.0, yaw=0.3),  # at a chosen pose on the top
                              api.asset("bottle", seed=2)],             # placed by the generator's placement
                        seed=5, cfg=cfg)
    settled = api.settle(scene, cfg)                        # MuJoCo; raises SceneFailed if it does not rest
    scan = api.scan(settled, cfg, seed=5)                   # views -> TSDF -> labelled TO-Scene cloud
    api.write(settled, scan, "out/by_hand")                 # out/by_hand/by_hand.npz + scene.npz

See docs/api.md and examples/compose_by_hand.py.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from scene_gen.pipeline import ScannedScene, scan_and_fuse
from scene_gen.scenes.table import TABLE_STYLES, TableSpec
from toolkit.contracts import MeshAsset, Scene, SceneElement
from toolkit.errors import ConfigError
from toolkit.seeding import make_rng

__all__ = ["Placed", "ScannedScene", "TableSpec", "asset", "compose", "config", "scan", "settle", "table", "write"]


def config(*overrides: str, preset: str = "vanilla", path: str | os.PathLike[str] | None = None):
    """The GenerateConfig `tabletop generate` would use: defaults <- preset <- file <- KEY=VALUE overrides."""
    from scene_gen.dataset.config import resolve_generate_config

    return resolve_generate_config(preset, path, tuple(overrides))


def table(style: str = "four_legs", size: tuple[float, float] = (1.2, 0.8), height: float = 0.75,
          seed: int = 0) -> TableSpec:
    """A table of the given style (one of TABLE_STYLES), top size (dx, dy) and height (m); its thickness and
    legs are drawn from `seed` as the generator draws them (a round top's diameter is the mean of `size`)."""
    from scene_gen.scenes.table import sample_table_spec

    if style not in TABLE_STYLES:
        raise ConfigError(f"table style {style!r}: expected one of {', '.join(TABLE_STYLES)}")
    if not (min(size) > 0.2 and 0.2 < height < 2.0):
        raise ConfigError(f"table size {size} / height {height}: expected sides > 0.2 m and a height in (0.2, 2) m")
    spec = sample_table_spec(make_rng(seed, "table"), (size[0], size[0]), (size[1], size[1]), (height, height), (style,))
    if style == "round":  # sample_table_spec shrinks round tops a little: keep the size asked for
        d = float(np.mean(size))
        spec = replace(spec, top_size=(d, d))
    return spec


def asset(class_name: str, source: str = "procedural", seed: int = 0, cfg=None, dress: bool = True) -> MeshAsset:
    """One mesh of a TO-Scene class from a source: "procedural", "ycb" or a library folder that
    `tabletop assets import` wrote. `seed` picks the mesh (and, with `dress`, its colours and material as a
    generated scene would give them). ConfigError when the source has no mesh of that class."""
    from scene_gen.assets.sources import SourceEntry, open_sources
    from scene_gen.scenes.compose import dressed

    cfg = cfg or config()
    (src, _), = open_sources((SourceEntry(source),), cfg.scene.asset_pool_seed, cfg.scene.asset_variants)
    if class_name not in src.classes():
        raise ConfigError(f"source {source!r} has no mesh of class {class_name!r}; it has: "
                          f"{', '.join(sorted(src.classes()))}")
    mesh = src.draw(class_name, make_rng(seed, "asset", class_name))
    return dressed(make_rng(seed, "dress", class_name), mesh) if dress else mesh


@dataclass(frozen=True, eq=False)
class Placed:
    """An asset at a chosen pose on the table top: centre (x, y) in metres from the top's centre, `yaw`
    (rad) about +z, resting on the top at its lowest vertex (or at `z` above the top, to drop it). `rest`:
    a 4x4 resting pose applied first (e.g. one of `scene_gen.scenes.layout.stable_rest_poses`: lying down)."""

    asset: MeshAsset
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    z: float = 0.0
    rest: np.ndarray | None = None

    def pose(self, top_height: float) -> np.ndarray:
        """T_world_from_object (4, 4) float64."""
        from scene_gen.scenes.layout import yaw_pose

        rest = np.eye(4) if self.rest is None else np.asarray(self.rest, np.float64)
        lowest = float((self.asset.vertices @ rest[:3, :3].T + rest[:3, 3])[:, 2].min())
        return yaw_pose(self.x, self.y, top_height + self.z - lowest, self.yaw) @ rest


def compose(top: TableSpec, objects: list[MeshAsset | Placed], *, seed: int = 0, cfg=None, room: bool | None = None,
            lights: bool | None = None, scene_id: str = "by_hand") -> Scene:
    """A Scene: the table (with a room around it when `room`, default cfg.scene.room), the `Placed` objects
    at their poses, then every bare MeshAsset placed by the generator's placement (collision-free, `min_gap`
    apart, inside the top) around them. Objects keep their order as instance ids 1.. . Lights as the
    generator draws them from `seed` (`lights=False`: one headlight). ConfigError when an automatic object
    finds no place."""
    from scene_gen.scenes.compose import LIGHT_MAX_Z
    from scene_gen.scenes.layout import PlacementSettings, place_objects
    from scene_gen.scenes.room import make_room
    from scene_gen.scenes.table import make_floor, make_table
    from scene_gen.sensor.lighting import sample_lights

    cfg = cfg or config()
    sc = cfg.scene
    background = make_table(make_rng(seed, "table"), top)
    if sc.room if room is None else room:
        background = make_room(make_rng(seed, "room"), top, sc.room_furniture) + background
    elif sc.floor:
        background.insert(0, make_floor(make_rng(seed, "table"), top, sc.floor_margin))
    fixed = [(k, o) for k, o in enumerate(objects) if isinstance(o, Placed)]
    auto = [(k, o) for k, o in enumerate(objects) if not isinstance(o, Placed)]
    for k, o in auto:
        if not isinstance(o, MeshAsset):
            raise ConfigError(f"compose: objects[{k}] is a {type(o).__name__}; expected a MeshAsset or a Placed")
    by_index: dict[int, SceneElement] = {
        k: SceneElement(instance_id=k + 1, asset=o.asset, T_world_from_object=o.pose(top.height)) for k, o in fixed}
    if auto:
        settings = PlacementSettings(min_gap=sc.min_gap, edge_margin=sc.edge_margin, max_attempts=sc.max_placement_attempts)
        placed, skipped = place_objects(make_rng(seed, "placement"), [o for _, o in auto], top.top_size, top.height,
                                        settings, top.shape, obstacles=tuple(by_index.values()))
        if skipped:
            raise ConfigError(f"compose: no collision-free place on the table for {', '.join(skipped)} "
                              "(fewer objects, a bigger table, or Placed poses)")
        for (k, _), e in zip(auto, placed, strict=True):
            by_index[k] = SceneElement(instance_id=k + 1, asset=e.asset, T_world_from_object=e.T_world_from_object)
    sky, ambient = (), 0.3
    if not (sc.headlight if lights is None else not lights):
        sky, ambient = sample_lights(make_rng(seed, "lights"), top.height, top.top_size, sc.lights)
        sky = tuple(replace(li, position=(li.position[0], li.position[1], min(li.position[2], LIGHT_MAX_Z))) for li in sky)
    return Scene(scene_id=scene_id, lights=sky, ambient=ambient, seed=seed,
                 objects=tuple(by_index[k] for k in sorted(by_index)), background=tuple(background),
                 table_top_height=top.height, table_top_size=top.top_size, table_top_shape=top.shape)


def settle(scene: Scene, cfg=None, check: bool = True) -> Scene:
    """The scene after MuJoCo settling under cfg.physics (objects that fell off are removed). With `check`,
    SceneFailed when it does not come to rest within the config's penetration and speed limits."""
    from scene_gen.scenes.build import SceneFailed, settle_settings_of
    from scene_gen.scenes.settle import settle as run_settle

    cfg = cfg or config()
    report = run_settle(scene, settle_settings_of(cfg.physics))
    problems = report.problems(cfg.physics.max_penetration, cfg.physics.max_speed) if check else []
    if problems:
        raise SceneFailed(scene.scene_id, ["; ".join(problems)])
    return report.scene


def scan(scene: Scene, cfg=None, seed: int = 0, keep_views: bool = False) -> ScannedScene:
    """Scan, fuse and label the scene as `tabletop generate` does (`scene_gen.pipeline.scan_and_fuse`);
    `keep_views` also returns the measured RGB-D views."""
    return scan_and_fuse(scene, cfg or config(), seed, keep_views=keep_views)


def write(scene: Scene, scanned: ScannedScene, folder: str | os.PathLike[str], name: str | None = None) -> dict[str, Any]:
    """Write `folder/<name>.npz` (the TO-Scene cloud, readable by `loaders.toscene.read_scene`, `tabletop view`,
    `convert`, `train`) and `folder/scene.npz` (the Scene, for `export`, `view` and `grasp`); atomically.
    Returns {"cloud": path, "scene": path}."""
    from loaders.toscene import write_scene_file
    from toolkit.contracts import save

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    name = name or scene.scene_id
    cloud = write_scene_file(out / f"{name}.npz", scanned.cloud)
    scene_file = save(scene, out / "scene.npz")
    return {"cloud": Path(cloud), "scene": Path(scene_file)}
