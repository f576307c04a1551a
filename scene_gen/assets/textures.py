"""Procedural texture images and UV helpers (numpy only, a few ms per image).

Images are (H, W, 3) uint8 RGB, row 0 at the top; UVs are glTF style (u right, v up, (0, 0) the
image's bottom-left corner; values outside 0..1 repeat), as toolkit.contracts.Texture expects.

Scene-level API (tables, floors, walls; UVs in metres, so patterns keep their real size):
    wood_texture(rng, size_px, base=None)      wood grain along u (planks of a table top, a board)
    floor_texture(rng, kind, size_px)          kind: "wood" (planks), "tiles", "carpet", "concrete"
    wall_texture(rng, size_px)                 matte paint with a faint roll texture, or wallpaper stripes
    box_uv(vertices, faces, scale_m)           per-face planar projection along the dominant normal axis;
                                               splits vertices where faces of different axes meet

Object atlases (`scene_gen.assets.appearance` builds them): a 256 x 256 image whose columns 0-239 hold
six 80 x 128 tiles (+x, -x, +y in the top row; -y, +z, -z in the bottom row; see `TILE_ORDER`), one per
projection axis of the textured part, and whose last 16 columns hold 16 blocks of 16 x 16 constant
colour, one per untextured part: the vertices of an untextured face all map to the centre of their
part's block, so every face of a textured mesh reads its colour from the one image.
"""

from __future__ import annotations

import numpy as np

ATLAS = 256
STRIP = 16  # width of the colour strip and size of its blocks
TILE_W, TILE_H = (ATLAS - STRIP) // 3, ATLAS // 2
#: (axis, sign) of the six tiles, in (column, row) order: row 0 = top of the image.
TILE_ORDER = ((0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1))


# --------------------------------------------------------------------------
# noise and scene textures
# --------------------------------------------------------------------------


def value_noise(rng: np.random.Generator, h: int, w: int, cells: int) -> np.ndarray:
    """(h, w) float32 smooth noise in 0..1: a random `cells` x `cells` grid, bicubic-smoothed bilinear."""
    g = rng.random((cells + 1, cells + 1)).astype(np.float32)
    y = np.linspace(0.0, cells, h, endpoint=False, dtype=np.float32)
    x = np.linspace(0.0, cells, w, endpoint=False, dtype=np.float32)
    y0, x0 = y.astype(np.int64), x.astype(np.int64)
    ty, tx = y - y0, x - x0
    ty, tx = ty * ty * (3 - 2 * ty), tx * tx * (3 - 2 * tx)
    a = g[y0][:, x0] * (1 - tx) + g[y0][:, x0 + 1] * tx
    b = g[y0 + 1][:, x0] * (1 - tx) + g[y0 + 1][:, x0 + 1] * tx
    return a * (1 - ty)[:, None] + b * ty[:, None]


