"""Procedural generators: computing devices (keyboard, laptop, display, printer).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._device_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._device_helpers import (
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
    _xf,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import uniform


def _key_grid(rows, x0, x1, y0, pitch_y, gap, z_lo, z_hi_fn, row_pitch=None):
    """Boxes of a keyboard layout.  ``rows`` front to back, each a list of key widths in units;
    each row spans ``x0 .. x1``.  Returns (lo, hi) arrays; key tops at ``z_hi_fn(y_back)``."""
    lo, hi = [], []
    y = y0
    for r, row in enumerate(rows):
        py = pitch_y if row_pitch is None else row_pitch[r]
        units = float(sum(row))
        u = (x1 - x0) / units
        x = x0
        for kw in row:
            lo.append((x + 0.5 * gap, y + 0.5 * gap, z_lo(y)))
            hi.append((x + kw * u - 0.5 * gap, y + py - 0.5 * gap, z_hi_fn(y + py)))
            x += kw * u
        y += py
    return np.array(lo), np.array(hi)


_KB_ROWS = (
    [1.25, 1.25, 1.25, 6.25, 1.25, 1.25, 1.25, 1.25],
    [2.25] + [1.0] * 10 + [2.75],
    [1.75] + [1.0] * 11 + [2.25],
    [1.5] + [1.0] * 12 + [1.5],
    [1.0] * 13 + [2.0],
)
_KB_FN = [1.0] * 15


# --------------------------------------------------------------------------
# keyboard
# --------------------------------------------------------------------------


@register_generator("keyboard")
def generate_keyboard(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A compact computer keyboard: a rounded, slightly wedged base plate with a grid of raised keys.

    Parts: base plate (rounded corners, rounded top edge, top rising towards the back), optionally a
    shallow key well, and a standard 15-unit key layout of 12-face key boxes (space row, shift,
    caps, tab and number rows, plus a low function row with probability 0.6: 62 or 77 keys),
    overlapping the plate so the union is one solid.  Varies: key pitch, key gap and height,
    margins (the back strip), plate thickness, wedge slope, corner radius, well, colours.
    Long side along x.
    """
    u = 0.019
    fn = rng.random() < 0.7
    gap = u * uniform(rng, 0.1, 0.2)
    ms = u * uniform(rng, 0.3, 0.7)
    mf = u * uniform(rng, 0.4, 1.0)
    mb = u * uniform(rng, 0.8, 2.4)
    rows = list(_KB_ROWS) + ([_KB_FN] if fn else [])
    pitches = [u] * 5 + ([u * uniform(rng, 0.65, 0.8)] if fn else [])
    w = 15 * u + 2 * ms
    d = sum(pitches) + mf + mb
    tp = uniform(rng, 0.008, 0.016)
    use_well = rng.random() < 0.35
    slope = 0.0 if use_well else uniform(rng, 0.0, 0.06)
    hk = uniform(rng, 0.004, 0.009)
    plate = _rbox(w, d, tp, r=uniform(rng, 0.003, 0.012), bevel=uniform(rng, 0.0008, 0.003), slope=slope)
    y_front = -0.5 * d

    def top(y):
        return tp + slope * (y - y_front)

    well = None
    well_d = 0.0
    if use_well:
        well_d = uniform(rng, 0.0015, 0.003)
        e = 0.4 * ms
        yb = y_front + mf + sum(pitches) + 0.4 * mb
        well = _box((-0.5 * w + e, y_front + 0.5 * mf, tp - well_d), (0.5 * w - e, yb, tp + 0.2))
    lo, hi = _key_grid(
        rows, -0.5 * w + ms, 0.5 * w - ms, y_front + mf, u, gap,
        lambda y: top(y) - well_d - 0.0008, lambda y: top(y) + hk, row_pitch=pitches,
    )
    if well is not None:
        plate = _cut(plate, [well])
    kb = _union([plate, _boxes(lo, hi)])
    body, keys = _pick(rng, ((BLACK, DARK), (DARK, BLACK), (SILVER, WHITE), (WHITE, GREY), (SILVER, BLACK)))

    def paint(v):
        return _paint(v, body, [(v[:, 2] > top(v[:, 1]) + 2e-4, keys)])

    return _fit(kb, rng, mean_size, paint, w_mult=1.005)


# --------------------------------------------------------------------------
# laptop
# --------------------------------------------------------------------------


