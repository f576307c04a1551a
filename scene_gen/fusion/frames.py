"""Folders of RGB-D frames: read three on-disk layouts as posed views, and write our own.

A frame is an 8-bit RGB colour image (PNG/JPG), a 16-bit single-channel depth PNG in `depth_scale`
units per metre (0 = no measurement, registered to the colour image: same size, same camera), the
pinhole intrinsics (OpenCV: pixel centres at integer coordinates) and the pose T_world_from_camera
(4x4, metres, camera axes OpenCV: +x right, +y down, +z forward).

Layouts (`read_frames(folder, layout="auto")` detects them in this order):

* `tabletop` (ours, `write_frames`): `frames.json` =
  {"format": "tabletop.rgbd_frames", "version": 1, "intrinsics": {width, height, fx, fy, cx, cy},
  "depth_scale": <units per metre>, "frames": [{"name", "color": "color/000000.png",
  "depth": "depth/000000.png", "T_world_from_camera": 4x4 nested list}]}.
* `tum` (TUM RGB-D benchmark): `rgb.txt`, `depth.txt` ("timestamp filename" lines, '#' comments) and
  `groundtruth.txt` ("timestamp tx ty tz qx qy qz qw", T_world_from_camera); depth scale 5000. Colour,
  depth and pose are associated by nearest timestamp, one to one, pairs closer than 0.02 s only (the
  greedy matching of TUM's associate.py); the pose is looked up at the depth image's timestamp.
  Intrinsics: `intrinsics=` (a JSON file, see `resolve_intrinsics`), "fr1" / "fr2" / "fr3" (the
  Freiburg calibrations at 640x480), default the ROS default 525, 525, 319.5, 239.5 at 640x480.
* `redwood` (Open3D reconstruction system / Redwood): `color/` (or `image/`) *.jpg|*.png and
  `depth/` *.png, paired in name order; depth scale 1000 (mm); intrinsics from `camera_intrinsic.json`
  (Open3D PinholeCameraIntrinsic JSON: width, height, intrinsic_matrix as 9 numbers column-major) or
  `intrinsics=`, else Open3D's PrimeSense default (525, 525, 319.5, 239.5 at 640x480); poses from the one
  `*.log` trajectory in the folder (per frame a line "i j k", then the 4 rows of T_world_from_camera),
  one entry per frame in order.

Depth decoding is `float32(raw) * float32(1 / depth_scale)` metres, the arithmetic of the sensor model's
output quantisation (`scene_gen.sensor.noise`), so a depth image made by it at unit 1/depth_scale
round-trips bit-exactly through `write_frames` / `read_frames`.

Every problem with the input (missing file, image size != intrinsics, depth not 16-bit, unreadable
pose line, no frames) raises a FormatError naming the file and what was expected.
Fusion of a FrameSet: `scene_gen.fusion.cli.fuse_frames`.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.contracts import Camera, CameraIntrinsics, RenderedView
from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import ContractError, FormatError
from toolkit.io import ensure_writable_dir, write_bytes_atomic, write_json_atomic

FRAMES_FORMAT = "tabletop.rgbd_frames"
FRAMES_VERSION = 1
FRAMES_FILE = "frames.json"
LAYOUTS = ("tabletop", "tum", "redwood")
#: Default depth units per metre of each layout (tabletop files state theirs in frames.json).
DEFAULT_DEPTH_SCALE = {"tabletop": 10000.0, "tum": 5000.0, "redwood": 1000.0}
#: TUM RGB-D calibrations of the Freiburg sensors (fx, fy, cx, cy) at 640x480.
FREIBURG_INTRINSICS: dict[str, tuple[float, float, float, float]] = {
    "fr1": (517.3, 516.5, 318.6, 255.3),
    "fr2": (520.9, 521.0, 325.1, 249.7),
    "fr3": (535.4, 539.2, 320.1, 247.6),
}
#: The ROS / PrimeSense default calibration (fx, fy, cx, cy) at 640x480 (TUM's and Open3D's default).
DEFAULT_INTRINSICS = (525.0, 525.0, 319.5, 239.5)
DEFAULT_SIZE = (640, 480)
#: Largest timestamp difference (s) of associated TUM entries (associate.py's default).
TUM_MAX_DIFFERENCE = 0.02
COLOR_SUFFIXES = (".png", ".jpg", ".jpeg")
_MAX_UINT16 = 65535
_LAYOUT_NEEDS = (
    "tabletop (frames.json), tum (rgb.txt and depth.txt, plus groundtruth.txt), redwood (color/ and depth/ "
    "folders and a *.log trajectory, plus camera_intrinsic.json or --intrinsics)"
)

IntrinsicsSpec = CameraIntrinsics | Mapping[str, Any] | str | os.PathLike[str] | None


# ----------------------------------------------------------------------------------- frame sets


@dataclass(frozen=True)
class Frame:
    """One frame on disk: its files and its posed camera (the camera's name is the frame's name)."""

    name: str
    color_path: Path
    depth_path: Path
    camera: Camera


@dataclass(frozen=True, eq=False)
class FrameSet:
    """The frames of one folder, in fusion order; images are read only by `load` / `views`.

    Attributes:
        folder: the folder read.
        layout: "tabletop", "tum" or "redwood".
        depth_scale: depth PNG units per metre.
        intrinsics: the pinhole model of every frame.
        frames: the frames, in order.
        notes: what the reader left out and why (e.g. TUM images without a pose), for the user.
    """

    folder: Path
    layout: str
    depth_scale: float
    intrinsics: CameraIntrinsics
    frames: tuple[Frame, ...]
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def cameras(self) -> tuple[Camera, ...]:
        return tuple(f.camera for f in self.frames)

    def load(self, index: int) -> RenderedView:
        """Frame `index` as a RenderedView: colour (H, W, 3) uint8, depth (H, W) float32 metres (0 = invalid),
        instance/semantic all IGNORE_LABEL and normal all 0 (real frames carry no labels)."""
        f = self.frames[index]
        k = self.intrinsics
        color = read_color(f.color_path, k)
        depth = decode_depth(read_depth_png(f.depth_path, k), self.depth_scale)
        h, w = depth.shape
        unknown = np.full((h, w), IGNORE_LABEL, np.int32)
        return RenderedView(f.camera, color, depth, unknown, unknown, np.zeros((h, w, 3), np.float32))

    def views(self) -> Iterator[RenderedView]:
        for i in range(len(self.frames)):
            yield self.load(i)

    def select(self, every: int = 1, max_frames: int | None = None) -> FrameSet:
        """Every `every`-th frame (starting with the first), at most `max_frames` of them."""
        if int(every) < 1:
            raise ContractError(f"FrameSet.select: every must be >= 1, got {every}")
        if max_frames is not None and int(max_frames) < 1:
            raise ContractError(f"FrameSet.select: max_frames must be >= 1, got {max_frames}")
        frames = self.frames[:: int(every)]
        if max_frames is not None:
            frames = frames[: int(max_frames)]
        return replace(self, frames=frames)


# ----------------------------------------------------------------------------------- images


def _open_image(path: Path, what: str):
    from PIL import Image

    if not path.is_file():
        raise FormatError(f"{path}: {what} not found")
    try:
        im = Image.open(path)
        im.load()
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise FormatError(f"{path}: cannot read the {what} ({exc})") from None
    return im


def _check_size(path: Path, size: tuple[int, int], k: CameraIntrinsics) -> None:
    if size != (k.width, k.height):
        raise FormatError(
            f"{path}: image is {size[0]}x{size[1]} but the intrinsics are {k.width}x{k.height} "
            "(colour and depth must both have the intrinsics' size)"
        )


_COLOR_MODES = ("RGB", "RGBA", "RGBX", "L", "LA", "P", "PA", "CMYK", "YCbCr", "1")
_DEPTH16_MODES = ("I;16", "I;16L", "I;16B", "I;16N")


def read_color(path: str | os.PathLike[str], k: CameraIntrinsics | None = None) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an 8-bit colour image; FormatError if unreadable, not 8-bit or of the wrong size."""
    path = Path(path)
    with _open_image(path, "colour image") as im:
        if k is not None:
            _check_size(path, im.size, k)
        if im.mode not in _COLOR_MODES:
            raise FormatError(f"{path}: colour image has mode {im.mode}; expected an 8-bit RGB image (PNG or JPG)")
        rgb = im if im.mode == "RGB" else im.convert("RGB")
        return np.asarray(rgb, dtype=np.uint8).copy()


