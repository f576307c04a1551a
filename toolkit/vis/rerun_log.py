"""Rerun logging primitives for plain numpy data: meshes, posed pinhole cameras with their images,
labelled point clouds, axis-aligned boxes, grasps (a gripper's boxes at its poses) and the annotation
contexts that name and colour labels.

Nothing here knows about scenes or datasets; callers pass arrays in the project's conventions
(`toolkit.conventions`): world frame, metres, z up; OpenCV cameras. rerun (distribution `rerun-sdk`,
a core dependency) is imported lazily, on first use, by `rerun_module()`.

What the primitives log, and how
    * Everything is static (no timeline): one recording shows one scene.
    * `log_world`: rr.ViewCoordinates.RIGHT_HAND_Z_UP and the class annotation context on the root
      entity (default "world"), so every entity below it resolves class ids to TO-Scene names/colours.
    * Cameras: rr.Transform3D(T_world_from_camera) and rr.Pinhole(K, resolution, camera_xyz=RDF) on the
      camera entity (+x right, +y down, +z forward, as OpenCV). K is logged as is: rerun back-projects
      depth pixel (u, v) at integer coordinates, the same pixel-centre convention as OpenCV.
      Images are child entities `rgb` (rr.Image, uint8 RGB), `depth` (rr.DepthImage, float32 metres,
      meter=1, 0 = no measurement) and `instance` (rr.SegmentationImage of instance ids).
    * Labels are rerun class ids (uint16): raw semantic ids for classes, instance ids for instances;
      IGNORE_LABEL (-1) becomes NO_LABEL_ID (65535, transparent "no label"). An annotation context
      applies to the entity it is logged on and its descendants; the nearest one up the path wins,
      so instance entities carry their own (`instance_descriptions`) below the class one.
    * Colours are deterministic (golden-ratio hues): tabletop classes saturated, NYU40 background
      classes muted, instance 0 (background) grey.
"""

from __future__ import annotations

import colorsys
import contextlib
import os
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from toolkit.contracts.validation import as_array, as_pose
from toolkit.conventions import BACKGROUND_INSTANCE, IGNORE_LABEL, UNANNOTATED_ID
from toolkit.errors import ConfigError, ContractError, MissingExtraError, OutputError
from toolkit.extras import require
from toolkit.io import atomic_path
from toolkit.taxonomy import NYU40_NAMES, class_name, tabletop_classes

if TYPE_CHECKING:  # pragma: no cover
    import rerun

#: The rerun class id of "no label" (IGNORE_LABEL in memory, e.g. a pixel where nothing was hit).
NO_LABEL_ID: Final[int] = 65535
#: Application id of the recordings the toolkit writes.
APP_ID: Final[str] = "tabletop"
#: One label colour: RGB or RGBA, 0-255.
Color = tuple[int, ...]
#: One annotation-context entry: (class id, label, colour).
Description = tuple[int, str, Color]

_GOLDEN = 0.618033988749895
_FLUSH_TIMEOUT_S = 300.0


def rerun_module() -> ModuleType:
    """`import rerun`, or MissingExtraError naming the distribution that provides it (rerun-sdk)."""
    try:
        return require("rerun", "rerun recordings (tabletop view)")
    except MissingExtraError as exc:
        raise MissingExtraError(
            f"rerun is needed for rerun recordings (tabletop view) but cannot be imported ({exc.__cause__}); "
            "it comes with tabletop-toolkit's core dependency rerun-sdk: pip install 'rerun-sdk>=0.20'"
        ) from exc


# ----------------------------------------------------------------------------------------- labels


def _hsv(hue: float, saturation: float, value: float) -> Color:
    r, g, b = colorsys.hsv_to_rgb(hue % 1.0, saturation, value)
    return (round(255 * r), round(255 * g), round(255 * b))


