"""A generated scene (or one mesh file) -> the plain data `scene_gen.grasping` works from.

`scene_world` turns a saved `Scene` into a `scene_gen.grasping.world.GraspWorld`: every object with the
collision hulls it was settled with (`scene_gen.scenes.settle.collision_hulls`, read from the CoACD
cache; a convex hull when the cache has no entry and `on_cache_miss="convex"`), its mass, centre of
mass and inertia from its class density and its class friction (`scene_gen.assets.physics`); the
table and other background pieces as static convex hulls (as settling sees them) and the floor as a
ground plane at z = 0.

`resolve_scene` finds a scene's files from what a user types (`DIR/idN` with DIR a dataset root, a
sidecar folder, or a scene.npz file); `load_cloud` reads its fused TO-Scene cloud and
`load_instances` a file of predicted instance labels for it.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from scene_gen.assets.collision import DecompositionCache, convex_hull_parts, preset
from scene_gen.assets.physics import asset_physical_properties, class_physics, physical_properties_or_hull
from scene_gen.grasping.world import GraspWorld, RigidObject, StaticBody
from scene_gen.scenes.settle import SettleSettings, collision_hulls
from toolkit.contracts import Scene, load
from toolkit.errors import ConfigError, FormatError
from toolkit.taxonomy import FLOOR_ID, class_name


@dataclass(frozen=True)
class SceneFiles:
    """Where one generated scene's files are.

    Attributes:
        scene_id: "idN".  scene: the Scene contract (.npz).  sidecar_json: scene.json, or None.
        cloud: the fused TO-Scene cloud (.npz), or None when it cannot be found.
    """

    scene_id: str
    scene: Path
    sidecar_json: Path | None
    cloud: Path | None


def resolve_scene(ref: str | Path) -> SceneFiles:
    """A scene's files from any scene reference (`scene_gen.dataset.scene_ref`: DIR/idN with DIR a dataset
    root, a sidecar folder, a scene.npz, a TO-Scene cloud with a sidecar).

    FormatError naming the path when nothing (or more than one variant) matches.
    """
    from scene_gen.dataset.scene_ref import resolve_scene_ref

    found = resolve_scene_ref(ref)
    return SceneFiles(found.scene_id, found.require_scene("grasping"), found.scene_json, found.cloud)


def collision_mode(files: SceneFiles) -> str:
    """The collision setting the scene was settled with (scene.json's config), "auto" when unknown."""
    if files.sidecar_json is None:
        return "auto"
    try:
        record = json.loads(files.sidecar_json.read_text())
    except (OSError, ValueError) as exc:
        raise FormatError(f"{files.sidecar_json}: unreadable scene description ({exc})") from exc
    return str(record.get("config", {}).get("physics", {}).get("collision", "auto"))


@dataclass(frozen=True, eq=False)
class SceneWorld:
    """A GraspWorld made from a Scene, with what went into it.

    Attributes:
        world: the plain-data world.  scene: the source scene.
        convex_fallback: names of objects whose decomposition was not cached and got one convex hull.
        labels: object name -> class name.
    """

    world: GraspWorld
    scene: Scene
    convex_fallback: tuple[str, ...] = ()
    labels: dict[str, str] = field(default_factory=dict)


def _cached_hulls(asset, settings: SettleSettings, cache: DecompositionCache, on_miss: str):
    """Hulls as settling made them; None when they would need a CoACD run and on_miss is "convex"."""
    mode = settings.collision
    if mode == "auto" and asset.collision:  # shipped convex parts (procedural, imported hulls)
        return collision_hulls(asset, settings, cache)
    if mode == "auto":
        mesh = trimesh.Trimesh(asset.vertices, asset.faces, process=False)
        if mesh.is_watertight and mesh.volume > 0 and mesh.volume >= settings.convex_ratio * mesh.convex_hull.volume:
            return convex_hull_parts(asset.vertices, asset.faces)
        mode = "fast"
    if mode == "convex":
        return convex_hull_parts(asset.vertices, asset.faces)
    hit = cache.get(asset.vertices, asset.faces, preset(mode))
    if hit is not None:
        return list(hit.hulls)
    if on_miss == "convex":
        return None
    return collision_hulls(asset, SettleSettings(collision=mode), cache)


def scene_world(scene: Scene, collision: str = "auto", cache: DecompositionCache | None = None,
                on_cache_miss: str = "convex") -> SceneWorld:
    """The GraspWorld of `scene` (see the module docstring). `collision` as in SettleSettings."""
    if on_cache_miss not in ("convex", "decompose"):
        raise ConfigError(f"on_cache_miss must be convex or decompose, got {on_cache_miss!r}")
    settings = SettleSettings(collision=collision)
    cache = cache or DecompositionCache()
    objects, fallback, labels = [], [], {}
    for o in scene.objects:
        cls = class_name(o.class_id)
        props, _ = asset_physical_properties(o.asset, cls)
        hulls = _cached_hulls(o.asset, settings, cache, on_cache_miss)
        name = f"obj{o.instance_id}"
        if hulls is None:
            hulls = convex_hull_parts(o.asset.vertices, o.asset.faces)
            fallback.append(name)
        objects.append(RigidObject(name=name, hulls=tuple(hulls), T_world_from_object=o.T_world_from_object,
                                   mass=props.mass, friction=props.friction,
                                   center_of_mass=np.asarray(props.center_of_mass), inertia=np.asarray(props.inertia),
                                   label=cls, instance_id=o.instance_id))
        labels[name] = cls
    statics, ground = [], None
    for k, b in enumerate(scene.background):
        if b.class_id == FLOOR_ID:
            ground = 0.0
            continue
        ((v, f),) = convex_hull_parts(b.asset.vertices, b.asset.faces)
        T = b.T_world_from_object
        statics.append(StaticBody(name=f"bg{k}_{class_name(b.class_id)}", hulls=((v @ T[:3, :3].T + T[:3, 3], f),)))
    if fallback:
        warnings.warn(f"scene {scene.scene_id}: no cached decomposition for {', '.join(fallback)}; "
                      "using one convex hull each", stacklevel=2)
    world = GraspWorld(objects=tuple(objects), statics=tuple(statics), ground_height=ground, name=scene.scene_id,
                       settled=True)
    return SceneWorld(world=world, scene=scene, convex_fallback=tuple(fallback), labels=labels)


def load_scene_world(files: SceneFiles, cache: DecompositionCache | None = None,
                     on_cache_miss: str = "convex") -> SceneWorld:
    """`scene_world` of a saved scene, with the collision setting it was generated with."""
    scene = load(Scene, files.scene)
    return scene_world(scene, collision_mode(files), cache, on_cache_miss)


@dataclass(frozen=True, eq=False)
class Cloud:
    """A scene's points: xyz (N, 3) float64 world metres, instance (N,) int64 (0 background, -1 unknown)."""

    xyz: np.ndarray
    instance: np.ndarray
    source: str = ""


def load_cloud(path: str | Path) -> Cloud:
    """The fused cloud and its ground-truth instance labels from a TO-Scene .npz."""
    from loaders.toscene import read_scene

    s = read_scene(path, bbox_check="off")
    if s.instance is None:
        raise FormatError(f"{path}: has no instance_label (a test-split file); pass --instances")
    return Cloud(np.asarray(s.xyz, np.float64), np.asarray(s.instance, np.int64), str(path))


def load_instances(path: str | Path, cloud: Cloud | None) -> Cloud:
    """Predicted instances: an .npz with `instance_label` (N,) ints (0 or -1: not an object), or `instance`
    as `tabletop segment` writes it, aligned with the scene's cloud, and optionally its own `xyz` (N, 3)
    (then no scene cloud is needed)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise FormatError(f"{path}: cannot read predicted instances ({exc})") from exc
    if "instance_offsets" in arrays and "instance_indices" in arrays and "instance" not in arrays:
        arrays["instance"] = _labels_from_masks(path, arrays, cloud)
    key = "instance_label" if "instance_label" in arrays else "instance"
    if key not in arrays:
        raise FormatError(f"{path}: missing key 'instance_label' (or 'instance' of a `tabletop segment` output), "
                          f"(N,) ints; keys found: {sorted(arrays)}")
    inst = np.asarray(arrays[key])
    if inst.ndim != 1 or inst.dtype.kind not in "iu":
        raise FormatError(f"{path}: {key} must be a 1-D integer array, got {inst.dtype} {inst.shape}")
    if "xyz" in arrays:
        xyz = np.asarray(arrays["xyz"], np.float64)
        if xyz.shape != (len(inst), 3):
            raise FormatError(f"{path}: xyz must be ({len(inst)}, 3) like instance_label, got {xyz.shape}")
    elif cloud is not None:
        if len(cloud.xyz) != len(inst):
            raise FormatError(f"{path}: {key} has {len(inst)} entries but the scene cloud {cloud.source} "
                              f"has {len(cloud.xyz)} points")
        xyz = cloud.xyz
    else:
        raise FormatError(f"{path}: has no xyz and the scene has no cloud to align it with")
    return Cloud(xyz, inst.astype(np.int64), str(path))


def _labels_from_masks(path: Path, arrays: dict, cloud: Cloud | None) -> np.ndarray:
    """Per-point instance ids 1..K from overlapping masks (`tabletop segment`'s format v2: point indices
    `instance_indices[offsets[k]:offsets[k+1]]` of instance k+1): a point in several masks goes to the one
    with the highest score (ties: the lower id), as a robot picking one segment per object would."""
    idx = np.asarray(arrays["instance_indices"]).astype(np.int64)
    off = np.asarray(arrays["instance_offsets"]).astype(np.int64)
    k = len(off) - 1
    scores = np.asarray(arrays.get("scores", np.ones(k)), np.float64)
    n = len(arrays["xyz"]) if "xyz" in arrays else (len(cloud.xyz) if cloud is not None else int(idx.max(initial=-1)) + 1)
    if k < 0 or len(scores) != k or off[0] != 0 or off[-1] != len(idx) or np.any(np.diff(off) < 0) \
            or (len(idx) and (idx.min() < 0 or idx.max() >= n)):
        raise FormatError(f"{path}: instance_indices / instance_offsets / scores do not describe {k} masks over "
                          f"{n} points")
    labels = np.zeros(n, np.int64)
    for j in sorted(range(k), key=lambda j: (scores[j], -j)):  # highest score (then lowest id) written last
        labels[idx[off[j]:off[j + 1]]] = j + 1
    return labels


def mesh_world(path: str | Path, mass: float | None = None, friction: float | None = None, class_name_: str | None = None,
               collision: str = "auto", cache: DecompositionCache | None = None, support: bool = True,
               on_cache_miss: str = "decompose") -> tuple[GraspWorld, np.ndarray]:
    """A world holding one mesh file (any format trimesh reads), and T_world_from_mesh.

    The mesh keeps its orientation (z up) and is moved so that its lowest point is at z = 0 above
    x = y = 0 (its bounding box centre). With `support`, a ground plane at z = 0 holds it. Mass and
    friction come from the class (`class_name_`) or the defaults of `scene_gen.assets.physics`, unless
    given.
    """
    from toolkit.contracts import MeshAsset

    path = Path(path)
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as exc:
        raise FormatError(f"{path}: cannot read a mesh ({exc})") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise FormatError(f"{path}: holds no triangle mesh")
    lo, hi = mesh.bounds
    T = np.eye(4)
    T[:3, 3] = [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]]
    density, mu = class_physics(class_name_ or "")
    props, _ = physical_properties_or_hull(mesh.vertices, mesh.faces, density, mu)
    asset = MeshAsset(name=path.stem, class_id=40, vertices=mesh.vertices, faces=mesh.faces,
                      vertex_colors=np.full((len(mesh.vertices), 3), 128, np.uint8), source=f"user:{path}")
    hulls = _cached_hulls(asset, SettleSettings(collision=collision), cache or DecompositionCache(), on_cache_miss)
    if hulls is None:
        hulls = convex_hull_parts(asset.vertices, asset.faces)
    m = props.mass if mass is None else float(mass)
    scale = m / props.mass
    inertia = np.asarray(props.inertia) * scale
    obj = RigidObject(name=path.stem or "mesh", hulls=tuple(hulls), T_world_from_object=T, mass=m,
                      friction=mu if friction is None else float(friction),
                      center_of_mass=np.asarray(props.center_of_mass), inertia=inertia, label=class_name_ or "")
    return GraspWorld(objects=(obj,), ground_height=0.0 if support else None, name=path.stem), T
