"""Typed, frozen, validated data that crosses stage boundaries.

asset -> scene -> (cameras, rendered views) -> labelled cloud. Every array is converted to its
documented dtype on construction and made read-only; shapes, ranges and poses are checked, and a
violation raises ContractError naming the field. Frames and units follow `toolkit.conventions`.
Each type has a schema name and version (`SCHEMA`, `VERSION`) used by `toolkit.contracts.codec`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from toolkit.contracts.validation import as_array, as_pose, require
from toolkit.conventions import BACKGROUND_INSTANCE, IGNORE_LABEL
from toolkit.errors import ContractError
from toolkit.taxonomy import NYU40_NAMES, OTHERPROP_ID, is_tabletop_id


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Material:
    """Surface reflectance of a part of a mesh (the base colour is the vertex colour or texture).

    Attributes:
        name: the material family ("ceramic", "glass", "wood", "metal", "plastic_matte", ...).
        roughness: 0 (mirror-like highlight) .. 1 (fully diffuse), as in glTF's metallic-roughness model.
        specular: 0 .. 1 strength of the specular highlight (0 = Lambert only).
        metallic: 0 .. 1; metals tint their highlight with the base colour.
    """

    SCHEMA: ClassVar[str] = "tabletop.material"
    VERSION: ClassVar[int] = 1

    name: str = "matte"
    roughness: float = 0.8
    specular: float = 0.1
    metallic: float = 0.0

    def __post_init__(self) -> None:
        for attr in ("roughness", "specular", "metallic"):
            value = float(getattr(self, attr))
            require(np.isfinite(value) and 0.0 <= value <= 1.0, f"Material({self.name!r}).{attr}: expected 0..1, got {value}")
            _set(self, attr, value)


#: The material of meshes that name none.
DEFAULT_MATERIAL = Material()


@dataclass(frozen=True, eq=False)
class Texture:
    """A colour image wrapped on a mesh through per-vertex UV coordinates.

    Attributes:
        uv: (V, 2) float32 texture coordinates of the mesh's vertices, glTF/OpenGL style: u to the
            right, v up, (0, 0) the bottom-left corner of the image; values outside 0..1 repeat.
        image: (H, W, 3) uint8 RGB, row 0 at the top.
    """

    SCHEMA: ClassVar[str] = "tabletop.texture"
    VERSION: ClassVar[int] = 1

    uv: np.ndarray
    image: np.ndarray

    def __post_init__(self) -> None:
        _set(self, "uv", as_array("Texture", "uv", self.uv, np.float32, (None, 2)))
        image = as_array("Texture", "image", self.image, np.uint8, (None, None, 3))
        require(image.shape[0] >= 1 and image.shape[1] >= 1, f"Texture.image: empty image {image.shape}")
        _set(self, "image", image)


@dataclass(frozen=True, eq=False)
class ConvexPart:
    """One convex piece of an asset's collision geometry, in the asset's canonical frame.

    Attributes:
        vertices: (N, 3) float64 metres, N >= 4 (physics takes their convex hull).
        faces: (M, 3) int32 triangles of the hull (may be empty: physics recomputes them).
    """

    SCHEMA: ClassVar[str] = "tabletop.convex_part"
    VERSION: ClassVar[int] = 1

    vertices: np.ndarray
    faces: np.ndarray

    def __post_init__(self) -> None:
        v = as_array("ConvexPart", "vertices", self.vertices, np.float64, (None, 3))
        require(v.shape[0] >= 4, f"ConvexPart.vertices: a convex part needs >= 4 vertices, got {v.shape[0]}")
        f = as_array("ConvexPart", "faces", np.asarray(self.faces).reshape(-1, 3), np.int32, (None, 3))
        require(f.size == 0 or (int(f.min()) >= 0 and int(f.max()) < v.shape[0]), "ConvexPart.faces: index out of range")
        _set(self, "vertices", v)
        _set(self, "faces", f)


@dataclass(frozen=True, eq=False)
class MeshAsset:
    """A triangle mesh in its canonical object frame.

    Canonical frame: metres, z up, resting in its upright pose with its lowest point at z = 0 and its
    axis-aligned box centred at x = y = 0.

    Attributes:
        name: unique, human-readable asset name (e.g. "procedural/mug/3f2a"); the mesh id in provenance.
        class_id: raw TO-Scene semantic id (tabletop 41-93, or an NYU40 id for furniture).
        vertices: (V, 3) float64, metres, object frame.
        faces: (F, 3) int32 vertex indices, counter-clockwise seen from outside.
        vertex_colors: (V, 3) uint8 RGB, the base colour where there is no texture.
        source: where it came from ("procedural:mug", "ycb:025_mug", "library:<LIB>:<file>").
        texture: optional UV texture; renderers look the colour up per pixel (version 2).
        materials: the materials of the mesh's parts (at least one) (version 2).
        face_material: (F,) uint8 index into `materials` per face, or None: every face uses materials[0].
        collision: convex parts for physics, or () to let physics derive them (one convex hull or
            CoACD) (version 2).
        mass: kg, or None: from the class density and the mesh volume (version 2).
        friction: sliding friction coefficient, or None: the class default (version 2).
        license: licence of the mesh ("CC BY 4.0", "procedural", "unknown", ...) (version 2).
        scale: the uniform scale import applied to the source file's units (1.0 for procedural).
    """

    SCHEMA: ClassVar[str] = "tabletop.mesh_asset"
    VERSION: ClassVar[int] = 2

    name: str
    class_id: int
    vertices: np.ndarray
    faces: np.ndarray
    vertex_colors: np.ndarray
    source: str = ""
    texture: Texture | None = None
    materials: tuple[Material, ...] = (DEFAULT_MATERIAL,)
    face_material: np.ndarray | None = None
    collision: tuple[ConvexPart, ...] = ()
    mass: float | None = None
    friction: float | None = None
    license: str = ""
    scale: float = 1.0

    def __post_init__(self) -> None:
        owner = f"MeshAsset({self.name!r})"
        v = as_array(owner, "vertices", self.vertices, np.float64, (None, 3))
        f = as_array(owner, "faces", self.faces, np.int32, (None, 3))
        c = as_array(owner, "vertex_colors", self.vertex_colors, np.uint8, (v.shape[0], 3))
        require(v.shape[0] >= 3 and f.shape[0] >= 1, f"{owner}: needs at least 3 vertices and 1 face")
        require(int(f.min()) >= 0 and int(f.max()) < v.shape[0], f"{owner}.faces: index outside 0..{v.shape[0] - 1}")
        require(int(self.class_id) in NYU40_NAMES or is_tabletop_id(self.class_id),
                f"{owner}.class_id: {self.class_id} is not a TO-Scene tabletop id or an NYU40 id")
        _set(self, "vertices", v)
        _set(self, "faces", f)
        _set(self, "vertex_colors", c)
        _set(self, "class_id", int(self.class_id))
        if self.texture is not None:
            require(isinstance(self.texture, Texture), f"{owner}.texture: expected a Texture")
            require(self.texture.uv.shape[0] == v.shape[0],
                    f"{owner}.texture.uv: expected one UV per vertex ({v.shape[0]}), got {self.texture.uv.shape[0]}")
        materials = tuple(self.materials)
        require(len(materials) >= 1 and all(isinstance(m, Material) for m in materials),
                f"{owner}.materials: expected at least one Material")
        _set(self, "materials", materials)
        if self.face_material is not None:
            fm = as_array(owner, "face_material", self.face_material, np.uint8, (f.shape[0],))
            require(int(fm.max(initial=0)) < len(materials),
                    f"{owner}.face_material: index {int(fm.max(initial=0))} but only {len(materials)} materials")
            _set(self, "face_material", fm)
        _set(self, "collision", tuple(self.collision))
        require(all(isinstance(p, ConvexPart) for p in self.collision), f"{owner}.collision: expected ConvexPart items")
        for attr in ("mass", "friction"):
            value = getattr(self, attr)
            if value is not None:
                value = float(value)
                require(np.isfinite(value) and value > 0, f"{owner}.{attr}: expected a positive number, got {value}")
                _set(self, attr, value)
        scale = float(self.scale)
        require(np.isfinite(scale) and scale > 0, f"{owner}.scale: expected a positive number, got {scale}")
        _set(self, "scale", scale)

    @property
    def extents(self) -> np.ndarray:
        """(3,) float64 axis-aligned size (dx, dy, dz) in metres."""
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)

    def face_materials(self) -> np.ndarray:
        """(F,) uint8 material index of every face (zeros when `face_material` is None)."""
        if self.face_material is None:
            return np.zeros(self.faces.shape[0], np.uint8)
        return self.face_material


@dataclass(frozen=True, eq=False)
class SceneElement:
    """One placed mesh of a scene: an object instance or a piece of background (table, floor).

    Attributes:
        instance_id: >= 1 for objects, BACKGROUND_INSTANCE (0) for background.
        asset: the mesh in its canonical frame.
        T_world_from_object: (4, 4) float64 rigid pose of the asset's frame in the world.
    """

    SCHEMA: ClassVar[str] = "tabletop.scene_element"
    VERSION: ClassVar[int] = 1

    instance_id: int
    asset: MeshAsset
    T_world_from_object: np.ndarray

    def __post_init__(self) -> None:
        owner = f"SceneElement({self.asset.name!r})"
        require(int(self.instance_id) >= 0, f"{owner}.instance_id must be >= 0, got {self.instance_id}")
        _set(self, "instance_id", int(self.instance_id))
        _set(self, "T_world_from_object", as_pose(owner, "T_world_from_object", self.T_world_from_object))

    @property
    def class_id(self) -> int:
        return self.asset.class_id

    def world_vertices(self) -> np.ndarray:
        """(V, 3) float64 vertices in the world frame."""
        T = self.T_world_from_object
        return self.asset.vertices @ T[:3, :3].T + T[:3, 3]


@dataclass(frozen=True)
class Light:
    """A point light of a scene (world frame).

    Attributes:
        position: (x, y, z) metres, world frame.
        intensity: radiant intensity in relative units: a surface facing the light at 1 m receives
            `intensity` times its base colour (inverse-square fall-off).
        color: linear RGB 0..1 of the light (from its colour temperature), max component 1.
        temperature: colour temperature in kelvin the colour was made from (for the record).
        shadows: whether the light casts shadows.
    """

    SCHEMA: ClassVar[str] = "tabletop.light"
    VERSION: ClassVar[int] = 1

    position: tuple[float, float, float]
    intensity: float
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    temperature: float = 6500.0
    shadows: bool = True

    def __post_init__(self) -> None:
        pos = tuple(float(x) for x in self.position)
        col = tuple(float(x) for x in self.color)
        require(len(pos) == 3 and all(np.isfinite(pos)), f"Light.position: expected three finite numbers, got {self.position}")
        require(len(col) == 3 and all(0.0 <= c <= 1.0 for c in col), f"Light.color: expected three numbers 0..1, got {self.color}")
        require(np.isfinite(self.intensity) and self.intensity >= 0, f"Light.intensity: expected >= 0, got {self.intensity}")
        _set(self, "position", pos)
        _set(self, "color", col)
        _set(self, "intensity", float(self.intensity))
        _set(self, "temperature", float(self.temperature))
        _set(self, "shadows", bool(self.shadows))


@dataclass(frozen=True, eq=False)
class Scene:
    """A composed tabletop scene: objects (instances 1..K) on a table, plus background elements.

    Attributes:
        scene_id: file stem this scene is written under (e.g. "id12").
        seed: the scene's own seed (derived from the run seed and the scene index).
        objects: object instances, unique instance ids >= 1, tabletop class ids (or NYU40 40
            "otherprop" for distractors, which get an instance but no TO-Scene bbox row).
        background: table, floor, ...: instance id 0, NYU40 class ids.
        table_top_height: z of the table's top surface, metres.
        table_top_size: (dx, dy) of the top in metres, centred at x = y = 0 (a round top: its
            diameter twice).
        table_top_shape: "rect" or "round" (version 2; version-1 files are "rect").
        lights: point lights; () means the renderers' headlight (a light at each camera) (version 3).
        ambient: share of the base colour seen with no direct light, 0..1 (version 3; with lights).
    """

    SCHEMA: ClassVar[str] = "tabletop.scene"
    VERSION: ClassVar[int] = 3

    scene_id: str
    seed: int
    objects: tuple[SceneElement, ...]
    background: tuple[SceneElement, ...]
    table_top_height: float
    table_top_size: tuple[float, float]
    table_top_shape: str = "rect"
    lights: tuple[Light, ...] = ()
    ambient: float = 0.3

    def __post_init__(self) -> None:
        owner = f"Scene({self.scene_id!r})"
        _set(self, "lights", tuple(self.lights))
        require(all(isinstance(light, Light) for light in self.lights), f"{owner}.lights: expected Light items")
        require(0.0 <= float(self.ambient) <= 1.0, f"{owner}.ambient: expected 0..1, got {self.ambient}")
        _set(self, "ambient", float(self.ambient))
        require(self.table_top_shape in ("rect", "round"), f"{owner}.table_top_shape must be rect or round")
        _set(self, "objects", tuple(self.objects))
        _set(self, "background", tuple(self.background))
        ids = [o.instance_id for o in self.objects]
        require(all(i >= 1 for i in ids), f"{owner}.objects: instance ids must be >= 1, got {ids}")
        require(len(set(ids)) == len(ids), f"{owner}.objects: instance ids must be unique, got {ids}")
        for o in self.objects:
            require(is_tabletop_id(o.class_id) or o.class_id == OTHERPROP_ID,
                    f"{owner}.objects: {o.asset.name} has class {o.class_id}; objects need a tabletop id or {OTHERPROP_ID} (distractor)")
        for b in self.background:
            require(b.instance_id == BACKGROUND_INSTANCE, f"{owner}.background: {b.asset.name} must have instance 0")
            require(b.class_id in NYU40_NAMES, f"{owner}.background: {b.asset.name} needs an NYU40 class id")
        require(self.table_top_height > 0, f"{owner}.table_top_height must be > 0")
        size = tuple(float(s) for s in self.table_top_size)
        require(len(size) == 2 and min(size) > 0, f"{owner}.table_top_size must be two sizes > 0")
        _set(self, "table_top_size", size)
        _set(self, "table_top_height", float(self.table_top_height))

    @property
    def elements(self) -> tuple[SceneElement, ...]:
        """Background first, then objects: the order renderers and labellers index geometry by."""
        return self.background + self.objects


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (OpenCV: pixel centres at integer coordinates).

    Attributes:
        width, height: image size in pixels.
        fx, fy: focal lengths in pixels; cx, cy: principal point in pixels.
    """

    SCHEMA: ClassVar[str] = "tabletop.camera_intrinsics"
    VERSION: ClassVar[int] = 1

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        require(self.width > 0 and self.height > 0, f"CameraIntrinsics: size must be positive, got {self.width}x{self.height}")
        require(self.fx > 0 and self.fy > 0, f"CameraIntrinsics: focal lengths must be > 0, got {self.fx}, {self.fy}")
        for name in ("fx", "fy", "cx", "cy"):
            _set(self, name, float(getattr(self, name)))
        _set(self, "width", int(self.width))
        _set(self, "height", int(self.height))

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> CameraIntrinsics:
        """Square pixels, centred principal point, horizontal field of view in degrees."""
        f = 0.5 * width / np.tan(np.deg2rad(hfov_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)


@dataclass(frozen=True, eq=False)
class Camera:
    """A posed pinhole camera. Axes are OpenCV's: +x right, +y down, +z forward.

    Attributes:
        name: view name, unique within a scan ("view003").
        intrinsics: pinhole model.
        T_world_from_camera: (4, 4) float64 rigid pose.
    """

    SCHEMA: ClassVar[str] = "tabletop.camera"
    VERSION: ClassVar[int] = 1

    name: str
    intrinsics: CameraIntrinsics
    T_world_from_camera: np.ndarray

    def __post_init__(self) -> None:
        _set(self, "T_world_from_camera", as_pose(f"Camera({self.name!r})", "T_world_from_camera", self.T_world_from_camera))

    @property
    def T_camera_from_world(self) -> np.ndarray:
        """(4, 4) float64 inverse pose (the "extrinsic" matrix of Open3D / OpenCV)."""
        T = self.T_world_from_camera
        inv = np.eye(4)
        inv[:3, :3] = T[:3, :3].T
        inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
        return inv


@dataclass(frozen=True, eq=False)
class RenderedView:
    """What one camera saw.

    Attributes:
        camera: the posed camera.
        color: (H, W, 3) uint8 RGB.
        depth: (H, W) float32 z-depth in metres; 0 = no measurement.
        instance: (H, W) int32 instance id of the surface hit (0 background, 1..K objects),
            IGNORE_LABEL (-1) where nothing was hit.
        semantic: (H, W) int32 raw semantic id of the surface hit, IGNORE_LABEL where nothing was hit.
        normal: (H, W, 3) float32 unit surface normals in the world frame (zeros where nothing was hit).
    """

    SCHEMA: ClassVar[str] = "tabletop.rendered_view"
    VERSION: ClassVar[int] = 1

    camera: Camera
    color: np.ndarray
    depth: np.ndarray
    instance: np.ndarray
    semantic: np.ndarray
    normal: np.ndarray

    def __post_init__(self) -> None:
        owner = f"RenderedView({self.camera.name!r})"
        h, w = self.camera.intrinsics.height, self.camera.intrinsics.width
        _set(self, "color", as_array(owner, "color", self.color, np.uint8, (h, w, 3)))
        depth = as_array(owner, "depth", self.depth, np.float32, (h, w))
        require(bool(np.all(depth >= 0)), f"{owner}.depth: negative depth values")
        _set(self, "depth", depth)
        _set(self, "instance", as_array(owner, "instance", self.instance, np.int32, (h, w)))
        _set(self, "semantic", as_array(owner, "semantic", self.semantic, np.int32, (h, w)))
        _set(self, "normal", as_array(owner, "normal", self.normal, np.float32, (h, w, 3)))
        require(int(self.instance.min(initial=0)) >= IGNORE_LABEL, f"{owner}.instance: values below -1")


@dataclass(frozen=True, eq=False)
class LabelledCloud:
    """A fused, labelled point cloud in the world frame.

    Attributes:
        xyz: (N, 3) float32 metres, world frame (z up).
        color: (N, 3) uint8 RGB.
        normal: (N, 3) float32 unit normals (world frame).
        semantic: (N,) int32 raw TO-Scene ids; IGNORE_LABEL (-1) = no surface matched.
        instance: (N,) int32 instance ids; 0 background, IGNORE_LABEL (-1) = no surface matched.
        distance: (N,) float32 distance (metres) from each point to the surface it was labelled from.
    """

    SCHEMA: ClassVar[str] = "tabletop.labelled_cloud"
    VERSION: ClassVar[int] = 1

    xyz: np.ndarray
    color: np.ndarray
    normal: np.ndarray
    semantic: np.ndarray
    instance: np.ndarray
    distance: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))

    def __post_init__(self) -> None:
        owner = "LabelledCloud"
        xyz = as_array(owner, "xyz", self.xyz, np.float32, (None, 3))
        n = xyz.shape[0]
        _set(self, "xyz", xyz)
        _set(self, "color", as_array(owner, "color", self.color, np.uint8, (n, 3)))
        _set(self, "normal", as_array(owner, "normal", self.normal, np.float32, (n, 3)))
        _set(self, "semantic", as_array(owner, "semantic", self.semantic, np.int32, (n,)))
        _set(self, "instance", as_array(owner, "instance", self.instance, np.int32, (n,)))
        distance = self.distance if np.asarray(self.distance).size else np.zeros(n, np.float32)
        _set(self, "distance", as_array(owner, "distance", distance, np.float32, (n,)))
        if n and (self.semantic.min() < IGNORE_LABEL or self.instance.min() < IGNORE_LABEL):
            raise ContractError(f"{owner}: labels below {IGNORE_LABEL}")

    def __len__(self) -> int:
        return int(self.xyz.shape[0])
