"""Colour and depth images of RGB-D frames: reading, checking, depth decoding and encoding.

Colour: an 8-bit RGB image (PNG/JPG), (H, W, 3) uint8 in memory. Depth: a 16-bit single-channel PNG in
`depth_scale` units per metre (0 = no measurement), (H, W) float32 metres in memory, decoded as
`float32(raw) * float32(1 / depth_scale)`, the arithmetic of the sensor model's output quantisation
(`scene_gen.sensor.noise`), so a depth image made by it at unit 1/depth_scale round-trips bit-exactly.
Every problem is a FormatError naming the file and what was expected.
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from toolkit.contracts import CameraIntrinsics
from toolkit.errors import ContractError, FormatError

_MAX_UINT16 = 65535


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


def png_bytes(array: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def _open_header(path: Path, what: str):
    from PIL import Image

    if not path.is_file():
        raise FormatError(f"{path}: {what} not found")
    try:
        return Image.open(path)
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise FormatError(f"{path}: cannot read the {what} ({exc})") from None


def check_headers(images: Iterable[tuple[Path, str]], k: CameraIntrinsics) -> None:
    """Sizes and modes of (path, "colour image" | "depth image") pairs from their headers only (fast):
    FormatError naming the first file whose size is not the intrinsics' or whose mode is not 8-bit RGB /
    16-bit single-channel."""
    for path, what in images:
        with _open_header(path, what) as im:
            _check_size(path, im.size, k)
            mode = im.mode
            if what == "depth image" and mode not in _DEPTH16_MODES and not (mode == "I" and im.format == "PNG"):
                bits = "8-bit" if mode in ("L", "P", "1", "LA", "RGB", "RGBA") else "not 16-bit"
                raise FormatError(f"{path}: depth image has mode {mode} ({bits}); expected a 16-bit "
                                  "single-channel PNG in depth_scale units per metre (0 = no measurement)")
            if what == "colour image" and mode not in _COLOR_MODES:
                raise FormatError(f"{path}: colour image has mode {mode}; expected an 8-bit RGB image (PNG or JPG)")


def image_size(path: Path, what: str = "depth image") -> tuple[int, int]:
    """(width, height) of an image from its header."""
    with _open_header(path, what) as im:
        return im.size