@register_generator("laptop")
def generate_laptop(
    rng: np.random.Generator, mean_size: tuple[float, float, float], lid_angle_deg: float | None = None
) -> trimesh.Trimesh:
    """An open laptop: base with keyboard well (+ keys) and touchpad, hinge barrel and a lid.

    The lid (with a recessed, dark-painted screen) is hinged at the back edge of the base and opened
    at ``lid_angle_deg`` between base and lid (sampled uniformly in 90-130 deg unless given; stored
    in ``mesh.metadata["lid_angle_deg"]``).  With probability 0.75 the well holds a 6 x 14-ish grid of
    chiclet keys, otherwise it is a plain recess.  Varies: aspect (1.38-1.55), base and lid
    thickness, lid length, well/touchpad size, corner radius, colours.  Scaled uniformly.
    """
    w = 0.31
    d = w / uniform(rng, 1.38, 1.55)
    tb = uniform(rng, 0.012, 0.02)
    tl = uniform(rng, 0.004, 0.008)
    lid_len = d * uniform(rng, 0.95, 1.0)
    theta = math.radians(uniform(rng, 90.0, 130.0) if lid_angle_deg is None else float(lid_angle_deg))
    rad = uniform(rng, 0.004, 0.012)
    base = _rbox(w, d, tb, r=rad, bevel=uniform(rng, 0.001, 0.003), steps=1)
    # keyboard well and touchpad
    kw = w * uniform(rng, 0.82, 0.9)
    k_front = -0.5 * d + d * uniform(rng, 0.4, 0.47)
    k_back = 0.5 * d - d * uniform(rng, 0.05, 0.09)
    wd = uniform(rng, 0.0008, 0.0016)
    well = _box((-0.5 * kw, k_front, tb - wd), (0.5 * kw, k_back, tb + 0.05))
    tw = w * uniform(rng, 0.3, 0.42)
    t_front = -0.5 * d + d * uniform(rng, 0.04, 0.07)
    t_back = k_front - d * uniform(rng, 0.04, 0.07)
    pad = _box((-0.5 * tw, t_front, tb - 0.0005), (0.5 * tw, t_back, tb + 0.05))
    base = _cut(base, [well, pad])
    parts = [base]
    keys_on = rng.random() < 0.75
    if keys_on:
        rows = [[1.0] * 3 + [5.5] + [1.0] * 5, [2.25] + [1.0] * 10 + [2.25], [1.75] + [1.0] * 11 + [1.75],
                [1.5] + [1.0] * 12 + [1.0], [1.0] * 13 + [1.5], [1.0] * 14]
        pitch = (k_back - k_front - 0.002) / 6
        lo, hi = _key_grid(rows, -0.5 * kw + 0.002, 0.5 * kw - 0.002, k_front + 0.001, pitch,
                           pitch * uniform(rng, 0.12, 0.22), lambda y: tb - wd - 0.0005,
                           lambda y: tb - 0.0002)
        parts.append(_boxes(lo, hi))
    # lid in its local frame: hinge edge at y = 0, screen face at z = 0 (facing -z when closed)
    lid = _rbox(w, lid_len, tl, r=rad, bevel=0.4 * tl, steps=1, center=(0.0, -0.5 * lid_len))
    bz = w * uniform(rng, 0.02, 0.045)
    sd = 0.0006
    screen = _box((-0.5 * w + bz, -lid_len + bz, -0.01), (0.5 * w - bz, -bz * uniform(rng, 1.3, 2.2), sd))
    hinge = np.array([0.0, 0.5 * d - 0.5 * tl, tb])
    rot = trimesh.transformations.rotation_matrix(-theta, (1.0, 0.0, 0.0))
    lid = _xf(_cut(lid, [screen]), trimesh.transformations.translation_matrix(hinge) @ rot)
    barrel = _place(_cyl(0.65 * tl, -0.42 * w, 0.42 * w, 12), "x", hinge)
    laptop = _union(parts + [lid, barrel])
    body = _pick(rng, (SILVER, GREY, DARK, BLACK, WHITE))
    keyc = BLACK if body != BLACK else DARK
    inv = np.linalg.inv(rot)[:3, :3]

    def paint(v):
        loc = (v - hinge) @ inv.T
        in_lid = (loc[:, 2] < sd + 1e-4) & (loc[:, 2] > sd - 1e-4) & (loc[:, 1] < -0.5 * bz)
        in_well = (np.abs(v[:, 0]) < 0.5 * kw - 1e-4) & (v[:, 1] > k_front + 1e-4) & (v[:, 1] < k_back - 1e-4)
        keys = in_well & (v[:, 2] > tb - wd + 1e-4) & (v[:, 2] < tb + 1e-4) if keys_on else in_well & (v[:, 2] < tb - 1e-4)
        return _paint(v, body, [(keys, keyc), (in_lid, SCREEN)])

    return _fit(laptop, rng, mean_size, paint, rigid=True, w_mult=0.983, h_mult=0.983,
                meta={"lid_angle_deg": math.degrees(theta)})