def read_depth_png(path: str | os.PathLike[str], k: CameraIntrinsics | None = None) -> np.ndarray:
    """(H, W) uint16 raw depth of a 16-bit single-channel PNG; FormatError if it is anything else."""
    path = Path(path)
    with _open_image(path, "depth image") as im:
        if k is not None:
            _check_size(path, im.size, k)
        mode = im.mode
        if mode in _DEPTH16_MODES:
            return np.asarray(im).astype(np.uint16)
        if mode == "I" and im.format == "PNG":  # older Pillow opens 16-bit PNGs as 32-bit "I"
            raw = np.asarray(im)
            if raw.size and (raw.min() < 0 or raw.max() > _MAX_UINT16):
                raise FormatError(f"{path}: depth values {raw.min()}..{raw.max()} do not fit 16 bits")
            return raw.astype(np.uint16)
        bits = "8-bit" if mode in ("L", "P", "1", "LA", "RGB", "RGBA") else f"mode {mode}"
        raise FormatError(
            f"{path}: depth image is {bits} ({im.format or 'unknown'} mode {mode}); expected a 16-bit "
            "single-channel PNG in depth_scale units per metre (0 = no measurement)"
        )


def decode_depth(raw: np.ndarray, depth_scale: float) -> np.ndarray:
    """(H, W) float32 metres of raw depth units: float32(raw) * float32(1 / depth_scale); 0 stays 0."""
    return raw.astype(np.float32) * np.float32(1.0 / float(depth_scale))


