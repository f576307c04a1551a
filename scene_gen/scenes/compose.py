"""Compose one scene from its seed: a table, optionally a floor, and objects from the configured sources on the top."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from scene_gen.assets.appearance import sample_appearance
from scene_gen.assets.materials import draw_material
from scene_gen.scenes.class_mix import draw_objects
from scene_gen.scenes.layout import PlacementSettings, cached_stable_rest_poses, place_objects, place_on_hosts
from scene_gen.scenes.room import make_room
from scene_gen.scenes.table import make_chairs, make_floor, make_table, make_wall, sample_table_spec
from scene_gen.sensor.lighting import sample_lights
from toolkit.contracts import MeshAsset, Scene
from toolkit.contracts.types import DEFAULT_MATERIAL
from toolkit.seeding import make_rng
from toolkit.taxonomy import class_name

#: The floor reaches at least this far beyond the top when there are chairs, so it is under them.
CHAIR_FLOOR_MARGIN = 0.8

#: Lights hang at most this high: below the lowest ceiling of `scene_gen.scenes.room` (2.5 m).
LIGHT_MAX_Z = 2.4

#: Classes that may be stacked on an object of the same class.
STACKABLE = frozenset({"book", "notebook", "plate", "dishes", "cutting_board", "chessboard"})
#: Classes that may be dropped into a container, and the containers that take them.
CONTAINABLE = frozenset({"fruit", "vegetables"})
CONTAINERS = frozenset({"bowl", "dishes", "saucepan"})


@dataclass(frozen=True)
class ComposedScene:
    """A scene and what composing it could not do.

    Attributes:
        scene: the composed scene.
        skipped: names of sampled assets that found no collision-free place.
    """

    scene: Scene
    skipped: tuple[str, ...]


def dressed(rng: np.random.Generator, asset: MeshAsset) -> MeshAsset:
    """This scene's appearance of a drawn asset (`scene_gen.assets.appearance.sample_appearance`): procedural
    meshes get new palette colours, prints and materials; YCB meshes keep their real objects' colours and get
    a material of their class; library meshes keep their look and get a material where they have none."""
    if asset.source.startswith("ycb:"):
        if asset.materials == (DEFAULT_MATERIAL,):
            cls = class_name(asset.class_id) if asset.class_id != 40 else "otherprop"
            return replace(asset, materials=(draw_material(rng, cls, 0),))
        return asset
    return sample_appearance(rng, asset)


def compose_scene(scene_id: str, seed: int, cfg) -> ComposedScene:
    """Compose the scene for `seed` under a `SceneConfig` `cfg` (same seed -> same scene, bit for bit)."""
    table_rng = make_rng(seed, "table")
    spec = sample_table_spec(table_rng, cfg.table_size_x, cfg.table_size_y, cfg.table_height, cfg.table_styles)
    background = make_table(table_rng, spec)
    chairs = make_chairs(make_rng(seed, "chairs"), spec, int(make_rng(seed, "chair-count").integers(cfg.chairs[0], cfg.chairs[1] + 1)))
    background += chairs
    if cfg.room:  # floor to the walls, walls, ceiling, furniture: every view sees a background
        background = make_room(make_rng(seed, "room"), spec, cfg.room_furniture) + background
    else:
        wall_rng = make_rng(seed, "wall")
        if wall_rng.uniform() < cfg.wall_probability:
            background.append(make_wall(wall_rng, spec))
        if cfg.floor:
            margin = max(cfg.floor_margin, CHAIR_FLOOR_MARGIN) if chairs else cfg.floor_margin
            background.insert(0, make_floor(table_rng, spec, margin))

    pick_rng = make_rng(seed, "objects")
    count = int(pick_rng.integers(cfg.num_objects[0], cfg.num_objects[1] + 1))
    picks = draw_objects(pick_rng, cfg.offers(), count)
    classes = [name for _, name in picks]
    asset_rng = make_rng(seed, "assets")
    assets = [offer.source.draw(name, asset_rng) for offer, name in picks]
    # pool meshes fix geometry; colours, prints and materials are this scene's own
    color_rng = make_rng(seed, "colors")
    assets = [dressed(color_rng, a) for a in assets]

    settings = PlacementSettings(min_gap=cfg.min_gap, edge_margin=cfg.edge_margin, max_attempts=cfg.max_placement_attempts)
    role_rng = make_rng(seed, "roles")
    roles = []
    for name in classes:
        u = role_rng.uniform()
        if name in STACKABLE and u < cfg.stack_share:
            roles.append("stack")
        elif name in CONTAINABLE and u < cfg.containment_share:
            roles.append("contain")
        else:
            roles.append("table")
    on_table = [k for k, r in enumerate(roles) if r == "table"]
    pose_rng = make_rng(seed, "rest-poses")
    rest = []
    for k in on_table:
        if pose_rng.uniform() < cfg.upright_share:
            rest.append(np.eye(4))
        else:
            poses, probs = cached_stable_rest_poses(assets[k])
            rest.append(poses[int(pose_rng.choice(len(poses), p=probs / probs.sum()))] if len(poses) else np.eye(4))
    placed, skipped = place_objects(make_rng(seed, "placement"), [assets[k] for k in on_table], spec.top_size, spec.height,
                                    settings, spec.shape, rest)
    extra = [k for k, r in enumerate(roles) if r != "table"]
    if extra:
        def hosts_for(k: int) -> list:
            if roles[k] == "stack":
                return [e for e in placed if e.asset.class_id == assets[k].class_id]
            return [e for e in placed if class_name(e.asset.class_id) in CONTAINERS]

        added, missed = place_on_hosts(make_rng(seed, "hosts"), [assets[k] for k in extra], [hosts_for(k) for k in extra],
                                       placed, settings)
        placed = placed + added
        skipped = skipped + missed
    lights, ambient = (), 0.3
    if not cfg.headlight:  # 1-4 ceiling lights with shadows; below the lowest ceiling of a room
        lights, ambient = sample_lights(make_rng(seed, "lights"), spec.height, spec.top_size, cfg.lights)
        lights = tuple(replace(li, position=(li.position[0], li.position[1], min(li.position[2], LIGHT_MAX_Z)))
                       for li in lights)
    scene = Scene(
        scene_id=scene_id,
        lights=lights,
        ambient=ambient,
        seed=seed,
        objects=tuple(placed),
        background=tuple(background),
        table_top_height=spec.height,
        table_top_size=spec.top_size,
        table_top_shape=spec.shape,
    )
    return ComposedScene(scene=scene, skipped=tuple(skipped))