def class_color(raw_id: int) -> Color:
    """Deterministic RGB colour of a raw semantic id: tabletop classes by training index (saturated,
    golden-ratio hues), NYU40 ids muted, 0 (unannotated) dark grey."""
    raw_id = int(raw_id)
    if raw_id == UNANNOTATED_ID:
        return (70, 70, 70)
    for c in tabletop_classes():
        if c.id == raw_id:
            return _hsv(0.05 + c.train_index * _GOLDEN, 0.8, 0.95)
    return _hsv(0.5 + raw_id * _GOLDEN, 0.25, 0.75)


def instance_color(instance_id: int) -> Color:
    """Deterministic RGB colour of an instance id (BACKGROUND_INSTANCE grey, objects saturated hues)."""
    instance_id = int(instance_id)
    if instance_id == BACKGROUND_INSTANCE:
        return (150, 150, 150)
    return _hsv(0.11 + instance_id * _GOLDEN, 0.85, 0.95)


def class_descriptions() -> list[Description]:
    """Annotation entries of every raw semantic id: 0 (unannotated), NYU40 1-40, the 52 tabletop classes
    (41-93 without 91), and NO_LABEL_ID (transparent)."""
    ids = [UNANNOTATED_ID, *sorted(NYU40_NAMES), *(c.id for c in tabletop_classes())]
    out: list[Description] = [(i, class_name(i), class_color(i)) for i in ids]
    out.append((NO_LABEL_ID, "no label", (0, 0, 0, 0)))
    return out


def instance_descriptions(instance_ids: Iterable[int], names: Mapping[int, str] | None = None) -> list[Description]:
    """Annotation entries for instance ids: 0 "background", k "instance k (<names[k]>)", and
    NO_LABEL_ID (transparent). IGNORE_LABEL in `instance_ids` is skipped (it maps to NO_LABEL_ID)."""
    names = names or {}
    ids = sorted({int(i) for i in instance_ids} | {int(k) for k in names} | {BACKGROUND_INSTANCE})
    out: list[Description] = []
    for i in ids:
        if i == IGNORE_LABEL or i == NO_LABEL_ID:
            continue
        if i < 0 or i > NO_LABEL_ID:
            raise ContractError(f"instance ids must be in -1..{NO_LABEL_ID - 1} to be shown, got {i}")
        if i == BACKGROUND_INSTANCE:
            label = "background"
        else:
            label = f"instance {i}" + (f" ({names[i]})" if i in names else "")
        out.append((i, label, instance_color(i)))
    out.append((NO_LABEL_ID, "no label", (0, 0, 0, 0)))
    return out


def to_class_ids(labels: Any, what: str = "labels") -> np.ndarray:
    """Integer labels (any shape) as rerun class ids: uint16, IGNORE_LABEL -> NO_LABEL_ID.

    ContractError when a label is below -1 or above NO_LABEL_ID - 1 (rerun class ids are 16 bit)."""
    a = np.asarray(labels)
    if a.size and not np.issubdtype(a.dtype, np.integer):
        if not np.all(np.isfinite(a)) or not np.array_equal(a, np.round(a)):
            raise ContractError(f"{what}: expected integer labels, got {a.dtype}")
    a = a.astype(np.int64)
    if a.size and (a.min() < IGNORE_LABEL or a.max() >= NO_LABEL_ID):
        raise ContractError(f"{what}: values {a.min()}..{a.max()} outside {IGNORE_LABEL}..{NO_LABEL_ID - 1}")
    return np.where(a == IGNORE_LABEL, NO_LABEL_ID, a).astype(np.uint16)


# ----------------------------------------------------------------------------------------- geometry


