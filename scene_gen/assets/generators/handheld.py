"""Procedural generators: handheld devices (camera, remote control, phone, calculator, charger).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._device_helpers`.
"""

from __future__ import annotations

import numpy as np
import trimesh

from scene_gen.assets.generators._device_helpers import (
    _TO_AXIS,
    BLACK,
    DARK,
    GREY,
    SCREEN,
    SILVER,
    WHITE,
    _box,
    _boxes,
    _cut,
    _cyl,
    _fit,
    _frustum,
    _paint,
    _pick,
    _place,
    _rbox,
    _union,
    _variant,
    _xf,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import revolve, uniform

# --------------------------------------------------------------------------
# camera
# --------------------------------------------------------------------------


@register_generator("camera")
def generate_camera(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A camera: rounded body, hand grip, lens barrel, viewfinder hump and top controls.

    Sub-types: DSLR (p = 0.6; deep grip, prism hump, long stepped lens) or mirrorless/compact
    (small or no hump, shallow grip, short lens).  Parts: body, grip on the +x side protruding
    to the front, revolved lens barrel along -y with mount ring, zoom ring and a recessed front
    glass, hump above the lens, shutter button and mode dial.  Varies: body size ratios, grip
    size, lens radius/length/steps, hump size, colours.
    """
    dslr = rng.random() < 0.6
    w = 0.13
    h = w * uniform(rng, 0.6, 0.75)
    d = w * uniform(rng, 0.38, 0.55) if dslr else w * uniform(rng, 0.28, 0.4)
    body = _rbox(w, d, h, r=uniform(rng, 0.006, 0.014), bevel=uniform(rng, 0.003, 0.008), steps=1)
    gw = w * uniform(rng, 0.18, 0.26)
    gp = d * (uniform(rng, 0.35, 0.7) if dslr else uniform(rng, 0.1, 0.3))
    grip = _rbox(gw, d + gp, h * uniform(rng, 0.8, 0.95), r=0.45 * gw, bevel=0.004, steps=1,
                 center=(0.5 * w - 0.5 * gw - 0.002, -0.5 * gp))
    lx = -w * uniform(rng, 0.0, 0.1)
    lz = h * uniform(rng, 0.45, 0.52)
    rl = min(h * (uniform(rng, 0.33, 0.42) if dslr else uniform(rng, 0.25, 0.36)), lz - 0.002)
    ll = (d * uniform(rng, 1.0, 2.0) if dslr else d * uniform(rng, 0.5, 1.2)) + 0.5 * d
    r2 = rl * uniform(rng, 0.85, 1.0)
    rg = 0.75 * r2
    gd = uniform(rng, 0.002, 0.006)
    lens_prof = np.array([(0.0, 0.0), (rl * 1.05, 0.0), (rl * 1.05, 0.5 * d + 0.006), (rl, 0.5 * d + 0.008),
                          (rl, 0.5 * d + 0.5 * (ll - 0.5 * d)), (r2, 0.5 * d + 0.55 * (ll - 0.5 * d)), (r2, ll),
                          (rg, ll), (rg, ll - gd), (0.0, ll - gd)])
    lens = _place(revolve(lens_prof, 28), "-y", (lx, 0.0, lz))
    parts = [body, grip, lens]
    if dslr or rng.random() < 0.4:
        hw = w * uniform(rng, 0.28, 0.4)
        hh = h * uniform(rng, 0.15, 0.25) * (1.0 if dslr else 0.6)
        hdp = d * uniform(rng, 0.6, 0.9)
        parts.append(_frustum(hw, hdp, hw * 0.6, hdp * 0.7, h - 0.004, h + hh, 0.004, 0.003, center=(lx, 0.0)))
    parts.append(_cyl(w * 0.035, h - 0.003, h + 0.004, 12).apply_translation((0.5 * w - 0.5 * gw, -0.15 * d, 0.0)))
    parts.append(_cyl(w * 0.07, h - 0.003, h + 0.006, 20).apply_translation((-0.32 * w, 0.0, 0.0)))
    cam = _union(parts)
    body_c = _pick(rng, (BLACK, BLACK, DARK, SILVER))

    def paint(v):
        front = v[:, 1] < -0.5 * d - 0.012
        rr = np.hypot(v[:, 0] - lx, v[:, 2] - lz)
        glass = (v[:, 1] > -ll + 0.5 * gd) & (v[:, 1] < -ll + 1.5 * gd) & (rr < rg + 1e-4)
        return _paint(v, body_c, [(front & (rr < rl * 1.1), (20, 20, 22)), (glass, (40, 50, 70))])

    return _fit(cam, rng, mean_size, paint)


# --------------------------------------------------------------------------
# remote control
# --------------------------------------------------------------------------


@register_generator("remote_control")
def generate_remote_control(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A TV/media remote: a thin rounded bar (long side along y) with buttons on top.

    Parts: body bar with rounded edges (optionally slightly wedged), a round power button near the
    top end, a d-pad (ring + centre button, p = 0.7), a grid of small rectangular buttons (3 cols x
    3-6 rows).  Varies: aspect (2.2-3.0), thickness, corner radius,
    button size/height/grid, d-pad, colours.
    """
    length = 0.17
    w = length / uniform(rng, 2.2, 3.0)
    t = uniform(rng, 0.014, 0.02)
    slope = uniform(rng, -0.02, 0.02)
    body = _rbox(w, length, t, r=w * uniform(rng, 0.15, 0.45), bevel=uniform(rng, 0.002, 0.005), slope=slope)

    def top(y):
        return t + slope * (y + 0.5 * length)

    bh = uniform(rng, 0.0015, 0.004)
    parts = [body]
    y = 0.5 * length - w * 0.35
    pr = w * 0.1
    parts.append(_cyl(pr, 0, 1, 16).apply_transform(np.diag([1, 1, bh + 0.003, 1])).apply_translation(
        (0.25 * w, y, top(y) - 0.003 - 0.01 * abs(slope))))
    y -= w * 0.45
    if rng.random() < 0.7:
        rd = w * uniform(rng, 0.28, 0.36)
        y -= rd
        ring = _cyl(rd, top(y) - 0.004, top(y) + bh, 24)
        ring = _cut(ring, [_cyl(0.62 * rd, top(y) - 0.01, top(y) + 0.1, 24)])
        centre = _cyl(0.45 * rd, top(y) - 0.004, top(y) + bh, 20)
        parts += [_xf(ring, trimesh.transformations.translation_matrix((0, y, 0))), centre.apply_translation((0, y, 0))]
        y -= rd + w * 0.12
    rows = int(rng.integers(3, 7))
    bw = w * uniform(rng, 0.16, 0.22)
    pitch = w * uniform(rng, 0.24, 0.28)
    lo, hi = [], []
    for r_ in range(rows):
        yy = y - r_ * pitch * 0.8
        if yy < -0.5 * length + 0.5 * w:
            break
        for c in (-1, 0, 1):
            lo.append((c * pitch - 0.5 * bw, yy - 0.3 * bw, top(yy - 0.3 * bw) - 0.003))
            hi.append((c * pitch + 0.5 * bw, yy + 0.3 * bw, top(yy + 0.3 * bw) + bh))
    if lo:
        parts.append(_boxes(lo, hi))
    rem = _union(parts)
    body_c, btn = _pick(rng, ((BLACK, DARK), (DARK, GREY), (SILVER, BLACK), (WHITE, GREY), (BLACK, (200, 40, 40))))

    def paint(v):
        return _paint(v, body_c, [(v[:, 2] > top(v[:, 1]) + 2e-4, btn)])

    return _fit(rem, rng, mean_size, paint, w_mult=1.01)


# --------------------------------------------------------------------------
# phone
# --------------------------------------------------------------------------


@register_generator("phone")
def generate_phone(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A smartphone lying flat (long side along y), face up or face down.

    Parts: a slab with rounded corners and rounded edges; face up (p = 0.5): recessed dark screen
    and an earpiece slot; face down: a camera bump (rounded square island near a top corner or a
    full-width bar) with 1-3 raised lens rings.  Varies: aspect (1.85-2.05), thickness, corner and
    edge radii, bezel, bump shape/size/height, lens count, colours.
    """
    length = 0.15
    w = length / uniform(rng, 1.85, 2.05)
    t = uniform(rng, 0.007, 0.011)
    rc = w * uniform(rng, 0.08, 0.16)
    col = _pick(rng, (BLACK, DARK, SILVER, WHITE, (40, 60, 100), (180, 150, 140)))
    face_up = rng.random() < 0.5
    bev = t * (uniform(rng, 0.15, 0.3) if face_up else uniform(rng, 0.2, 0.45))
    slab = _rbox(w, length, t, r=rc, bevel=bev, steps=2)
    if face_up:
        bz = max(w * uniform(rng, 0.02, 0.06), bev + 0.0004)
        screen = _rbox(w - 2 * bz, length - 2 * bz, 0.01, r=max(rc - bz, 0.002), z0=t - 0.0004)
        slot = _box((-0.12 * w, 0.5 * length - 0.6 * bz - 0.0006, t - 0.0008),
                    (0.12 * w, 0.5 * length - 0.6 * bz + 0.0006, t + 0.01))
        ph = _cut(slab, [screen, slot] if bz > 0.003 else [screen])

        def paint(v):
            scr = (v[:, 2] < t - 2e-4) & (v[:, 2] > t - 6e-4)
            scr &= (np.abs(v[:, 0]) < 0.5 * w - bz + 1e-4) & (np.abs(v[:, 1]) < 0.5 * length - bz + 1e-4)
            return _paint(v, col, [(scr, SCREEN)])
    else:
        bhgt = uniform(rng, 0.001, 0.0025)
        if rng.random() < 0.7:
            bs = w * uniform(rng, 0.3, 0.48)
            cx, cy = -0.5 * w + 0.06 * w + 0.5 * bs, 0.5 * length - 0.06 * w - 0.5 * bs
            bump = _rbox(bs, bs * uniform(rng, 1.0, 1.3), bhgt + 0.001, r=0.25 * bs, bevel=0.0005,
                         center=(cx, cy), z0=t - 0.001, bottom=False)
            nl = int(rng.integers(1, 4))
            offs = [(0.0, 0.0)] if nl == 1 else [(-0.22 * bs, 0.22 * bs), (0.22 * bs, -0.22 * bs), (-0.22 * bs, -0.22 * bs)][:nl]
            rl = (0.2 if nl > 1 else 0.32) * bs
        else:
            bs = w * uniform(rng, 0.22, 0.3)
            cx, cy = 0.0, 0.5 * length - 0.05 * w - 0.5 * bs
            bump = _rbox(w * 0.9, bs, bhgt + 0.001, r=0.45 * bs, bevel=0.0005, center=(cx, cy), z0=t - 0.001,
                         bottom=False)
            offs = [(-0.25 * w, 0.0), (0.0, 0.0), (0.25 * w, 0.0)][: int(rng.integers(1, 4))]
            rl = 0.32 * bs
        lenses = [_cyl(rl, t + bhgt - 0.0005, t + bhgt + 0.0007, 16).apply_translation((cx + ox, cy + oy, 0.0))
                  for ox, oy in offs]
        ph = _union([slab, bump] + lenses)

        def paint(v):
            return _paint(v, col, [(v[:, 2] > t + bhgt + 1e-4, SCREEN)])

    return _fit(ph, rng, mean_size, paint, w_mult=1.015)


# --------------------------------------------------------------------------
# calculator
# --------------------------------------------------------------------------


@register_generator("calculator")
def generate_calculator(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A pocket/scientific (p = 0.45) or desk (p = 0.55) calculator lying flat, keys towards the user.

    Parts: a rounded slab (desk type wedged, higher at the back), a recessed display window near the
    back, an optional solar strip (desk), and a grid of raised keys (desk 4-5 x 5-6, scientific
    5-6 x 7-9, 12-face boxes overlapping the slab).  Varies: aspect, thickness, wedge, display size,
    key grid, gaps and height, colours.  Long side along y.
    """
    sci = rng.random() < 0.45
    length = 0.17
    w = length / (uniform(rng, 1.75, 2.05) if sci else uniform(rng, 1.2, 1.5))
    t = uniform(rng, 0.008, 0.014) if sci else uniform(rng, 0.01, 0.02)
    slope = 0.0 if sci else uniform(rng, 0.0, 0.08)
    slab = _rbox(w, length, t, r=w * uniform(rng, 0.04, 0.12), bevel=uniform(rng, 0.001, 0.003), slope=slope)

    def top(y):
        return t + slope * (y + 0.5 * length)

    m = w * uniform(rng, 0.06, 0.1)
    disp_l = length * uniform(rng, 0.14, 0.22)
    y_disp = 0.5 * length - m - disp_l
    disp = _box((-0.5 * w + m, y_disp, top(y_disp) - 0.001), (0.5 * w - m, 0.5 * length - m, t + 0.2))
    slab = _cut(slab, [disp])
    cols = int(rng.integers(5, 7)) if sci else int(rng.integers(4, 6))
    rows = int(rng.integers(7, 10)) if sci else int(rng.integers(5, 7))
    y0 = -0.5 * length + m
    y1 = y_disp - m * 0.8
    pitch_x = (w - 2 * m) / cols
    pitch_y = (y1 - y0) / rows
    gap = min(pitch_x, pitch_y) * uniform(rng, 0.18, 0.32)
    kh = uniform(rng, 0.0015, 0.004)
    ix, iy = np.meshgrid(np.arange(cols), np.arange(rows))
    x_lo = -0.5 * w + m + ix.ravel() * pitch_x + 0.5 * gap
    y_lo = y0 + iy.ravel() * pitch_y + 0.5 * gap
    y_hi = y_lo + pitch_y - gap
    lo = np.column_stack([x_lo, y_lo, top(y_lo) - 0.0008])
    hi = np.column_stack([x_lo + pitch_x - gap, y_hi, top(y_hi) + kh])
    calc = _union([slab, _boxes(lo, hi)])
    body_c, key_c = _pick(rng, ((BLACK, DARK), (DARK, GREY), (SILVER, BLACK), (WHITE, GREY), (GREY, BLACK)))

    def paint(v):
        keys = v[:, 2] > top(v[:, 1]) + 2e-4
        window = (v[:, 1] > y_disp + 1e-4) & (v[:, 1] < 0.5 * length - m - 1e-4) & (np.abs(v[:, 0]) < 0.5 * w - m - 1e-4)
        window &= v[:, 2] < top(v[:, 1]) - 5e-4
        return _paint(v, body_c, [(keys, key_c), (window, (150, 165, 140))])

    return _fit(calc, rng, mean_size, paint)


# --------------------------------------------------------------------------
# charger
# --------------------------------------------------------------------------


@register_generator("charger")
def generate_charger(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A charger: wall-plug block with prongs up (p = 0.4) or sideways (p = 0.3), or a power bank.

    Plug block: rounded box with two flat blades (US) or two round pins (EU), and a USB port recess
    on the opposite face.  Power bank (p = 0.3): flat rounded slab with USB port recesses at one
    end and a row of LED dots.  Sub-types carry relative sizes (power bank wider and flatter;
    mixture-normalised).  Varies: block size, prong type/length/spacing, bank size, colours.
    """
    kind, wm, hm = _variant(rng, [(0.4, 1.0, 1.0), (0.3, 1.0, 1.25), (0.3, 1.5, 0.6)])
    col = _pick(rng, (WHITE, WHITE, BLACK, DARK, SILVER))
    if kind < 2:
        bw = uniform(rng, 0.035, 0.06)
        bd = bw * uniform(rng, 0.8, 1.2)
        bhgt = bw * uniform(rng, 0.5, 0.85)
        block = _rbox(bw, bd, bhgt, r=0.15 * bw, bevel=0.12 * bhgt, steps=2)
        pl = uniform(rng, 0.012, 0.019)
        eu = rng.random() < 0.4
        sp = bw * uniform(rng, 0.28, 0.4)
        prongs = []
        for sx in (-0.5, 0.5):
            if eu:
                prongs.append(_cyl(0.002, bhgt - 0.002, bhgt + pl, 12).apply_translation((sx * sp, 0.0, 0.0)))
            else:
                prongs.append(_box((sx * sp - 0.0008, -0.0032, bhgt - 0.002), (sx * sp + 0.0008, 0.0032, bhgt + pl)))
        port = _box((-0.006, -0.5 * bd - 0.01, 0.5 * bhgt - 0.0022), (0.006, -0.5 * bd + 0.008, 0.5 * bhgt + 0.0022))
        block = _cut(block, [port])
        ch = _union([block] + prongs)
        if kind == 1:  # prongs sideways: rotate so +z points to -y, rest on a side face
            ch = _xf(ch, _TO_AXIS["-y"])

        def paint(v):
            prong = v[:, 2] > bhgt + 1e-4 if kind == 0 else v[:, 1] < -bhgt - 1e-4
            return _paint(v, col, [(prong, SILVER)])
    else:
        bl = uniform(rng, 0.09, 0.14)
        bw = bl * uniform(rng, 0.45, 0.7)
        bt = uniform(rng, 0.014, 0.025)
        bank = _rbox(bw, bl, bt, r=0.2 * bw, bevel=0.35 * bt, steps=2)
        ports = [_box((x - 0.006, 0.5 * bl - 0.008, 0.5 * bt - 0.002), (x + 0.006, 0.5 * bl + 0.01, 0.5 * bt + 0.002))
                 for x in (-0.2 * bw, 0.2 * bw)]
        bank = _cut(bank, ports)
        leds = [_cyl(0.0012, bt - 0.001, bt + 0.0006, 8).apply_translation((x, 0.5 * bl - 0.02, 0.0))
                for x in np.linspace(-0.006, 0.006, 4)]
        ch = _union([bank] + leds)

        def paint(v):
            return _paint(v, col, [(v[:, 2] > bt + 1e-4, (60, 160, 255))])

    return _fit(ch, rng, mean_size, paint, w_mult=wm, h_mult=hm)
