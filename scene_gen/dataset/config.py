"""The configuration of `tabletop generate`, its presets, and how they are resolved.

Precedence (later wins): field defaults <- preset file <- `--config FILE` <- `KEY=VALUE` overrides.
Every key is checked: an unknown key or an invalid value is a ConfigError naming the dotted key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from scene_gen.assets.sources import SourceEntry, parse_sources
from scene_gen.fusion.density import DensityConfig
from scene_gen.scenes.class_mix import parse_class_weights
from scene_gen.sensor.config import SensorConfig, expand_sensor_presets
from toolkit.config import (
    check,
    config_from_dict,
    deep_merge,
    in_range,
    merge_overrides,
    non_negative,
    ordered_pair,
    parsed,
    positive,
    read_yaml_mapping,
)
from toolkit.errors import ConfigError


@dataclass(frozen=True)
class SceneConfig:
    """What goes on the table. Lengths in metres."""

    num_objects: tuple[int, int] = field(default=(3, 6), metadata=ordered_pair(1, 64))
    # where objects come from, with weights: procedural, ycb (extra `ycb`), or a library folder written by
    # `tabletop assets import`. YAML: [{source: procedural, weight: 1}, ...]; CLI: procedural:1,ycb:2,PATH
    sources: tuple[SourceEntry, ...] = field(default=(SourceEntry("procedural"),), metadata=parsed(parse_sources))
    # classes to draw objects from; empty = every class the sources offer ("otherprop" = distractors)
    classes: tuple[str, ...] = ()
    # class mix: uniform, toscene (TO-Scene's instance counts), or a mapping class -> weight
    class_weights: str | tuple[tuple[str, float], ...] = field(default="uniform", metadata=parsed(parse_class_weights))
    # weight of a source's distractors ("otherprop", e.g. YCB tools and toys) relative to its mean class; 0 = none
    distractor_weight: float = field(default=0.5, metadata=in_range(0.0, 100.0))
    table_size_x: tuple[float, float] = field(default=(0.9, 1.4), metadata=ordered_pair(0.3, 3.0))
    table_size_y: tuple[float, float] = field(default=(0.6, 0.9), metadata=ordered_pair(0.3, 3.0))
    table_height: tuple[float, float] = field(default=(0.68, 0.78), metadata=ordered_pair(0.3, 1.5))
    table_styles: tuple[Literal["four_legs", "round", "desk"], ...] = ("four_legs", "round", "desk")
    # chairs (NYU40 5, background) around the table, like the surroundings of a TO-Vanilla crop
    chairs: tuple[int, int] = field(default=(0, 2), metadata=ordered_pair(0, 4))
    # chance of a wall (NYU40 1) behind one long side; off by default because orbit cameras may land behind it
    wall_probability: float = field(default=0.0, metadata=in_range(0.0, 1.0))
    min_gap: float = field(default=0.01, metadata=in_range(0.0, 0.5))
    edge_margin: float = field(default=0.03, metadata=in_range(0.0, 0.5))
    max_placement_attempts: int = field(default=200, metadata=in_range(1, 100_000))
    # a room: floor out to four walls 1.4-2.6 m beyond the table, a ceiling, `room_furniture` pieces (shelves,
    # boxes, a second table) along the walls, so no view looks into the void; replaces floor / wall_probability.
    # room=false: the table on a floor slab `floor_margin` wide (views past it see nothing, depth 0)
    room: bool = True
    room_furniture: tuple[int, int] = field(default=(1, 3), metadata=ordered_pair(0, 12))
    # 1-4 point lights per scene (ceiling height, 2700-6500 K, shadows) plus ambient; headlight=true instead
    # lights each view from its camera (the renderers' earlier shading)
    lights: tuple[int, int] = field(default=(1, 4), metadata=ordered_pair(1, 8))
    headlight: bool = False
    # without a room: a floor slab `floor_margin` beyond the table (and a wall by wall_probability)
    floor: bool = True
    floor_margin: float = field(default=0.3, metadata=in_range(0.0, 3.0))
    # Objects come from a pool of `asset_variants` meshes per class (0: a fresh mesh per object).
    # The pool is fixed by `asset_pool_seed`, not by the run seed, so collision geometry is reused.
    asset_variants: int = field(default=8, metadata=in_range(0, 100_000))
    # share of objects standing upright; the rest rest in a stable pose drawn by trimesh's probabilities
    upright_share: float = field(default=0.85, metadata=in_range(0.0, 1.0))
    # share of stackable objects (books, plates, ...) put on one of their kind, and of fruit/vegetables put
    # into a bowl, when such a host is on the table (containment needs non-convex collision to end inside)
    stack_share: float = field(default=0.3, metadata=in_range(0.0, 1.0))
    containment_share: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    asset_pool_seed: int = 0

    def validate(self) -> None:
        """Opens every source (a missing folder, a bad library or a missing extra is a ConfigError) and
        checks that the allowed classes are offered with a weight > 0."""
        if not self.table_styles:
            raise ConfigError("config: scene.table_styles must name at least one style")
        if not self.sources:
            raise ConfigError("config: scene.sources must name at least one source")
        for entry in self.sources:
            entry.validate()
        self.offers()

    def offers(self):
        """The sources' drawable classes and weights (`scene_gen.scenes.class_mix.SourceOffer`), cached."""
        from scene_gen.assets.sources import open_sources
        from scene_gen.scenes.class_mix import class_weight_table, source_offers

        sources = open_sources(self.sources, self.asset_pool_seed, self.asset_variants)
        return source_offers(sources, self.classes, class_weight_table(self.class_weights), self.distractor_weight)


@dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo settling of the composed scene (see scene_gen/scenes/settle.py)."""

    settle: bool = True
    collision: Literal["auto", "convex", "fast", "default", "fine"] = "auto"
    timestep: float = field(default=0.002, metadata=in_range(1e-4, 0.01))
    max_time: float = field(default=5.0, metadata=in_range(0.01, 60.0))
    max_penetration: float = field(default=0.002, metadata=positive())
    max_speed: float = field(default=0.001, metadata=positive())
    retries: int = field(default=3, metadata=in_range(0, 100))


@dataclass(frozen=True)
class FusionConfig:
    """TSDF fusion (Open3D VoxelBlockGrid); see scene_gen/fusion/tsdf.py for each field."""

    voxel_size: float = field(default=0.004, metadata=check(lambda v: 0.001 <= v <= 0.05, "a voxel size in metres in [0.001, 0.05]"))
    # 2 voxels (8 mm at 4 mm voxels): wider bands let the two faces of thin walls (4-6 mm) interfere.
    trunc_voxels: float = field(default=2.0, metadata=in_range(1.0, 32.0))
    # 1.5 m: beyond it a D435's noise (8 mm RMS at 1.5 m, growing with z^2) exceeds two voxels and its
    # low-frequency error no longer averages out over a scan; the table stays within it.
    depth_max: float = field(default=1.5, metadata=positive())
    min_views: int = field(default=1, metadata=in_range(1, 1000))
    depth_filter: Literal["bilateral", "none"] = "bilateral"
    filter_kernel: int = field(default=5, metadata=check(lambda v: v >= 3 and v % 2 == 1, "an odd kernel size >= 3"))
    filter_sigma: float = field(default=0.03, metadata=positive())
    filter_spatial_sigma: float = field(default=2.0, metadata=positive())
    device: str = field(default="CPU:0", metadata=check(lambda v: v.upper().split(":")[0] in ("CPU", "CUDA"), "CPU:0 or CUDA:<n>"))
    # a cloud with fewer points is a failed scene (recorded in failures.jsonl), never a written file
    min_points: int = field(default=1000, metadata=in_range(1, 100_000_000))


@dataclass(frozen=True)
class LabelConfig:
    """How fused points get their labels.

    exact: the nearest ground-truth surface; points farther than max_distance (m) from every surface are
        left unannotated. realistic: votes of the views' instance masks (scene_gen.fusion.labelling.
        label_from_masks), with depth tolerance vote_tolerance + vote_tolerance_z2 * z^2 (m).
    """

    method: Literal["exact", "realistic"] = "exact"
    max_distance: float = field(default=0.01, metadata=positive())
    vote_tolerance: float = field(default=0.01, metadata=positive())
    vote_tolerance_z2: float = field(default=0.012, metadata=non_negative())


@dataclass(frozen=True)
class SplitConfig:
    """Train/val/test assignment by table (TO-Scene splits by ScanNet scan, i.e. by table): every
    `test_every`-th table (0-based index k with k % test_every == test_every - 1) goes to test, else every
    `val_every`-th to val, so a table never appears in two splits and the assignment of scene k does not
    depend on how many scenes the run makes. 0 turns a split off (everything else is train)."""

    val_every: int = field(default=5, metadata=in_range(0, 1_000_000))
    test_every: int = field(default=0, metadata=in_range(0, 1_000_000))


@dataclass(frozen=True)
class OutputConfig:
    """What is written besides the TO-Scene files."""

    variant: str = field(default="vanilla", metadata=check(lambda v: v.replace("_", "").isalnum(), "a plain name like vanilla"))
    write_gt_meshes: bool = True
    # sidecar quality.json per scene (accuracy, completeness, realistic-vs-exact labels, points per instance);
    # it costs about a second per scene (a second labelling and surface sampling), so it is opt-in
    quality_report: bool = False
    # per-view outputs (scene_gen.views, layouts in the README): any of frames, bop, coco, under DIR/views/
    views: tuple[Literal["frames", "bop", "coco"], ...] = field(
        default=(), metadata=check(lambda v: len(set(v)) == len(v), "a list of frames, bop, coco without repeats"))
    # per-instance visibility in scene.json and per-point view counts (sidecar visibility.npz); on with any views
    visibility: bool = False

    @property
    def wants_visibility(self) -> bool:
        return self.visibility or bool(self.views)


@dataclass(frozen=True)
class GraspsConfig:
    """Per-scene grasp labels (issue 19, scene_gen/grasping/labels.py): candidates on every object tried in
    the settled clutter with MuJoCo, written to sidecar grasps.npz / grasps.csv. Off by default."""

    enabled: bool = False
    per_scene: int = field(default=200, metadata=in_range(1, 100_000))
    min_per_object: int = field(default=5, metadata=in_range(1, 10_000))
    # a gripper spec file (scene_gen/grasping/mjcf_gripper.py); "" = the parametric parallel jaw
    gripper: str = ""
    # "label": the validator's trial observed for less time after closing (10 cm lift in 0.25 s, 0.1 s hold;
    # 99 % the full protocol's outcome, 20 % cheaper); "full": exactly `grasp validate`'s default protocol
    protocol: Literal["label", "full"] = "label"


@dataclass(frozen=True)
class GenerateConfig:
    scene: SceneConfig = SceneConfig()
    physics: PhysicsConfig = PhysicsConfig()
    sensor: SensorConfig = SensorConfig()
    fusion: FusionConfig = FusionConfig()
    labels: LabelConfig = LabelConfig()
    density: DensityConfig = DensityConfig()
    split: SplitConfig = SplitConfig()
    output: OutputConfig = OutputConfig()
    grasps: GraspsConfig = GraspsConfig()


def preset_names() -> tuple[str, ...]:
    folder = resources.files("scene_gen").joinpath("presets")
    return tuple(sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml")))


def preset_data(name: str) -> dict[str, Any]:
    if name not in preset_names():
        raise ConfigError(f"config: unknown preset {name!r}; available: {', '.join(preset_names())}")
    path = resources.files("scene_gen").joinpath(f"presets/{name}.yaml")
    with resources.as_file(path) as p:
        return read_yaml_mapping(p)


def resolve_generate_config(preset: str = "vanilla", path: str | Path | None = None, overrides: tuple[str, ...] = ()) -> GenerateConfig:
    """Defaults <- preset <- file <- overrides; then `sensor.noise.preset` fills the noise fields not given."""
    data = preset_data(preset)
    if path is not None:
        data = deep_merge(data, read_yaml_mapping(path))
    data = expand_sensor_presets(merge_overrides(data, overrides))
    try:
        return config_from_dict(GenerateConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{exc} (from {path})" if path is not None else str(exc)) from None