def encode_depth(depth: np.ndarray, depth_scale: float, where: str = "depth") -> np.ndarray:
    """(H, W) uint16 raw units of float32 metres, rounded to the nearest unit; ContractError past 16 bits."""
    raw = np.rint(np.asarray(depth, np.float64) * float(depth_scale))
    top = float(raw.max(initial=0.0))
    if top > _MAX_UINT16:
        raise ContractError(
            f"{where}: depth up to {float(np.max(depth)):.4f} m does not fit a 16-bit PNG at depth_scale "
            f"{depth_scale:g} (at most {_MAX_UINT16 / depth_scale:.4f} m); use a smaller depth_scale"
        )
    return raw.astype(np.uint16)


def _png_bytes(array: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


# ----------------------------------------------------------------------------------- writing


def write_frames(views: Iterable[RenderedView], folder: str | os.PathLike[str], depth_scale: float = 10000) -> Path:
    """Write views as a `tabletop` frame folder; returns the path of its frames.json.

    Colour goes to color/NNNNNN.png (8-bit RGB), depth to depth/NNNNNN.png (16-bit, rounded to the
    nearest 1/depth_scale m; 0 = invalid), poses at full float64 precision. Each file is written
    atomically, frames.json last, so a folder with a frames.json is complete. All views must share
    one set of intrinsics. Labels and normals are not written.
    """
    scale = float(depth_scale)
    if not (math.isfinite(scale) and scale > 0):
        raise ContractError(f"write_frames: depth_scale must be a finite number > 0, got {depth_scale}")
    root = ensure_writable_dir(folder)
    ensure_writable_dir(root / "color")
    ensure_writable_dir(root / "depth")
    intrinsics: CameraIntrinsics | None = None
    entries = []
    for i, view in enumerate(views):
        k = view.camera.intrinsics
        if intrinsics is None:
            intrinsics = k
        elif k != intrinsics:
            raise ContractError(
                f"write_frames: view {i} ({view.camera.name!r}) has intrinsics {k} but view 0 has {intrinsics}; "
                "a frame folder holds one camera model"
            )
        color_rel, depth_rel = f"color/{i:06d}.png", f"depth/{i:06d}.png"
        raw = encode_depth(view.depth, scale, f"write_frames: view {i} ({view.camera.name!r})")
        write_bytes_atomic(root / color_rel, _png_bytes(np.ascontiguousarray(view.color)))
        write_bytes_atomic(root / depth_rel, _png_bytes(raw))
        entries.append({
            "name": view.camera.name,
            "color": color_rel,
            "depth": depth_rel,
            "T_world_from_camera": np.asarray(view.camera.T_world_from_camera, np.float64).tolist(),
        })
    if intrinsics is None:
        raise ContractError("write_frames: no views to write")
    k = intrinsics
    doc = {
        "format": FRAMES_FORMAT,
        "version": FRAMES_VERSION,
        "intrinsics": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy},
        "depth_scale": int(scale) if scale.is_integer() else scale,
        "frames": entries,
    }
    return write_json_atomic(root / FRAMES_FILE, doc)