def vertex_normals(vertices: Any, faces: Any) -> np.ndarray:
    """(V, 3) float32 unit vertex normals: the area-weighted sum of the adjacent faces' normals
    (counter-clockwise faces seen from outside point outward); zeros for unused vertices."""
    v = as_array("vertex_normals", "vertices", vertices, np.float64, (None, 3))
    f = as_array("vertex_normals", "faces", faces, np.int64, (None, 3))
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise ContractError(f"vertex_normals.faces: index outside 0..{len(v) - 1}")
    face_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 * area
    corners = f.reshape(-1)
    per_corner = np.repeat(face_n, 3, axis=0)
    n = np.stack([np.bincount(corners, weights=per_corner[:, k], minlength=len(v)) for k in range(3)], axis=1)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0).astype(np.float32)


# ----------------------------------------------------------------------------------------- logging


def log_annotations(rec: rerun.RecordingStream, path: str, descriptions: Sequence[Description]) -> None:
    """An annotation context (class id -> label, colour) at `path`, for it and its descendants."""
    rr = rerun_module()
    rec.log(path, rr.AnnotationContext([(int(i), str(label), tuple(color)) for i, label, color in descriptions]),
            static=True)


def log_world(rec: rerun.RecordingStream, path: str = "world") -> None:
    """The root of a scene: z-up right-handed view coordinates and the class annotation context."""
    rr = rerun_module()
    rec.log(path, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    log_annotations(rec, path, class_descriptions())


def log_mesh(
    rec: rerun.RecordingStream,
    path: str,
    vertices: Any,
    faces: Any,
    vertex_colors: Any | None = None,
    normals: Any | None = None,
) -> None:
    """A triangle mesh: vertices (V, 3) metres in the frame of `path`'s parent (world for the toolkit's
    entities), faces (F, 3) counter-clockwise from outside, vertex_colors (V, 3) uint8 RGB; normals
    (V, 3) default to `vertex_normals(vertices, faces)`."""
    rr = rerun_module()
    owner = f"log_mesh({path!r})"
    v = as_array(owner, "vertices", vertices, np.float32, (None, 3))
    f = as_array(owner, "faces", faces, np.uint32, (None, 3))
    if f.size and int(f.max()) >= len(v):
        raise ContractError(f"{owner}.faces: index outside 0..{len(v) - 1}")
    c = None if vertex_colors is None else as_array(owner, "vertex_colors", vertex_colors, np.uint8, (len(v), 3))
    n = vertex_normals(v, f) if normals is None else as_array(owner, "normals", normals, np.float32, (len(v), 3))
    rec.log(path, rr.Mesh3D(vertex_positions=v, triangle_indices=f, vertex_colors=c, vertex_normals=n), static=True)


def log_camera(
    rec: rerun.RecordingStream,
    path: str,
    K: Any,
    width: int,
    height: int,
    T_world_from_camera: Any,
    image_plane_distance: float = 0.05,
) -> None:
    """A posed pinhole camera at `path`: K (3, 3) pixels (OpenCV), image size, T_world_from_camera (4, 4)
    rigid (relative to `path`'s parent, the world for the toolkit's entities); the frustum is drawn
    `image_plane_distance` metres deep."""
    rr = rerun_module()
    owner = f"log_camera({path!r})"
    k = as_array(owner, "K", K, np.float64, (3, 3))
    T = as_pose(owner, "T_world_from_camera", T_world_from_camera)
    if int(width) <= 0 or int(height) <= 0:
        raise ContractError(f"{owner}: image size must be positive, got {width}x{height}")
    rec.log(path, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]), static=True)
    rec.log(path, rr.Pinhole(image_from_camera=k, resolution=[int(width), int(height)],
                             camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=float(image_plane_distance)),
            static=True)


