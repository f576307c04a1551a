"""Composing pictures into one PNG with Pillow: titled panels on a grid, colour bars, legends.

Images are numpy arrays (H, W, 3) uint8 RGB, row 0 at the top. The PNG bytes depend only on the pixels
(Pillow writes no time stamp), so the same arrays give the same file. Text uses Pillow's built-in font.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from toolkit.errors import ContractError
from toolkit.io import write_bytes_atomic

BACKGROUND = (255, 255, 255)
TEXT = (30, 30, 30)
GAP = 6
TITLE_PX = 13


@lru_cache(maxsize=4)
def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has only the fixed bitmap font
        return ImageFont.load_default()


def _image(a: np.ndarray, what: str = "image") -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ContractError(f"{what}: expected (H, W, 3) uint8, got {a.shape} {a.dtype}")
    return a


def text_width(text: str, size: int = TITLE_PX) -> int:
    left, _, right, _ = _font(size).getbbox(text)
    return int(right - left)


def draw_text(img: np.ndarray, xy: tuple[int, int], text: str, size: int = TITLE_PX, color=TEXT) -> np.ndarray:
    """`img` with `text` drawn, top-left corner at xy (pixels); returns a new array."""
    from PIL import Image, ImageDraw

    pil = Image.fromarray(_image(img))
    ImageDraw.Draw(pil).text(xy, text, fill=tuple(color), font=_font(size))
    return np.asarray(pil).copy()


@dataclass(frozen=True, eq=False)
class Panel:
    """One picture on a sheet, with a title line above it."""

    image: np.ndarray
    title: str = ""


def titled(panel: Panel, size: int = TITLE_PX) -> np.ndarray:
    img = _image(panel.image, f"panel {panel.title!r}")
    if not panel.title:
        return img
    h = size + 6
    band = np.full((h, img.shape[1], 3), BACKGROUND, dtype=np.uint8)
    band = draw_text(band, (2, 2), panel.title, size)
    return np.concatenate([band, img], axis=0)


def grid(rows: Sequence[Sequence[Panel | np.ndarray]], gap: int = GAP) -> np.ndarray:
    """Rows of panels (titled) left to right, rows top to bottom, each cell top-left aligned; the sheet is
    as wide as the widest row."""
    cells = [[titled(p) if isinstance(p, Panel) else _image(p) for p in row] for row in rows if len(row)]
    if not cells:
        raise ContractError("grid: no panels")
    row_imgs = []
    for row in cells:
        h = max(c.shape[0] for c in row)
        w = sum(c.shape[1] for c in row) + gap * (len(row) - 1)
        out = np.full((h, w, 3), BACKGROUND, dtype=np.uint8)
        x = 0
        for c in row:
            out[:c.shape[0], x:x + c.shape[1]] = c
            x += c.shape[1] + gap
        row_imgs.append(out)
    W = max(r.shape[1] for r in row_imgs)
    H = sum(r.shape[0] for r in row_imgs) + gap * (len(row_imgs) - 1)
    sheet = np.full((H, W, 3), BACKGROUND, dtype=np.uint8)
    y = 0
    for r in row_imgs:
        sheet[y:y + r.shape[0], :r.shape[1]] = r
        y += r.shape[0] + gap
    return sheet


def framed(img: np.ndarray, border: int = 8, title: str = "") -> np.ndarray:
    """`img` on a white margin, with an optional heading line above it."""
    img = _image(img)
    top = border + (TITLE_PX + 8 if title else 0)
    out = np.full((img.shape[0] + top + border, img.shape[1] + 2 * border, 3), BACKGROUND, dtype=np.uint8)
    out[top:top + img.shape[0], border:border + img.shape[1]] = img
    if title:
        out = draw_text(out, (border, border), title, TITLE_PX + 2)
    return out


def colorbar(lut: np.ndarray, lo: float, hi: float, height: int, unit: str = "m", ticks: int = 5,
             bar_width: int = 14) -> np.ndarray:
    """A vertical colour bar: `lut` (256, 3) uint8 from `lo` (bottom) to `hi` (top), `ticks` labels."""
    lut = np.asarray(lut, dtype=np.uint8).reshape(-1, 3)
    labels = [f"{lo + (hi - lo) * k / (ticks - 1):.2f} {unit}" for k in range(ticks)]
    width = bar_width + 6 + max(text_width(t, 11) for t in labels) + 2
    out = np.full((height, width, 3), BACKGROUND, dtype=np.uint8)
    pad = 6
    span = height - 2 * pad
    rows = np.linspace(len(lut) - 1, 0, span).round().astype(int)
    out[pad:pad + span, :bar_width] = lut[rows][:, None, :]
    for k, t in enumerate(labels):
        y = pad + round(span - 1 - (span - 1) * k / (ticks - 1))
        out[y, bar_width:bar_width + 4] = TEXT
        out = draw_text(out, (bar_width + 6, max(0, y - 6)), t, 11)
    return out


def legend(entries: Sequence[tuple[tuple[int, int, int], str]], width: int, size: int = 11) -> np.ndarray:
    """Colour swatches with names, laid out in as many columns as fit in `width` pixels."""
    if not entries:
        return np.full((1, width, 3), BACKGROUND, dtype=np.uint8)
    col = max(text_width(name, size) for _, name in entries) + 22
    ncol = max(1, width // col)
    nrow = -(-len(entries) // ncol)
    line = size + 5
    out = np.full((nrow * line + 4, width, 3), BACKGROUND, dtype=np.uint8)
    for k, (color, name) in enumerate(entries):
        x, y = (k % ncol) * col, 2 + (k // ncol) * line
        out[y + 2:y + size, x + 2:x + 14] = np.asarray(color, dtype=np.uint8)
        out = draw_text(out, (x + 18, y), name, size)
    return out


def png_bytes(img: np.ndarray, colors: int | None = None) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 image (no metadata; Pillow's default deflate level). colors: None
    for the exact pixels, or a palette of at most that many colours (median cut, no dithering: smaller
    files for documentation, still deterministic)."""
    from PIL import Image

    pil = Image.fromarray(_image(img))
    if colors is not None:
        pil = pil.quantize(colors=int(colors), method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    buf = io.BytesIO()
    pil.save(buf, format="PNG")
    return buf.getvalue()


def write_png(path: str | os.PathLike[str], img: np.ndarray, colors: int | None = None) -> int:
    """Write `img` as a PNG atomically (a temporary file beside it, renamed); returns the bytes written.
    colors: as in `png_bytes`."""
    data = png_bytes(img, colors)
    write_bytes_atomic(path, data)
    return len(data)


def resize(img: np.ndarray, width: int, nearest: bool = False) -> np.ndarray:
    """`img` scaled to `width` pixels wide (aspect kept): box filter for photographs, nearest for label
    or colour-mapped images (no colours mixed)."""
    from PIL import Image

    img = _image(img)
    h = max(1, round(img.shape[0] * width / img.shape[1]))
    method = Image.Resampling.NEAREST if nearest else Image.Resampling.BOX
    return np.asarray(Image.fromarray(img).resize((int(width), int(h)), method)).copy()
