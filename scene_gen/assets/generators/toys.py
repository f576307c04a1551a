"""Procedural generators: toys and games (chessboard, doll).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._misc_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._misc_helpers import (
    FABRIC,
    _capsule,
    _cyl,
    _dedupe,
    _ellipsoid,
    _fill,
    _fit_xy,
    _hexas,
    _hull,
    _mean_h,
    _paint,
    _pick,
    _rounded_box,
    _sphere_pts,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import factor, finalize, revolve, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width


def _boxes(lo: np.ndarray, hi: np.ndarray) -> trimesh.Trimesh:
    """One mesh of several disjoint axis-aligned boxes (lo, hi: (n, 3))."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    g = np.stack([lo, hi], axis=1)  # (n, 2, 3)
    c = np.empty((len(lo), 2, 2, 2, 3))
    for ix in (0, 1):
        for iy in (0, 1):
            for iz in (0, 1):
                c[:, ix, iy, iz] = np.column_stack([g[:, ix, 0], g[:, iy, 1], g[:, iz, 2]])
    return _hexas(c)
WOOD = [(200, 160, 110), (170, 120, 70), (215, 185, 140)]
SKIN = [(240, 200, 170), (210, 160, 120), (150, 100, 70)]
HAIR = [(60, 40, 20), (230, 200, 120), (20, 20, 20), (160, 80, 30)]


# --------------------------------------------------------------------------
# chessboard
# --------------------------------------------------------------------------


def _piece_profile(rb: float, h: float, kind: str) -> np.ndarray:
    """(r, z) revolve profile of a simple chess piece with base radius rb and height h."""
    if kind == "pawn":
        head_r = 0.55 * rb
        body = [(0.0, 0.0), (rb, 0.0), (rb, 0.1 * h), (0.75 * rb, 0.2 * h), (0.4 * rb, 0.45 * h), (0.6 * rb, 0.55 * h), (0.3 * rb, 0.6 * h)]
        zc = h - head_r
    elif kind == "rook":
        return np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.12 * h), (0.7 * rb, 0.25 * h), (0.6 * rb, 0.7 * h),
                         (0.8 * rb, 0.78 * h), (0.8 * rb, h), (0.0, h)])
    else:  # king / queen / bishop: tall body with a collar and a ball/knob top
        head_r = 0.35 * rb
        body = [(0.0, 0.0), (rb, 0.0), (rb, 0.08 * h), (0.7 * rb, 0.16 * h), (0.38 * rb, 0.55 * h), (0.7 * rb, 0.62 * h),
                (0.35 * rb, 0.68 * h), (0.55 * rb, 0.8 * h)]
        zc = h - head_r
    a = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 7)[1:]
    head = np.column_stack([head_r * np.cos(a), zc + head_r * np.sin(a)])
    head[-1, 0] = 0.0
    prof = np.vstack([np.array(body), head])
    # drop head points inside the body's last radius step
    return _dedupe(prof)