def log_camera_images(
    rec: rerun.RecordingStream,
    camera_path: str,
    rgb: Any | None = None,
    depth: Any | None = None,
    instance: Any | None = None,
) -> list[str]:
    """The images of one camera as children of `camera_path` ("rgb", "depth", "instance"); returns the
    entity paths logged. rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no measurement;
    instance (H, W) integer instance ids, IGNORE_LABEL where nothing was hit. Every image given must
    have the same (H, W)."""
    rr = rerun_module()
    owner = f"log_camera_images({camera_path!r})"
    shapes = {name: np.shape(a)[:2] for name, a in (("rgb", rgb), ("depth", depth), ("instance", instance)) if a is not None}
    if len(set(shapes.values())) > 1:
        raise ContractError(f"{owner}: images of different sizes {shapes}")
    logged = []
    if rgb is not None:
        img = as_array(owner, "rgb", rgb, np.uint8, (None, None, 3))
        rec.log(f"{camera_path}/rgb", rr.Image(img, color_model="RGB"), static=True)
        logged.append(f"{camera_path}/rgb")
    if depth is not None:
        d = as_array(owner, "depth", depth, np.float32, (None, None))
        if d.size and d.min() < 0:
            raise ContractError(f"{owner}.depth: negative depth values")
        rec.log(f"{camera_path}/depth", rr.DepthImage(d, meter=1.0), static=True)
        logged.append(f"{camera_path}/depth")
    if instance is not None:
        ids = to_class_ids(as_array(owner, "instance", instance, np.int64, (None, None)), f"{owner}.instance")
        rec.log(f"{camera_path}/instance", rr.SegmentationImage(ids), static=True)
        logged.append(f"{camera_path}/instance")
    return logged


def log_points(
    rec: rerun.RecordingStream,
    path: str,
    xyz: Any,
    class_ids: Any | None = None,
    colors: Any | None = None,
    radius: float = 0.002,
) -> None:
    """Points (N, 3) metres, coloured by `colors` (N, 3) uint8 or by `class_ids` (N,) through the nearest
    annotation context (labels as in `to_class_ids`); `radius` in metres."""
    rr = rerun_module()
    owner = f"log_points({path!r})"
    p = as_array(owner, "xyz", xyz, np.float32, (None, 3))
    c = None if colors is None else as_array(owner, "colors", colors, np.uint8, (len(p), 3))
    ids = None
    if class_ids is not None:
        ids = to_class_ids(as_array(owner, "class_ids", class_ids, np.int64, (len(p),)), f"{owner}.class_ids")
    rec.log(path, rr.Points3D(p, colors=c, class_ids=ids, radii=float(radius)), static=True)


def log_labelled_cloud(
    rec: rerun.RecordingStream,
    path: str,
    xyz: Any,
    color: Any | None = None,
    semantic: Any | None = None,
    instance: Any | None = None,
    instance_names: Mapping[int, str] | None = None,
    radius: float = 0.002,
) -> list[str]:
    """A labelled cloud as up to three entities under `path`: "rgb" (its colours), "class" (semantic raw
    ids, named by the class context above `path`) and "instance" (instance ids, with its own annotation
    context: "instance k (<instance_names[k]>)"). Returns the entity paths logged."""
    logged = []
    if color is not None:
        log_points(rec, f"{path}/rgb", xyz, colors=color, radius=radius)
        logged.append(f"{path}/rgb")
    if semantic is not None:
        log_points(rec, f"{path}/class", xyz, class_ids=semantic, radius=radius)
        logged.append(f"{path}/class")
    if instance is not None:
        inst = np.asarray(instance)
        log_annotations(rec, f"{path}/instance", instance_descriptions(np.unique(inst).tolist(), instance_names))
        log_points(rec, f"{path}/instance", xyz, class_ids=inst, radius=radius)
        logged.append(f"{path}/instance")
    return logged