# --------------------------------------------------------------------------
# display
# --------------------------------------------------------------------------


@register_generator("display")
def generate_display(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desktop monitor: thin panel with a recessed screen, rear housing, neck and foot.

    Parts: panel (16:9 / 16:10 / 4:3 / 5:4 face, 1-3 % bezel, thickness 1.5-3 % of the width),
    a smaller rear housing box, tilted back 0-12 deg about its bottom edge; a vertical neck from
    the foot to the housing; a foot that is a rounded rectangle, a disc or a flat trapezoid.
    Varies: aspect, lift of the panel above the foot, tilt, thicknesses, neck size, foot type and
    size (depth 38-58 % of the width), colours.  Screen faces -y.
    """
    w = 0.5
    aspect = _pick(rng, (0.5625, 0.625, 0.75, 0.8))
    bez = w * uniform(rng, 0.01, 0.03)
    hp = w * aspect + 2 * bez
    tp = w * uniform(rng, 0.015, 0.03)
    lift = w * uniform(rng, 0.16, 0.36)
    tilt = math.radians(uniform(rng, 0.0, 12.0))
    hw, hh = w * uniform(rng, 0.4, 0.7), hp * uniform(rng, 0.45, 0.7)
    hd = w * uniform(rng, 0.02, 0.07)
    hz = hp * uniform(rng, 0.35, 0.5)  # housing centre height in the panel frame
    panel = _rbox(w, hp, tp, r=w * 0.01, bevel=0.3 * tp, steps=1)
    # panel built lying: x width, y height, z thickness -> rotate so z (thickness) points +y
    scr = _box((-0.5 * w + bez, -0.5 * hp + bez, -0.01), (0.5 * w - bez, 0.5 * hp - bez, 0.0008))
    panel = _cut(panel, [scr])
    housing = _frustum(hw, hh, hw * 0.85, hh * 0.85, tp - 0.002, tp + hd, 0.01, 0.008,
                       center=(0.0, hz - 0.5 * hp))
    grp = _union([panel, housing])
    # local: x, y = up (panel height, centred), z = back -> world: -x, y = z_local, z = y_local
    to_world = np.array([[-1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0.5 * hp], [0, 0, 0, 1]], dtype=np.float64)
    rot = trimesh.transformations.rotation_matrix(-tilt, (1.0, 0.0, 0.0))
    m = rot @ to_world
    ft = w * uniform(rng, 0.012, 0.03)
    grp = _xf(grp, trimesh.transformations.translation_matrix((0.0, 0.0, ft + lift)) @ m)
    # neck to the housing back
    c_back = m @ np.array([0.0, hz - 0.5 * hp, tp + hd, 1.0])
    c_back = c_back[:3] + (0.0, 0.0, ft + lift)
    nw = w * uniform(rng, 0.07, 0.16)
    nd = w * uniform(rng, 0.025, 0.05)
    ov = 0.006
    neck = _rbox(nw, nd, c_back[2] + 0.25 * hh * math.cos(tilt) - 0.5 * ft, r=0.3 * nd, bevel=0.0,
                 center=(0.0, c_back[1] - ov + 0.5 * nd), z0=0.5 * ft)
    fd = w * uniform(rng, 0.45, 0.65)
    y_c = c_back[1] - ov + 0.5 * nd - fd * uniform(rng, 0.0, 0.15)
    kind = int(rng.integers(3))
    if kind == 0:
        foot = _rbox(w * uniform(rng, 0.4, 0.65), fd, ft, r=w * uniform(rng, 0.02, 0.08), bevel=0.4 * ft,
                     center=(0.0, y_c))
    elif kind == 1:
        foot = _cyl(0.5 * fd, 0.0, ft, 32, r_top=0.5 * fd - 0.4 * ft)
        foot.apply_translation((0.0, y_c, 0.0))
    else:
        fw = w * uniform(rng, 0.5, 0.7)
        foot = _frustum(fw, fd, fw * 0.96, fd * 0.96, 0.0, ft, 0.02 * w, 0.02 * w, center=(0.0, y_c))
        front_cut = _box((-0.25 * fw, y_c - fd, -0.01), (0.25 * fw, y_c - 0.5 * fd + 0.15 * fd, 0.1))
        foot = _cut(foot, [front_cut]) if rng.random() < 0.5 else foot
    disp = _union([grp, neck, foot])
    body = _pick(rng, (BLACK, DARK, SILVER, WHITE))
    nrm_front = rot[:3, :3] @ np.array([0.0, -1.0, 0.0])
    origin = np.array([0.0, 0.0, ft + lift])

    def paint(v):
        s = (v - origin) @ nrm_front  # distance in front of the panel's front plane
        on_screen = (np.abs(s + 0.0008) < 2e-4) & (np.abs(v[:, 0]) < 0.5 * w - bez + 1e-4)
        return _paint(v, body, [(on_screen, SCREEN)])

    return _fit(disp, rng, mean_size, paint)


# --------------------------------------------------------------------------
# printer
# --------------------------------------------------------------------------


@register_generator("printer")
def generate_printer(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desktop inkjet/laser printer: box body with output slot, trays and control panel.

    Parts: rounded body box, a front paper-output slot (cut), an optional pull-out output tray below
    it, an optional rear input tray (slanted plate rising from the top back with a paper sheet), a
    scanner-lid seam groove (all-in-one, p = 0.5) and a control panel block with buttons on the
    top front.  Varies: body aspect/height, slot position/size, tray presence/length/angle, panel
    position, colours.
    """
    w = 0.42
    d = w / uniform(rng, 1.1, 1.45)
    hb = w * uniform(rng, 0.3, 0.45)
    body = _rbox(w, d, hb, r=uniform(rng, 0.005, 0.02), bevel=uniform(rng, 0.002, 0.006), steps=1)
    sw = w * uniform(rng, 0.55, 0.75)
    sz = hb * uniform(rng, 0.25, 0.5)
    sh = uniform(rng, 0.008, 0.02)
    slot = _box((-0.5 * sw, -0.5 * d - 0.01, sz), (0.5 * sw, -0.5 * d + d * uniform(rng, 0.15, 0.3), sz + sh))
    cutters = [slot]
    if rng.random() < 0.5:
        zs = hb * uniform(rng, 0.72, 0.85)
        cutters.append(_box((-0.6 * w, -0.6 * d, zs), (0.6 * w, 0.6 * d, zs + 0.002)))
        cutters[-1] = _cut(cutters[-1], [_box((-0.5 * w + 0.003, -0.5 * d + 0.003, zs - 0.01),
                                              (0.5 * w - 0.003, 0.5 * d - 0.003, zs + 0.01))])
    body = _cut(body, cutters)
    parts = [body]
    if rng.random() < 0.6:
        tl = d * uniform(rng, 0.2, 0.45)
        parts.append(_box((-0.45 * sw, -0.5 * d - tl, sz - 0.001), (0.45 * sw, -0.5 * d + 0.04, sz + 0.003)))
    if rng.random() < 0.6:
        tw = w * uniform(rng, 0.5, 0.7)
        tl = d * uniform(rng, 0.3, 0.55)
        ang = math.radians(uniform(rng, 50.0, 72.0))
        tray = _box((-0.5 * tw, 0.0, -0.002), (0.5 * tw, tl, 0.0025))
        sheet = _box((-0.45 * tw, 0.01, 0.0024), (0.45 * tw, tl * 0.9, 0.0034))
        place = trimesh.transformations.translation_matrix((0.0, 0.5 * d - d * uniform(rng, 0.15, 0.3), hb - 0.006))
        parts.append(_xf(_union([tray, sheet]), place @ trimesh.transformations.rotation_matrix(ang, (1, 0, 0))))
    pw = w * uniform(rng, 0.2, 0.4)
    px = (0.5 * w - 0.5 * pw - 0.02) * (1 if rng.random() < 0.5 else -1) if rng.random() < 0.7 else 0.0
    pd = d * uniform(rng, 0.12, 0.2)
    ph = uniform(rng, 0.006, 0.015)
    panel = _rbox(pw, pd, ph, r=0.004, center=(px, -0.5 * d + 0.5 * pd + 0.01), z0=hb - 0.002, slope=-0.3 * ph / pd)
    btn_x = px + pw * np.array([-0.3, -0.1, 0.1, 0.3])
    bl = np.column_stack([btn_x - 0.006, np.full(4, -0.5 * d + 0.5 * pd + 0.005), np.full(4, hb + 0.3 * ph)])
    parts += [panel, _boxes(bl, bl + (0.012, 0.008, 0.8 * ph))]
    pr = _union(parts)
    body_c, accent = _pick(rng, ((WHITE, GREY), (DARK, BLACK), (BLACK, DARK), (SILVER, DARK), ((225, 225, 215), DARK)))

    def paint(v):
        top_panel = (v[:, 2] > hb + 1e-4) & (v[:, 1] < 0.0) & (np.abs(v[:, 0] - px) < 0.5 * pw + 1e-4)
        return _paint(v, body_c, [(top_panel, accent)])

    return _fit(pr, rng, mean_size, paint)