@register_generator("chessboard")
def generate_chessboard(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Square chessboard: slab with 32 raised dark squares, usually with pieces on it.

    With probability 0.25 a closed chess box (thick slab, height = the sampled
    height, no pieces); otherwise a 12-30 mm board with 3-8 revolved pieces
    (the tallest is a king reaching the sampled height) on random squares.
    Varies: side (square, yaw-averaged width factor), border width, thickness,
    chequer relief, piece count, types, positions and colours.
    """
    side = rectangle_sides_for_mean_width(_mean_h(mean_size) * factor(rng), 1.0)[0]
    height = mean_size[2] * factor(rng)
    is_box = rng.random() < 0.25
    tb = height if is_box else uniform(rng, 0.012, 0.03)
    border = side * uniform(rng, 0.03, 0.08)
    sq = (side - 2 * border) / 8.0
    relief = uniform(rng, 0.0004, 0.0012)
    gap = 0.06 * sq
    half = 0.5 * side
    parts = [_rounded_box((-half, -half, 0.0), (half, half, tb), min(0.003, 0.2 * tb))]
    dark = [(-half + border + i * sq, -half + border + j * sq) for i in range(8) for j in range(8) if (i + j) % 2 == 0]
    d0 = np.array(dark)
    parts.append(_boxes(np.column_stack([d0 + gap, np.full(32, tb - 0.001)]),
                        np.column_stack([d0 + sq - gap, np.full(32, tb + relief)])))
    pieces = []
    if not is_box:
        n = int(rng.integers(3, 9))
        cells = rng.choice(64, size=n, replace=False)
        hk = height - tb
        kinds = ["king"] + [str(rng.choice(["pawn", "pawn", "rook", "queen"])) for _ in range(n - 1)]
        rel = {"king": 1.0, "queen": 0.9, "rook": 0.6, "pawn": 0.5}
        for cell, kind in zip(cells, kinds, strict=True):
            i, j = divmod(int(cell), 8)
            cx = -half + border + (i + 0.5) * sq + uniform(rng, -0.05, 0.05) * sq
            cy = -half + border + (j + 0.5) * sq + uniform(rng, -0.05, 0.05) * sq
            rb = sq * uniform(rng, 0.3, 0.38)
            h = hk * rel[kind] * (1.0 if kind == "king" else uniform(rng, 0.9, 1.05))
            prof = _piece_profile(rb, h + 0.001, "queen" if kind == "king" else kind)
            pc = revolve(prof, sections=14)
            pc.apply_translation((cx, cy, tb - 0.001))
            parts.append(pc)
            pieces.append((cx, cy, rb, bool(rng.random() < 0.5)))
    board = finalize(_union(parts))
    v = board.vertices
    col = _fill(board, _pick(rng, WOOD))
    darkc = np.array((90, 55, 30), dtype=np.uint8)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    on_top = z > tb + 1e-6
    for x0, y0 in dark:
        col[on_top & (x > x0) & (x < x0 + sq) & (y > y0) & (y < y0 + sq) & (z < tb + relief + 1e-6)] = darkc
    for cx, cy, rb, black in pieces:
        m = on_top & ((x - cx) ** 2 + (y - cy) ** 2 < (1.05 * rb) ** 2)
        col[m] = (30, 30, 30) if black else (235, 225, 200)
    return _paint(board, col)


# --------------------------------------------------------------------------
# doll
# --------------------------------------------------------------------------


@register_generator("doll")
def generate_doll(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A standing doll facing -y: head (optional hair and bun), neck, torso, arms, legs, feet.

    Sub-types: trousers/bare legs, a knee-length dress, or a floor-length gown
    (the doll stands on its hem); optionally on a round display base.
    Varies: height (size factor), head-to-height ratio (3.8-6.5, baby doll to
    fashion doll), shoulder and hip width, arm angle, limb thickness, leg
    spread, dress flare and length, hair, colours; the footprint is scaled to
    the yaw-averaged width.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    hr = uniform(rng, 3.8, 6.5)
    base_t = uniform(rng, 0.006, 0.012) if rng.random() < 0.25 else 0.0
    hh = height / hr  # head height
    h_body = height - base_t
    head_c = (0.0, 0.0, height - 0.5 * hh)
    z_neck = height - hh
    sw = hh * uniform(rng, 0.65, 0.9)  # shoulder half-width
    hip = sw * uniform(rng, 0.65, 0.85)
    leg_frac = float(np.clip(0.3 + 0.045 * (hr - 4.0) + uniform(rng, -0.03, 0.03), 0.28, 0.5))
    z_hip = base_t + h_body * leg_frac
    z_sh = z_neck - 0.25 * hh
    td = sw * uniform(rng, 0.45, 0.6)
    parts = [_ellipsoid(head_c, (0.42 * hh, 0.45 * hh, 0.5 * hh), fine=True)]
    parts.append(_cyl((0, 0, z_sh), (0, 0, z_neck + 0.3 * hh), 0.16 * hh, 10))
    torso_pts = np.vstack([
        _sphere_pts((0, 0, z_sh - 0.1 * hh), (sw, td, 0.2 * hh)),
        _sphere_pts((0, 0, z_hip + 0.1 * hh), (hip, td * 0.95, 0.25 * hh)),
    ])
    parts.append(_hull(torso_pts))
    ar = hh * uniform(rng, 0.11, 0.16)
    arm_len = (height - base_t) * uniform(rng, 0.3, 0.36)
    arm_ang = math.radians(uniform(rng, 5.0, 25.0))
    for sx in (-1, 1):
        sh = np.array((sx * (sw - 0.8 * ar), 0.0, z_sh - 0.8 * ar))
        hand = sh + arm_len * np.array((sx * math.sin(arm_ang), -0.12, -math.cos(arm_ang)))
        parts.append(_capsule(sh, hand, ar, 1.15 * ar))
    style = rng.choice(["legs", "dress", "gown"], p=[0.45, 0.4, 0.15])
    lr = hh * uniform(rng, 0.14, 0.2)
    foot_h = 1.6 * lr
    foot_len = uniform(rng, 0.7, 1.0) * hh
    spread = uniform(rng, 0.0, 0.4) * hip
    if style != "gown":
        for sx in (-1, 1):
            top = (sx * 0.5 * hip, 0.0, z_hip + 0.1 * hh)
            ankle = (sx * (0.5 * hip + spread * 0.3), -0.1 * foot_len, base_t + foot_h)
            parts.append(_capsule(top, ankle, lr * 1.1, lr * 0.85))
            parts.append(_ellipsoid((ankle[0], -0.35 * foot_len, base_t + 0.5 * foot_h),
                                    (1.05 * lr, 0.5 * foot_len + lr, 0.5 * foot_h)))
    if style != "legs":
        z_waist = z_hip + 0.35 * (z_sh - z_hip)
        z_hem = base_t if style == "gown" else z_hip - uniform(rng, 0.2, 0.6) * (z_hip - base_t)
        r_hem = sw * uniform(rng, 1.0, 1.7) if style == "dress" else sw * uniform(rng, 1.2, 1.8)
        prof = np.array([(0.0, z_hem), (r_hem, z_hem), (r_hem * 0.97, z_hem + 0.004), (0.75 * hip, z_waist), (0.0, z_waist)])
        skirt = revolve(prof, sections=24)
        skirt.apply_transform(np.diag([1.0, 0.7, 1.0, 1.0]))
        parts.append(skirt)
    hair = rng.random() < 0.8
    if hair:
        parts.append(_ellipsoid((0.0, 0.07 * hh, head_c[2] + 0.06 * hh), (0.46 * hh, 0.47 * hh, 0.48 * hh)))
        if rng.random() < 0.4:
            parts.append(_ellipsoid((0.0, 0.5 * hh, head_c[2] + 0.05 * hh), (0.2 * hh, 0.2 * hh, 0.2 * hh)))
    if base_t > 0:
        rb = max(sw * 1.2, foot_len)
        parts.append(_cyl((0, -0.2 * foot_len, 0.0), (0, -0.2 * foot_len, base_t + 0.002), rb, 24))
    doll = finalize(_union(parts))
    _fit_xy(doll, target_w)
    finalize(doll)
    z = doll.vertices[:, 2]
    skin, cloth = _pick(rng, SKIN), _pick(rng, FABRIC)
    col = _fill(doll, cloth)
    x_abs = np.abs(doll.vertices[:, 0])
    sw_s = sw * (doll.extents[0] / max(doll.extents[0], 1e-9))
    col[z > z_neck - 0.1 * hh] = skin
    col[(z < z_sh) & (z > z_hip) & (x_abs > 0.9 * sw_s)] = skin
    if hair:
        col[(z > head_c[2]) & (doll.vertices[:, 1] > doll.bounds[0, 1] + 0.55 * doll.extents[1])] = _pick(rng, HAIR)
    col[z < base_t + foot_h * 1.2] = (40, 30, 30)
    return _paint(doll, col)
