"""Procedural generators: audio devices (microphone, earphone, radio).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._device_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._device_helpers import (
    _TO_AXIS,
    BLACK,
    DARK,
    GREY,
    SILVER,
    WHITE,
    _ball,
    _box,
    _boxes,
    _cut,
    _cyl,
    _fit,
    _paint,
    _pick,
    _place,
    _rbox,
    _rod,
    _rrect,
    _sweep,
    _union,
    _variant,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import revolve, uniform

# --------------------------------------------------------------------------
# microphone
# --------------------------------------------------------------------------


@register_generator("microphone")
def generate_microphone(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desk microphone: weighted base, stem, optional yoke, and a capsule with a grille head.

    Parts: base (revolved domed disc, p = 0.75, or rounded square), vertical stem, a revolved
    capsule (cylindrical body, slightly narrower neck, rounded grille head) that is upright or
    tilted 10-35 deg towards the front on a joint ball.  Varies: base radius/thickness/shape, stem
    height and radius, capsule radius, length, head shape and tilt, colours.
    """
    rb = uniform(rng, 0.06, 0.08)
    tb = uniform(rng, 0.012, 0.025)
    if rng.random() < 0.75:
        base = revolve(np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.4 * tb), (0.7 * rb, tb), (0.0, 1.05 * tb)]), 32)
    else:
        base = _rbox(1.8 * rb, 1.8 * rb, tb, r=0.35 * rb, bevel=0.3 * tb)
    rs = uniform(rng, 0.005, 0.009)
    hs = uniform(rng, 0.05, 0.1)
    stem = _cyl(rs, tb - 0.003, tb + hs, 14)
    rc = uniform(rng, 0.018, 0.028)
    lc = uniform(rng, 0.06, 0.1)
    head = uniform(rng, 0.3, 0.55) * lc
    neck = rc * uniform(rng, 0.6, 0.85)
    arc = np.linspace(0.0, 0.5 * np.pi, 7)[1:]
    rh = rc * uniform(rng, 1.0, 1.25)
    zh = lc - head
    prof = np.vstack([
        [(0.0, 0.0), (neck, 0.0), (rc, 0.25 * lc), (rc, zh - 0.004), (rh, zh)],
        np.column_stack([rh * np.cos(arc[:-1]), zh + head * np.sin(arc[:-1])]),
        [(0.0, lc)],
    ])
    cap = revolve(prof, 24)
    tilt = math.radians(uniform(rng, 10.0, 35.0)) if rng.random() < 0.5 else 0.0
    top = np.array([0.0, 0.0, tb + hs])
    parts = [base, stem]
    if tilt > 0:
        parts.append(_ball(top, 1.8 * rs))
        cap.apply_translation((0.0, 0.0, -0.3 * rs))
        cap.apply_transform(trimesh.transformations.rotation_matrix(tilt, (1, 0, 0)))
    else:
        cap.apply_translation((0.0, 0.0, -0.004))
    cap.apply_translation(top)
    parts.append(cap)
    mic = _union(parts)
    body, grille = _pick(rng, ((BLACK, DARK), (DARK, SILVER), (SILVER, GREY), (BLACK, SILVER)))
    axis = np.array([0.0, -math.sin(tilt), math.cos(tilt)])

    def paint(v):
        s = (v - top) @ axis
        return _paint(v, body, [(s > zh - 0.002, grille)])

    return _fit(mic, rng, mean_size, paint)


# --------------------------------------------------------------------------
# earphone
# --------------------------------------------------------------------------