def log_boxes(rec: rerun.RecordingStream, path: str, boxes: Any, labels: Sequence[str] | None = None) -> None:
    """Axis-aligned boxes from TO-Scene bbox rows (K, 7) `cx, cy, cz, dx, dy, dz, class_id` (metres, raw
    class ids); labels default to the class names."""
    rr = rerun_module()
    owner = f"log_boxes({path!r})"
    b = as_array(owner, "boxes", np.asarray(boxes).reshape(-1, 7), np.float64, (None, 7))
    cls = to_class_ids(b[:, 6], f"{owner}.class_id")
    if labels is None:
        labels = [_name_or_id(int(c)) for c in cls]
    if len(labels) != len(b):
        raise ContractError(f"{owner}: {len(labels)} labels for {len(b)} boxes")
    rec.log(path, rr.Boxes3D(centers=b[:, 0:3], sizes=b[:, 3:6], class_ids=cls, labels=list(labels)), static=True)


#: Grasp colours: a successful trial, a failed one, and a planned grasp that was not simulated.
GRASP_SUCCESS: Final[Color] = (40, 200, 80)
GRASP_FAILURE: Final[Color] = (220, 50, 50)
GRASP_PLANNED: Final[Color] = (70, 140, 255)


def log_grasps(rec: rerun.RecordingStream, path: str, poses: Any, boxes: Any, labels: Sequence[str] | None = None,
               colors: Sequence[Color] | None = None) -> list[str]:
    """Grasps drawn as the gripper's collision boxes at each pose: entity `path/g<k>` holds the pose
    (rr.Transform3D of T_world_from_grasp, grasp frame of `scene_gen.grasping.frames`: TCP origin, +z approach,
    +x closing) and `path/g<k>/gripper` the boxes (K, 2, 3) (min, max corners in the grasp frame, metres,
    as `GripperGeometry.boxes`). labels/colors: one per grasp (default "grasp k", GRASP_PLANNED).
    Returns the pose entities."""
    rr = rerun_module()
    owner = f"log_grasps({path!r})"
    P = as_array(owner, "poses", np.asarray(poses).reshape(-1, 4, 4), np.float64, (None, 4, 4))
    b = as_array(owner, "boxes", boxes, np.float64, (None, 2, 3))
    if labels is not None and len(labels) != len(P):
        raise ContractError(f"{owner}: {len(labels)} labels for {len(P)} grasps")
    if colors is not None and len(colors) != len(P):
        raise ContractError(f"{owner}: {len(colors)} colours for {len(P)} grasps")
    paths = []
    for k, T in enumerate(P):
        T = as_pose(owner, f"poses[{k}]", T)
        entity = f"{path}/g{k}"
        rec.log(entity, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]), static=True)
        color = colors[k] if colors is not None else GRASP_PLANNED
        label = labels[k] if labels is not None else f"grasp {k}"
        rec.log(f"{entity}/gripper", rr.Boxes3D(mins=b[:, 0], sizes=b[:, 1] - b[:, 0], colors=[color] * len(b),
                                                labels=[label] + [""] * (len(b) - 1)), static=True)
        paths.append(entity)
    return paths


def log_text(rec: rerun.RecordingStream, path: str, markdown: str) -> None:
    """A markdown document at `path`."""
    rr = rerun_module()
    rec.log(path, rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)


def _name_or_id(raw_id: int) -> str:
    try:
        return class_name(raw_id)
    except KeyError:
        return f"class {raw_id}"


# ----------------------------------------------------------------------------------------- recordings


def viewer_executable() -> str | None:
    """The `rerun` viewer binary that the rerun-sdk wheel installs beside this Python, if there is one
    (a virtual environment's bin folder is often not on PATH); None: let rerun search PATH."""
    exe = Path(sys.executable).with_name("rerun.exe" if os.name == "nt" else "rerun")
    return str(exe) if exe.is_file() and os.access(exe, os.X_OK) else None


_DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")


