"""A fast PNG encoder for the view images: no row filter, zlib level 1.

PIL's encoder spends most of its time choosing row filters; for rendered images (large flat regions)
unfiltered rows at zlib level 1 encode about three times faster and are no larger. Any PNG reader (PIL,
imageio, OpenCV, pycocotools' users) reads the files; `tests/scene_gen/test_views_png.py` checks round
trips through PIL.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOR_TYPE = {1: 0, 3: 2, 4: 6}  # channels -> PNG colour type (grey, RGB, RGBA)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def encode_png(image: np.ndarray, level: int = 1) -> bytes:
    """PNG bytes of an (H, W) uint8 / uint16 (grey) or (H, W, 3|4) uint8 image (row 0 at the top).

    bool images are written as uint8 0 / 255. ValueError for other shapes or dtypes."""
    a = np.asarray(image)
    if a.dtype == np.bool_:
        a = a.astype(np.uint8) * 255
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (3, 4)) or a.dtype not in (np.uint8, np.uint16) \
            or (a.ndim == 3 and a.dtype != np.uint8) or a.size == 0:
        raise ValueError(f"encode_png: expected (H, W) uint8/uint16 or (H, W, 3|4) uint8, got {a.shape} {a.dtype}")
    h, w = a.shape[:2]
    channels = 1 if a.ndim == 2 else a.shape[2]
    bits = 16 if a.dtype == np.uint16 else 8
    if bits == 16:
        a = a.astype(">u2")  # PNG samples are big-endian
    raw = np.zeros((h, 1 + w * channels * bits // 8), np.uint8)  # column 0: filter type 0 (none) per row
    raw[:, 1:] = np.ascontiguousarray(a).reshape(h, -1).view(np.uint8)
    header = struct.pack(">IIBBBBB", w, h, bits, _COLOR_TYPE[channels], 0, 0, 0)
    return (_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(raw.tobytes(), level))
            + _chunk(b"IEND", b""))