@register_generator("earphone")
def generate_earphone(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Headphones lying flat (p = 0.88) or an earbud charging case (p = 0.12).

    Headphones: a headband swept along a half-ellipse in the horizontal plane (rounded rectangular
    section, standing on edge at ear-cup centre height), and two revolved ear cups (shell + cushion,
    axis along x, facing each other) resting on their rims, with slider stubs joining band and
    cups.  Case: a pill-shaped rounded box with a lid seam groove, hinge bulge and LED.  The case is
    sized realistically (~0.38x the headphones' width, ~0.4x their height; mixture-normalised).
    Varies: band span/reach/section, cup radius/thickness/cushion, case dimensions, colours.
    """
    kind, wm, hm = _variant(rng, [(0.88, 1.0, 1.0), (0.12, 0.38, 0.4)])
    col = _pick(rng, (BLACK, DARK, SILVER, WHITE, (40, 60, 120), (150, 30, 40)))
    if kind == 1:
        w = 0.065 * uniform(rng, 0.85, 1.15)
        d = w * uniform(rng, 0.4, 0.8)
        h = w * uniform(rng, 0.35, 0.5)
        case = _rbox(w, d, h, r=0.48 * d, bevel=0.35 * min(h, d), steps=2)
        zs = h * uniform(rng, 0.55, 0.7)
        ring = _rbox(w + 0.01, d + 0.01, 0.0008, z0=zs - 0.0004)
        inner = _rbox(w - 0.0016, d - 0.0016, 0.003, r=0.48 * d - 0.0008, z0=zs - 0.0015)
        groove = _cut(ring, [inner])
        case = _cut(case, [groove])
        case = _union([case, _rod((-0.25 * w, 0.5 * d - 0.002, zs), (0.25 * w, 0.5 * d - 0.002, zs), 0.003, 10)])
        return _fit(case, rng, mean_size, lambda v: _paint(v, col, []), w_mult=wm, h_mult=hm)
    rc = uniform(rng, 0.034, 0.045)
    tc = uniform(rng, 0.022, 0.036)
    a = uniform(rng, 0.07, 0.09)
    b = uniform(rng, 0.1, 0.13)
    bt = uniform(rng, 0.006, 0.01)
    bh = uniform(rng, 0.02, 0.032)
    t = np.linspace(-0.08, np.pi + 0.08, 36)
    path = np.column_stack([a * np.cos(t), b * np.sin(t), np.full_like(t, rc)])
    sec = _rrect(bt, bh, 0.45 * min(bt, bh), 2)
    band = _sweep(path, sec, (0.0, 0.0, 1.0))
    parts = [band]
    yc = -rc + 0.25 * rc
    rp = rc * uniform(rng, 0.85, 0.97)
    cush = tc * uniform(rng, 0.3, 0.45)
    cup_prof = np.array([(0.0, 0.0), (rc * 0.8, 0.0), (rc, 0.3 * (tc - cush)), (rc, tc - cush),
                         (rp, tc - cush + 0.001), (rp, tc - 0.2 * cush), (rp * 0.85, tc), (0.0, tc)])
    for sx in (-1.0, 1.0):
        cup = revolve(cup_prof, 28)
        # cushion faces inward (towards x = 0)
        cup.apply_transform(_TO_AXIS["-x" if sx > 0 else "x"])
        cup.apply_translation((sx * (a + 0.5 * tc), yc, rc))
        parts.append(cup)
        parts.append(_rod((sx * a, 0.012, rc), (sx * a, yc + 0.6 * rc, rc), 0.35 * bh, 10))
    hp = _union(parts)
    cush_c = BLACK if col != BLACK else DARK

    def paint(v):
        ax = np.abs(v[:, 0])
        cushion = (ax < a + 0.5 * tc - (tc - cush) + 1e-4) & (v[:, 1] < 0.2 * rc) & (ax > a - 0.6 * tc)
        return _paint(v, col, [(cushion, cush_c)])

    return _fit(hp, rng, mean_size, paint, w_mult=wm, h_mult=hm)


# --------------------------------------------------------------------------
# radio
# --------------------------------------------------------------------------


@register_generator("radio")
def generate_radio(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A portable radio facing -y: box with speaker grille, tuning window, knobs, antenna or handle.

    Parts: rounded body box, a round (p = 0.6) or slotted rectangular speaker-grille indent on the
    left of the front, a tuning-window recess and 1-3 knobs on the right, optional feet, and either
    a telescopic antenna (folded along the top or raised 15-40 deg, p = 0.45) or a carry handle
    (posts + swept bar, p = 0.35).  Varies: body proportions, grille type/size, knob count/size,
    antenna/handle, colours.
    """
    w = uniform(rng, 0.2, 0.28)
    d = w / uniform(rng, 2.0, 2.8)
    h = w * uniform(rng, 0.5, 0.7)
    body = _rbox(w, d, h, r=uniform(rng, 0.006, 0.02), bevel=uniform(rng, 0.003, 0.008), steps=1)
    gx = -0.5 * w + 0.5 * h * 0.9 + 0.01
    gz = 0.5 * h
    gdep = uniform(rng, 0.002, 0.004)
    cutters = []
    round_grille = rng.random() < 0.6
    if round_grille:
        gr = min(0.4 * h, 0.22 * w)
        gx = -0.5 * w + gr + 0.015
        cutters.append(_place(_cyl(gr, -0.01, gdep, 32), "-y", (gx, -0.5 * d + gdep, gz)))
        g_half = (gr, gr)
    else:
        gw, gh = 0.45 * w, 0.6 * h
        gx = -0.5 * w + 0.5 * gw + 0.015
        n = int(rng.integers(5, 10))
        zs = gz - 0.5 * gh + (np.arange(n) + 0.5) * gh / n
        sl = gh / n * 0.45
        lo = np.column_stack([np.full(n, gx - 0.5 * gw), np.full(n, -0.5 * d - 0.01), zs - 0.5 * sl])
        cutters.append(_boxes(lo, lo + (gw, 0.01 + gdep, sl)))
        g_half = (0.5 * gw, 0.5 * gh)
    tx0 = gx + g_half[0] + 0.01
    tx1 = 0.5 * w - 0.012
    cutters.append(_box((tx0, -0.5 * d - 0.01, 0.62 * h), (tx1, -0.5 * d + 0.0015, 0.85 * h)))
    body = _cut(body, cutters)
    parts = [body]
    nk = int(rng.integers(1, 4))
    kr = uniform(rng, 0.007, 0.013)
    for i in range(nk):
        kx = tx0 + (i + 0.5) * (tx1 - tx0) / nk
        parts.append(_place(_cyl(kr, -0.002, uniform(rng, 0.006, 0.014), 16), "-y", (kx, -0.5 * d, 0.3 * h)))
    extra = rng.random()
    if extra < 0.45:
        la = uniform(rng, 0.6, 0.95) * w
        pivot = np.array([0.5 * w - 0.015, 0.25 * d, h - 0.002])
        ang = math.radians(uniform(rng, 0.0, 5.0) if rng.random() < 0.5 else uniform(rng, 15.0, 40.0))
        tip = pivot + la * np.array([-math.cos(ang), 0.0, math.sin(ang)]) + np.array([0.0, 0.0, 0.004])
        parts += [_rod(pivot, tip, 0.0025, 10), _ball(pivot + (0, 0, 0.003), 0.005), _ball(tip, 0.0035)]
    elif extra < 0.8:
        hw = w * uniform(rng, 0.5, 0.8)
        hhh = h * uniform(rng, 0.15, 0.3)
        t = np.linspace(0.0, np.pi, 16)
        path = np.column_stack([0.5 * hw * np.cos(t), np.zeros_like(t), h - 0.004 + hhh * np.sin(t)])
        sec = _rrect(0.008, min(0.02, 0.8 * d), 0.003, 2)
        parts.append(_sweep(path, sec, (0.0, 1.0, 0.0)))
    radio = _union(parts)
    body_c, grille = _pick(rng, (((120, 80, 50), (40, 35, 30)), (SILVER, DARK), (BLACK, DARK), ((200, 40, 40), SILVER),
                                 ((220, 215, 190), (120, 100, 70)), (DARK, BLACK)))

    def paint(v):
        in_g = (np.abs(v[:, 0] - gx) < g_half[0] + 1e-4) & (np.abs(v[:, 2] - gz) < g_half[1] + 1e-4)
        in_g &= v[:, 1] > -0.5 * d + 1e-4
        in_g &= v[:, 1] < -0.5 * d + gdep + 1e-4
        return _paint(v, body_c, [(in_g, grille)])

    return _fit(radio, rng, mean_size, paint)