# ----------------------------------------------------------------------------------- intrinsics


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise FormatError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _intrinsics(values: Mapping[str, Any], size: tuple[int, int] | None, where: str) -> CameraIntrinsics:
    """CameraIntrinsics from {fx, fy, cx, cy[, width, height]} or Open3D's {width, height, intrinsic_matrix}."""
    if not isinstance(values, Mapping):
        raise FormatError(f"{where}: expected a JSON object with fx, fy, cx, cy[, width, height]")
    if "intrinsic_matrix" in values:
        m = values["intrinsic_matrix"]
        if not isinstance(m, list) or len(m) != 9:
            raise FormatError(f"{where}: 'intrinsic_matrix' must be 9 numbers (3x3, column-major)")
        K = np.array([_number(v, f"{where}: 'intrinsic_matrix'") for v in m]).reshape(3, 3).T
        if K[0, 1] != 0 or K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise FormatError(
                f"{where}: 'intrinsic_matrix' {K.tolist()} is not a pinhole matrix [[fx, 0, cx], [0, fy, cy], "
                "[0, 0, 1]] (column-major, no skew)"
            )
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    else:
        missing = [key for key in ("fx", "fy", "cx", "cy") if key not in values]
        if missing:
            raise FormatError(f"{where}: missing {', '.join(missing)} (expected fx, fy, cx, cy[, width, height])")
        fx, fy, cx, cy = (_number(values[key], f"{where}: {key!r}") for key in ("fx", "fy", "cx", "cy"))
    if ("width" in values) != ("height" in values):
        raise FormatError(f"{where}: give both width and height, or neither")
    if "width" in values:
        w, h = (values[key] for key in ("width", "height"))
        if not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in (w, h)):
            raise FormatError(f"{where}: width and height must be positive integers, got {w!r}, {h!r}")
    elif size is not None:
        w, h = size
    else:
        raise FormatError(f"{where}: width and height are missing")
    try:
        return CameraIntrinsics(int(w), int(h), fx, fy, cx, cy)
    except ContractError as exc:
        raise FormatError(f"{where}: {exc}") from None


def _load_json(path: Path, what: str) -> Any:
    if not path.is_file():
        raise FormatError(f"{path}: {what} not found")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(f"{path}: not readable JSON ({exc})") from None


def resolve_intrinsics(spec: IntrinsicsSpec, size: tuple[int, int] | None = None) -> CameraIntrinsics | None:
    """The intrinsics a caller asked for, or None when `spec` is None.

    spec: a CameraIntrinsics; a mapping or the path of a JSON file holding {fx, fy, cx, cy[, width, height]}
    or Open3D's PinholeCameraIntrinsic JSON {width, height, intrinsic_matrix (9 numbers, column-major)};
    or "fr1" / "fr2" / "fr3" (the TUM Freiburg calibrations at 640x480).
    size: (width, height) used when the JSON gives no size.
    """
    if spec is None or isinstance(spec, CameraIntrinsics):
        return spec
    if isinstance(spec, Mapping):
        return _intrinsics(spec, size, "intrinsics")
    text = os.fspath(spec)
    if text.lower() in FREIBURG_INTRINSICS:
        return CameraIntrinsics(*DEFAULT_SIZE, *FREIBURG_INTRINSICS[text.lower()])
    path = Path(text)
    if not path.is_file():
        raise FormatError(
            f"{path}: intrinsics file not found (expected a JSON file with fx, fy, cx, cy[, width, height], "
            f"or one of {', '.join(FREIBURG_INTRINSICS)})"
        )
    return _intrinsics(_load_json(path, "intrinsics file"), size, str(path))


def _first_size(path: Path) -> tuple[int, int]:
    with _open_image(path, "depth image") as im:
        return im.size


# ----------------------------------------------------------------------------------- poses