def _spawn_viewer(rec: rerun.RecordingStream, connect: bool) -> None:
    rr = rerun_module()
    if sys.platform.startswith("linux") and not any(os.environ.get(v) for v in _DISPLAY_VARIABLES):
        raise OutputError(
            "cannot start the rerun viewer: no display (DISPLAY and WAYLAND_DISPLAY are unset); write a file "
            "with --save FILE.rrd and open it elsewhere with `rerun FILE.rrd`"
        )
    try:
        rr.spawn(connect=connect, executable_path=viewer_executable(), recording=rec)
    except Exception as exc:  # a missing binary or display is the user's environment, not a bug
        first = (str(exc).strip().splitlines() or [""])[0]
        raise OutputError(
            f"cannot start the rerun viewer ({type(exc).__name__}: {first}); on a machine without a display "
            "write a file with --save FILE.rrd and open it elsewhere with `rerun FILE.rrd`"
        ) from exc


def _make_parents(folder: Path) -> list[Path]:
    """Create `folder` and its missing parents; returns the folders created, outermost first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    missing.reverse()
    try:
        for f in missing:
            f.mkdir()
    except OSError as exc:
        for f in reversed(missing):
            with contextlib.suppress(OSError):
                f.rmdir()
        raise OutputError(f"cannot create the folder {missing[-1]}: {exc.strerror or exc}") from exc
    return missing


def _flush(rec: rerun.RecordingStream, where: str) -> None:
    try:
        rec.flush(timeout_sec=_FLUSH_TIMEOUT_S)
    except RuntimeError as exc:  # e.g. a viewer that never came up
        first = (str(exc).strip().splitlines() or [""])[0]
        raise OutputError(f"cannot send the recording to {where}: {first}") from exc


def _check_readable(path: Path, final: Path) -> None:
    if not path.is_file() or path.stat().st_size == 0:
        raise OutputError(f"cannot write {final}: rerun wrote nothing (is logging disabled, e.g. RERUN=off?)")
    try:
        from rerun.chunk import RrdReader
    except ImportError:  # rerun-sdk older than the reader (0.41 has it): the size check above must do
        return
    try:
        found = RrdReader(str(path)).recordings()
    except Exception as exc:
        raise OutputError(f"cannot write {final}: the recording does not read back ({exc})") from exc
    if not found:
        raise OutputError(f"cannot write {final}: the recording does not read back (no recording in it)")


@contextlib.contextmanager
def open_recording(
    save: str | Path | None = None,
    spawn: bool = False,
    app_id: str = APP_ID,
    recording_id: str | None = None,
) -> Iterator[rerun.RecordingStream]:
    """A RecordingStream whose data goes to the file `save` and/or a spawned rerun viewer.

    The file is written atomically: rerun streams into a temporary file beside `save`, which is renamed
    to `save` only once the block finished without error, everything is flushed and the file reads back
    with `rerun.chunk.RrdReader`; on any error the temporary file is removed and `save` is untouched.
    ConfigError when neither `save` nor `spawn` is given; OutputError when the viewer cannot start or
    the file cannot be written.
    """
    if save is None and not spawn:
        raise ConfigError("a recording needs somewhere to go: a file to save to, or a viewer to spawn")
    rr = rerun_module()
    rec = rr.RecordingStream(app_id, recording_id=recording_id)
    if not rec.is_enabled():
        raise OutputError("rerun logging is disabled in this environment (RERUN=off?); nothing would be recorded")
    if save is None:
        _spawn_viewer(rec, connect=True)
        try:
            yield rec
            _flush(rec, "the rerun viewer")
        finally:
            rec.disconnect()
        return
    save = Path(save)
    created = _make_parents(save.parent)
    try:
        with atomic_path(save) as tmp:
            sinks: list[Any] = [rr.FileSink(str(tmp))]
            if spawn:
                _spawn_viewer(rec, connect=False)
                sinks.append(rr.GrpcSink())
            rec.set_sinks(*sinks)
            try:
                yield rec
                _flush(rec, f"{save} and the rerun viewer" if spawn else str(save))
            finally:
                rec.disconnect()
            _check_readable(tmp, save)
    except BaseException:
        for folder in reversed(created):  # leave no empty folders behind either
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