def _to_u8(img: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def wood_texture(rng: np.random.Generator, size_px: int = 256, base=None) -> np.ndarray:
    """(size_px, size_px, 3) uint8 wood grain: growth rings running along u, bent by noise."""
    base = np.asarray(base if base is not None else (rng.integers(120, 210), rng.integers(80, 150), rng.integers(45, 95)),
                      np.float32)
    h = w = int(size_px)
    y = np.linspace(0.0, 1.0, h, endpoint=False, dtype=np.float32)[:, None]
    bend = value_noise(rng, h, w, 4) * 2.5 + value_noise(rng, h, w, 12) * 0.4
    rings = np.sin(2 * np.pi * (y * rng.uniform(10, 22) + bend))
    fine = value_noise(rng, h, w, 64)
    shade = 1.0 + 0.12 * rings + 0.08 * (fine - 0.5)
    return _to_u8(base[None, None, :] * shade[:, :, None])


def floor_texture(rng: np.random.Generator, kind: str = "wood", size_px: int = 256) -> np.ndarray:
    """(size_px, size_px, 3) uint8 floor pattern; `kind` is "wood", "tiles", "carpet" or "concrete"."""
    n = int(size_px)
    if kind == "wood":
        img = np.empty((n, n, 3), np.uint8)
        planks = 4
        for k in range(planks):
            rows = slice(k * n // planks, (k + 1) * n // planks)
            img[rows] = wood_texture(rng, n)[rows]
            img[rows.start] = (img[rows.start] * 0.6).astype(np.uint8)  # seam
        return img
    if kind == "tiles":
        base = np.asarray((rng.integers(170, 235),) * 3, np.float32) * np.array([1.0, rng.uniform(0.95, 1.0), rng.uniform(0.88, 1.0)])
        img = base[None, None, :] * (0.94 + 0.1 * value_noise(rng, n, n, 16))[:, :, None]
        grout = max(2, n // 64)
        for k in range(0, n, n // 4):
            img[k:k + grout] *= 0.7
            img[:, k:k + grout] *= 0.7
        return _to_u8(img)
    if kind == "carpet":
        base = np.asarray((rng.integers(60, 160), rng.integers(50, 140), rng.integers(40, 130)), np.float32)
        img = base[None, None, :] * (0.85 + 0.3 * rng.random((n, n))[:, :, None] * 0.5 + 0.1 * value_noise(rng, n, n, 8)[:, :, None])
        return _to_u8(img)
    if kind == "concrete":
        g = rng.integers(120, 175)
        img = g * (0.9 + 0.15 * value_noise(rng, n, n, 6) + 0.08 * (value_noise(rng, n, n, 48) - 0.5))
        return _to_u8(np.repeat(img[:, :, None], 3, axis=2))
    raise ValueError(f"floor_texture: kind must be wood, tiles, carpet or concrete, got {kind!r}")


def wall_texture(rng: np.random.Generator, size_px: int = 256) -> np.ndarray:
    """(size_px, size_px, 3) uint8 wall: light matte paint (faint roller noise), sometimes wallpaper stripes."""
    n = int(size_px)
    base = np.asarray((rng.integers(200, 245), rng.integers(195, 240), rng.integers(185, 235)), np.float32)
    shade = 0.96 + 0.05 * value_noise(rng, n, n, 24)
    if rng.random() < 0.3:
        period = n // int(rng.integers(4, 9))
        x = np.arange(n)
        shade = shade * np.where((x // max(period // 2, 1)) % 2 == 0, 1.0, 0.92)[None, :]
    return _to_u8(base[None, None, :] * shade[:, :, None])


def box_uv(vertices: np.ndarray, faces: np.ndarray, scale_m: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Planar UVs for box-like meshes (tables, floors, walls, boxes), in units of `scale_m` metres.

    Each face is projected along the axis of its normal's largest component: +-z faces use (x, y),
    +-x faces (y, z), +-y faces (x, z), so a texture repeats every `scale_m` metres on every side.
    Vertices shared by faces of different axes are duplicated.
    Returns (vertices (V', 3), faces (F, 3), uv (V', 2) float32, index (V',) int64: the source vertex
    of each new vertex, e.g. to carry colours: colors[index]).
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    tri = v[f]
    axis = np.argmax(np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])), axis=1)
    key = f * 3 + axis[:, None]
    uniq, inverse = np.unique(key.reshape(-1), return_inverse=True)
    index, ax = uniq // 3, uniq % 3
    p = v[index] / float(scale_m)
    uv = np.where((ax == 2)[:, None], p[:, [0, 1]], np.where((ax == 0)[:, None], p[:, [1, 2]], p[:, [0, 2]]))
    return v[index], inverse.reshape(-1, 3), uv.astype(np.float32), index


# --------------------------------------------------------------------------
# object tiles (each painter fills one TILE_H x TILE_W tile)
# --------------------------------------------------------------------------


def _tile(color) -> np.ndarray:
    return np.broadcast_to(np.asarray(color, np.float32), (TILE_H, TILE_W, 3)).copy()


def _text_lines(img: np.ndarray, rng: np.random.Generator, y0: float, y1: float, ink, x0: float = 0.12, x1: float = 0.88):
    """Rows of dark dashes between heights y0..y1 (shares of the tile, 0 = top), like small print."""
    h, w = img.shape[:2]
    rows = np.arange(int(y0 * h), int(y1 * h), 5)
    for r in rows:
        x = int(x0 * w)
        while x < int(x1 * w):
            n = int(rng.integers(3, 10))
            img[r:r + 2, x:min(x + n, int(x1 * w))] = ink
            x += n + int(rng.integers(2, 4))


def cover_tiles(rng: np.random.Generator, color) -> dict[tuple[int, int], np.ndarray]:
    """Book / notebook: printed front cover (+z), plain back (-z), spine (-x), page edges elsewhere."""
    c = np.asarray(color, np.float32)
    front = _tile(c)
    accent = np.asarray(rng.integers(0, 256, 3), np.float32)
    band = slice(int(TILE_H * rng.uniform(0.15, 0.3)), int(TILE_H * rng.uniform(0.4, 0.5)))
    front[band, 8:-8] = 0.5 * c + 0.5 * accent
    ink = (250, 250, 245) if c.mean() < 128 else (25, 25, 30)
    _text_lines(front, rng, band.start / TILE_H + 0.04, band.stop / TILE_H - 0.04, ink, 0.2, 0.8)
    _text_lines(front, rng, 0.8, 0.9, ink, 0.3, 0.7)
    spine = _tile(0.8 * c)
    _text_lines(spine, rng, 0.3, 0.7, ink, 0.35, 0.65)
    pages = _tile((236, 232, 220)) * (0.97 + 0.05 * (np.arange(TILE_H) % 3 == 0))[:, None, None]
    return {(2, 1): front, (2, -1): _tile(c), (0, -1): spine, (0, 1): pages, (1, 1): pages.copy(), (1, -1): pages.copy()}


def label_tiles(rng: np.random.Generator, color, band=(0.0, 1.0), metal=(190, 192, 198)) -> dict[tuple[int, int], np.ndarray]:
    """Can / bottle: a printed label round the side tiles between heights `band` (shares of the
    height, 0 = bottom), the part's colour elsewhere; metal ends for cans."""
    c = np.asarray(color, np.float32)
    label = np.asarray(rng.integers(30, 240, 3), np.float32)
    second = np.asarray(rng.integers(0, 256, 3), np.float32)
    out = {}
    lo, hi = int(TILE_H * (1 - band[1])), int(TILE_H * (1 - band[0]))  # image rows (row 0 = top = high z)
    for k, key in enumerate(((0, 1), (1, 1), (0, -1), (1, -1))):
        t = _tile(c)
        t[lo:hi] = label
        stripe = slice(lo + int(0.62 * (hi - lo)), lo + int(0.75 * (hi - lo)))
        t[stripe] = second
        if k % 2 == 0:  # a logo disc on two opposite sides
            yy, xx = np.mgrid[0:TILE_H, 0:TILE_W]
            cy, r = lo + 0.35 * (hi - lo), 0.18 * (hi - lo)
            t[(yy - cy) ** 2 + (xx - TILE_W / 2) ** 2 < r * r] = second
        ink = (250, 250, 245) if label.mean() < 128 else (25, 25, 30)
        _text_lines(t, rng, (lo + 0.5 * (hi - lo)) / TILE_H, (lo + 0.6 * (hi - lo)) / TILE_H, ink)
        out[key] = t
    out[(2, 1)] = _tile(metal)
    out[(2, -1)] = _tile(metal)
    return out


def wood_tiles(rng: np.random.Generator, color) -> dict[tuple[int, int], np.ndarray]:
    """Cutting board: wood grain on every side, along the board's long axis."""
    img = wood_texture(rng, ATLAS, base=color).astype(np.float32)
    return {key: img[:TILE_H, :TILE_W].copy() if key[0] != 0 else np.transpose(img[:TILE_W, :TILE_H], (1, 0, 2)).copy()
            for key in TILE_ORDER}


def print_tiles(rng: np.random.Generator, color) -> dict[tuple[int, int], np.ndarray]:
    """File box / cardboard box: printed sides (a label panel, a band, small print), plain top/bottom."""
    c = np.asarray(color, np.float32)
    out = {}
    for key in TILE_ORDER:
        t = _tile(c)
        if key[0] != 2:
            panel = (slice(int(TILE_H * 0.2), int(TILE_H * 0.45)), slice(int(TILE_W * 0.2), int(TILE_W * 0.8)))
            t[panel] = (245, 245, 240)
            _text_lines(t, rng, 0.25, 0.4, (30, 30, 35), 0.25, 0.75)
            t[int(TILE_H * 0.85):int(TILE_H * 0.9)] = 0.6 * c
        out[key] = t
    return out


def screen_tiles(rng: np.random.Generator, color) -> dict[tuple[int, int], np.ndarray]:
    """Device screens: a dark panel showing an interface (a bar, tiles of colour), on every tile."""
    out = {}
    for key in TILE_ORDER:
        t = _tile((14, 16, 22))
        if rng.random() < 0.7:  # switched on
            top = np.asarray(rng.integers(20, 80, 3), np.float32)
            t[:] = top * (0.6 + 0.4 * np.linspace(1, 0, TILE_H))[:, None, None]
            t[4:12, 6:-6] = (200, 200, 205)
            for _ in range(int(rng.integers(3, 7))):
                y, x = int(rng.integers(16, TILE_H - 24)), int(rng.integers(6, TILE_W - 26))
                t[y:y + 16, x:x + 20] = rng.integers(60, 250, 3)
        out[key] = t
    return out


def atlas(tiles: dict[tuple[int, int], np.ndarray], strip_colors: np.ndarray) -> np.ndarray:
    """(ATLAS, ATLAS, 3) uint8: the six tiles (missing ones black) and the colour strip, block k =
    strip_colors[k] (at most ATLAS // STRIP colours)."""
    img = np.zeros((ATLAS, ATLAS, 3), np.uint8)
    for i, key in enumerate(TILE_ORDER):
        if key in tiles:
            col, row = i % 3, i // 3
            img[row * TILE_H:(row + 1) * TILE_H, col * TILE_W:(col + 1) * TILE_W] = _to_u8(tiles[key])
    for k, c in enumerate(np.asarray(strip_colors, np.uint8)[: ATLAS // STRIP]):
        img[k * STRIP:(k + 1) * STRIP, ATLAS - STRIP:] = c
    return img


def strip_uv(k: int) -> tuple[float, float]:
    """UV of the centre of colour block k."""
    return (ATLAS - STRIP / 2) / ATLAS, 1.0 - (k * STRIP + STRIP / 2) / ATLAS


def tile_uv(points: np.ndarray, axis: np.ndarray, sign: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N, 2) float32 UVs of points projected along (axis, sign) into their tiles; `lo`/`hi` the box the
    projection is normalised to. Seen from outside, u runs right and v up on every side."""
    span = np.maximum(hi - lo, 1e-9)
    q = (points - lo) / span  # 0..1 per axis
    a = np.where(axis == 0, q[:, 1], q[:, 0])  # horizontal coordinate
    b = np.where(axis == 2, q[:, 1], q[:, 2])  # vertical coordinate
    flip = ((axis == 0) & (sign < 0)) | ((axis == 1) & (sign > 0)) | ((axis == 2) & (sign < 0))
    a = np.where(flip, 1.0 - a, a)
    tile = np.array([TILE_ORDER.index((int(x), int(s))) for x, s in zip(axis, sign, strict=True)], np.int64)
    col, row = tile % 3, tile // 3
    inset = 1.0
    px = col * TILE_W + inset + a * (TILE_W - 2 * inset)
    py = row * TILE_H + inset + (1.0 - b) * (TILE_H - 2 * inset)  # image row, 0 = top
    return np.column_stack([px / ATLAS, 1.0 - py / ATLAS]).astype(np.float32)


#: Object painters by name: (rng, base colour of the textured part) -> {(axis, sign): tile}.
PAINTERS = {
    "cover": cover_tiles,
    "label": label_tiles,
    "bottle_label": lambda rng, c: label_tiles(rng, c, band=(0.25, 0.6), metal=c),
    "wood": wood_tiles,
    "print": print_tiles,
    "screen": screen_tiles,
}