def _pose(T: np.ndarray, where: str, reorthonormalise: bool = False) -> np.ndarray:
    """A rigid 4x4 pose; printed poses (Redwood .log) may be re-orthonormalised when off by < 1e-4."""
    T = np.array(T, np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise FormatError(f"{where}: expected a finite 4x4 matrix")
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=1e-6):
        raise FormatError(f"{where}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if reorthonormalise and 1e-9 < err < 1e-4:
        u, _, vt = np.linalg.svd(R)
        T[:3, :3] = u @ vt
        R = T[:3, :3]
        err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > 1e-6 or np.linalg.det(R) <= 0:
        raise FormatError(f"{where}: the rotation part is not a proper rotation (orthonormal, det +1)")
    T[3] = (0.0, 0.0, 0.0, 1.0)
    return T


def quaternion_matrix(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    """(3, 3) rotation of a quaternion (Hamilton, scalar last as in TUM files); normalised first."""
    q = np.array([qx, qy, qz, qw], np.float64)
    n = float(np.linalg.norm(q))
    if not n > 1e-12:
        raise ValueError("zero quaternion")
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _camera(name: str, k: CameraIntrinsics, T: np.ndarray, where: str) -> Camera:
    try:
        return Camera(name, k, T)
    except ContractError as exc:
        raise FormatError(f"{where}: {exc}") from None


# ----------------------------------------------------------------------------------- tabletop


def _read_tabletop(folder: Path, intrinsics: IntrinsicsSpec, depth_scale: float | None) -> FrameSet:
    path = folder / FRAMES_FILE
    doc = _load_json(path, "frames.json (the tabletop layout's index)")
    if not isinstance(doc, dict):
        raise FormatError(f"{path}: expected a JSON object")
    if doc.get("format") != FRAMES_FORMAT:
        raise FormatError(f"{path}: 'format' is {doc.get('format')!r}; expected {FRAMES_FORMAT!r}")
    if doc.get("version") != FRAMES_VERSION:
        raise FormatError(f"{path}: 'version' is {doc.get('version')!r}; this reader knows version {FRAMES_VERSION}")
    k = resolve_intrinsics(intrinsics)
    if k is None:
        if "intrinsics" not in doc:
            raise FormatError(f"{path}: missing 'intrinsics' ({{width, height, fx, fy, cx, cy}})")
        k = _intrinsics(doc["intrinsics"], None, f"{path}: 'intrinsics'")
    if depth_scale is None:
        if "depth_scale" not in doc:
            raise FormatError(f"{path}: missing 'depth_scale' (depth PNG units per metre)")
        depth_scale = _number(doc["depth_scale"], f"{path}: 'depth_scale'")
    entries = doc.get("frames")
    if not isinstance(entries, list):
        raise FormatError(f"{path}: 'frames' must be a list of {{name, color, depth, T_world_from_camera}}")
    frames = []
    for i, entry in enumerate(entries):
        where = f"{path}: frames[{i}]"
        if not isinstance(entry, dict):
            raise FormatError(f"{where}: expected an object with name, color, depth, T_world_from_camera")
        missing = [key for key in ("color", "depth", "T_world_from_camera") if key not in entry]
        if missing:
            raise FormatError(f"{where}: missing {', '.join(repr(m) for m in missing)}")
        for key in ("color", "depth"):
            if not isinstance(entry[key], str):
                raise FormatError(f"{where}: {key!r} must be a path relative to the folder, got {entry[key]!r}")
        try:
            T = np.array(entry["T_world_from_camera"], np.float64)
        except (TypeError, ValueError):
            raise FormatError(f"{where}: 'T_world_from_camera' must be a 4x4 list of numbers") from None
        T = _pose(T, f"{where}: 'T_world_from_camera'")
        name = str(entry.get("name", f"frame{i:06d}"))
        frames.append(Frame(name, folder / entry["color"], folder / entry["depth"],
                            _camera(name, k, T, f"{where}: 'T_world_from_camera'")))
    return _finish(folder, "tabletop", float(depth_scale), k, frames, (), path)


# ----------------------------------------------------------------------------------- TUM


def _read_list(path: Path, columns: int, what: str) -> list[tuple[int, list[str]]]:
    """(line number, fields) of the non-comment lines of a TUM text file."""
    if not path.is_file():
        raise FormatError(f"{path}: not found (the tum layout needs rgb.txt, depth.txt and groundtruth.txt)")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise FormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = s.split()
        if len(fields) < columns:
            raise FormatError(f"{path}: line {n}: expected {what}, got {s!r}")
        rows.append((n, fields))
    return rows


def _timestamp(text: str, path: Path, n: int, what: str) -> float:
    try:
        t = float(text)
    except ValueError:
        raise FormatError(f"{path}: line {n}: expected {what}; {text!r} is not a timestamp") from None
    if not math.isfinite(t):
        raise FormatError(f"{path}: line {n}: timestamp {text!r} is not finite")
    return t


def associate(first: Sequence[float], second: Sequence[float], max_difference: float = TUM_MAX_DIFFERENCE
              ) -> list[tuple[int, int]]:
    """One-to-one matches (i, j) of two timestamp lists, as TUM's associate.py makes them.

    Every pair with |first[i] - second[j]| < max_difference is a candidate; candidates are taken in
    order of increasing difference (ties: by first, then second timestamp) whenever neither end is
    taken yet. Returns the matches sorted by first[i].
    """
    a = np.asarray(first, np.float64)
    b = np.asarray(second, np.float64)
    if not len(a) or not len(b):
        return []
    order = np.argsort(b, kind="stable")
    bs = b[order]
    lo = np.searchsorted(bs, a - max_difference, side="left")
    hi = np.searchsorted(bs, a + max_difference, side="right")
    candidates = []
    for i in range(len(a)):
        for p in range(lo[i], hi[i]):
            d = abs(a[i] - bs[p])
            if d < max_difference:
                candidates.append((d, a[i], bs[p], i, int(order[p])))
    candidates.sort()
    used_a: set[int] = set()
    used_b: set[int] = set()
    matches = []
    for _, _, _, i, j in candidates:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            matches.append((i, j))
    matches.sort(key=lambda m: (a[m[0]], m[0]))
    return matches


def _read_tum(folder: Path, intrinsics: IntrinsicsSpec, depth_scale: float | None) -> FrameSet:
    rgb_path, depth_path, gt_path = folder / "rgb.txt", folder / "depth.txt", folder / "groundtruth.txt"
    rgb = _read_list(rgb_path, 2, "'timestamp filename'")
    dep = _read_list(depth_path, 2, "'timestamp filename'")
    gt = _read_list(gt_path, 8, "'timestamp tx ty tz qx qy qz qw'")
    rgb_t = [_timestamp(f[0], rgb_path, n, "'timestamp filename'") for n, f in rgb]
    dep_t = [_timestamp(f[0], depth_path, n, "'timestamp filename'") for n, f in dep]
    poses = []
    for n, f in gt:
        try:
            t, tx, ty, tz, qx, qy, qz, qw = (float(v) for v in f[:8])
            if not all(math.isfinite(v) for v in (t, tx, ty, tz, qx, qy, qz, qw)):
                raise ValueError("not finite")
            T = np.eye(4)
            T[:3, :3] = quaternion_matrix(qx, qy, qz, qw)
            T[:3, 3] = (tx, ty, tz)
        except ValueError:
            raise FormatError(
                f"{gt_path}: line {n}: expected 'timestamp tx ty tz qx qy qz qw' (finite numbers, non-zero "
                f"quaternion), got {' '.join(f)!r}"
            ) from None
        poses.append((t, T, n))
    for what, rows, p in (("colour", rgb, rgb_path), ("depth", dep, depth_path), ("pose", gt, gt_path)):
        if not rows:
            raise FormatError(f"{p}: no {what} entries (every non-comment line is one)")
    pairs = associate(rgb_t, dep_t)
    if not pairs:
        raise FormatError(
            f"{folder}: no rgb.txt entry has a depth.txt entry within {TUM_MAX_DIFFERENCE} s (no frames)"
        )
    posed = associate([dep_t[j] for _, j in pairs], [p[0] for p in poses])
    if not posed:
        raise FormatError(
            f"{gt_path}: no pose within {TUM_MAX_DIFFERENCE} s of any associated depth image "
            f"({len(pairs)} colour/depth pair(s), poses {poses[0][0]:.3f}..{poses[-1][0]:.3f} s)"
        )
    notes = []
    if len(rgb) - len(pairs):
        notes.append(f"{len(rgb) - len(pairs)} of {len(rgb)} colour image(s) had no depth image within "
                     f"{TUM_MAX_DIFFERENCE} s and were left out")
    if len(pairs) - len(posed):
        notes.append(f"{len(pairs) - len(posed)} of {len(pairs)} colour/depth pair(s) had no groundtruth pose within "
                     f"{TUM_MAX_DIFFERENCE} s and were left out")
    first_depth = folder / dep[pairs[posed[0][0]][1]][1][1]
    k = resolve_intrinsics(intrinsics, _first_size(first_depth) if intrinsics is not None else None)
    if k is None:
        k = CameraIntrinsics(*DEFAULT_SIZE, *DEFAULT_INTRINSICS)
    frames = []
    for pi, gi in sorted(posed, key=lambda m: m[0]):
        i, j = pairs[pi]
        name = rgb[i][1][0]
        T = _pose(poses[gi][1], f"{gt_path}: line {poses[gi][2]}")
        frames.append(Frame(name, folder / rgb[i][1][1], folder / dep[j][1][1],
                            _camera(name, k, T, f"{gt_path}: line {poses[gi][2]}")))
    return _finish(folder, "tum", depth_scale or DEFAULT_DEPTH_SCALE["tum"], k, frames, tuple(notes), rgb_path)


# ----------------------------------------------------------------------------------- Redwood


def _color_dir(folder: Path) -> Path | None:
    for name in ("color", "image"):
        if (folder / name).is_dir():
            return folder / name
    return None


def _log_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.log") if p.is_file())


def read_log_trajectory(path: str | os.PathLike[str]) -> list[np.ndarray]:
    """The poses (4x4 float64 T_world_from_camera) of a Redwood / Open3D `.log` trajectory, in file order.

    Each entry is a metadata line of 3 integers ("i j k") and 4 lines of 4 numbers. Rotations printed
    with few digits are re-orthonormalised (when off by less than 1e-4).
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise FormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    rows = [(n, line.split()) for n, line in enumerate(lines, start=1) if line.strip()]
    poses = []
    for start in range(0, len(rows), 5):
        n, head = rows[start]
        if len(head) != 3 or not all(_is_int(v) for v in head):
            raise FormatError(f"{path}: line {n}: expected a metadata line of 3 integers 'i j k', got {' '.join(head)!r}")
        block = rows[start + 1:start + 5]
        if len(block) < 4:
            raise FormatError(f"{path}: line {n}: the entry is truncated (expected 4 matrix rows after it)")
        T = np.zeros((4, 4))
        for r, (m, vals) in enumerate(block):
            try:
                if len(vals) != 4:
                    raise ValueError
                T[r] = [float(v) for v in vals]
            except ValueError:
                raise FormatError(
                    f"{path}: line {m}: expected 4 numbers (row {r} of T_world_from_camera), got {' '.join(vals)!r}"
                ) from None
        poses.append(_pose(T, f"{path}: line {n}", reorthonormalise=True))
    return poses


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _read_redwood(folder: Path, intrinsics: IntrinsicsSpec, depth_scale: float | None) -> FrameSet:
    color_dir, depth_dir = _color_dir(folder), folder / "depth"
    if color_dir is None or not depth_dir.is_dir():
        raise FormatError(f"{folder}: the redwood layout needs color/ (or image/) and depth/ folders")
    colors = sorted(p for p in color_dir.iterdir() if p.is_file() and p.suffix.lower() in COLOR_SUFFIXES)
    depths = sorted(p for p in depth_dir.iterdir() if p.is_file() and p.suffix.lower() == ".png")
    if not colors:
        raise FormatError(f"{color_dir}: no colour images (expected *.jpg or *.png)")
    if not depths:
        raise FormatError(f"{depth_dir}: no depth images (expected 16-bit *.png)")
    if len(colors) != len(depths):
        raise FormatError(f"{folder}: {len(colors)} colour image(s) in {color_dir.name}/ but {len(depths)} depth "
                          "image(s) in depth/; frames pair them in name order")
    logs = _log_files(folder)
    if not logs:
        raise FormatError(f"{folder}: no *.log trajectory (the redwood layout needs one, T_world_from_camera per frame)")
    if len(logs) > 1:
        raise FormatError(f"{folder}: several trajectories ({', '.join(p.name for p in logs)}); keep one *.log")
    poses = read_log_trajectory(logs[0])
    if len(poses) != len(colors):
        raise FormatError(f"{logs[0]}: {len(poses)} pose(s) for {len(colors)} frame(s); expected one pose per frame")
    k = resolve_intrinsics(intrinsics, _first_size(depths[0]) if intrinsics is not None else None)
    if k is None:
        cam_json = folder / "camera_intrinsic.json"
        if cam_json.is_file():
            k = _intrinsics(_load_json(cam_json, "camera intrinsics"), None, str(cam_json))
        else:
            k = CameraIntrinsics(*DEFAULT_SIZE, *DEFAULT_INTRINSICS)
    frames = [Frame(c.stem, c, d, _camera(c.stem, k, T, f"{logs[0]}: entry {i}"))
              for i, (c, d, T) in enumerate(zip(colors, depths, poses, strict=True))]
    return _finish(folder, "redwood", depth_scale or DEFAULT_DEPTH_SCALE["redwood"], k, frames, (), logs[0])


# ----------------------------------------------------------------------------------- entry point


def detect_layout(folder: str | os.PathLike[str]) -> str:
    """"tabletop", "tum" or "redwood" from the files in `folder`; FormatError when none fits."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FormatError(f"{folder}: not a folder (expected a folder of RGB-D frames)")
    if (folder / FRAMES_FILE).is_file():
        return "tabletop"
    if (folder / "rgb.txt").is_file() and (folder / "depth.txt").is_file():
        return "tum"
    if _color_dir(folder) is not None and (folder / "depth").is_dir() and _log_files(folder):
        return "redwood"
    raise FormatError(f"{folder}: cannot tell the layout of this frame folder; expected one of {_LAYOUT_NEEDS}")


def _finish(folder: Path, layout: str, depth_scale: float, k: CameraIntrinsics, frames: list[Frame],
            notes: tuple[str, ...], index: Path) -> FrameSet:
    if not (math.isfinite(depth_scale) and depth_scale > 0):
        raise FormatError(f"{index}: depth_scale must be a finite number > 0, got {depth_scale}")
    if not frames:
        raise FormatError(f"{index}: no frames")
    for f in frames:  # headers only: sizes and modes of every image before any fusion starts
        for path, what in ((f.color_path, "colour image"), (f.depth_path, "depth image")):
            with _open_header(path, what) as im:
                _check_size(path, im.size, k)
                mode = im.mode
                if what == "depth image" and mode not in _DEPTH16_MODES and not (mode == "I" and im.format == "PNG"):
                    bits = "8-bit" if mode in ("L", "P", "1", "LA", "RGB", "RGBA") else "not 16-bit"
                    raise FormatError(f"{path}: depth image has mode {mode} ({bits}); expected a 16-bit "
                                      "single-channel PNG in depth_scale units per metre (0 = no measurement)")
                if what == "colour image" and mode not in _COLOR_MODES:
                    raise FormatError(f"{path}: colour image has mode {mode}; expected an 8-bit RGB image (PNG or JPG)")
    return FrameSet(folder, layout, float(depth_scale), k, tuple(frames), notes)


def _open_header(path: Path, what: str):
    from PIL import Image

    if not path.is_file():
        raise FormatError(f"{path}: {what} not found")
    try:
        return Image.open(path)
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise FormatError(f"{path}: cannot read the {what} ({exc})") from None


def read_frames(folder: str | os.PathLike[str], layout: str = "auto", intrinsics: IntrinsicsSpec = None,
                depth_scale: float | None = None) -> FrameSet:
    """The frames of a folder in one of LAYOUTS ("auto" detects it); images are read lazily.

    intrinsics: overrides the layout's (see `resolve_intrinsics`). depth_scale: depth units per metre,
    overrides the layout's (tabletop: frames.json; tum 5000; redwood 1000). Image headers (size, bit
    depth) of every frame are checked here, so a bad frame fails before fusion starts.
    """
    folder = Path(folder)
    if layout == "auto":
        layout = detect_layout(folder)
    elif layout not in LAYOUTS:
        raise FormatError(f"layout {layout!r} is unknown; expected auto or one of {', '.join(LAYOUTS)}")
    elif not folder.is_dir():
        raise FormatError(f"{folder}: not a folder (expected a folder of RGB-D frames)")
    if depth_scale is not None:
        depth_scale = float(depth_scale)
        if not (math.isfinite(depth_scale) and depth_scale > 0):
            raise FormatError(f"depth_scale must be a finite number > 0, got {depth_scale}")
    reader = {"tabletop": _read_tabletop, "tum": _read_tum, "redwood": _read_redwood}[layout]
    return reader(folder, intrinsics, depth_scale)
