"""Procedural generators: kitchen appliances (toaster, microwave, coffee machine).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._kitchen_helpers`.
"""

from __future__ import annotations

import numpy as np
import trimesh

from scene_gen.assets.generators._kitchen_helpers import (
    _cyl,
    _diff,
    _fit,
    _jitter,
    _paint,
    _rbox,
    _rgba,
    _targets,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import box, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width


@register_generator("toaster")
def generate_toaster(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A pop-up toaster: rounded box body with bread slots on top, a lever and a knob.

    Parts: body (long axis x, rounded vertical edges and top bevel), 1, 2 or 2x2 slots cut
    55-80 % of the height deep, a vertical lever track with a protruding lever on the +x end,
    a browning knob (and sometimes a button) below it, optional feet.  Varies: footprint
    aspect (1.3-1.6), height, corner radii, slot layout / width / length / depth, lever
    height, knob size; chrome / colour body, black lever and knob.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 1.3, 1.6)
    lx, ly = rectangle_sides_for_mean_width(W, aspect)
    hz = H
    feet = rng.random() < 0.3
    zf = 0.03 * hz if feet else 0.0
    body = _rbox(
        (-0.5 * lx, -0.5 * ly, zf),
        (0.5 * lx, 0.5 * ly, zf + hz - zf),
        ly * uniform(rng, 0.1, 0.3),
        ly * uniform(rng, 0.03, 0.08),
        k=5,
        q=3,
    )
    top = hz
    layout = int(rng.choice(3, p=[0.15, 0.65, 0.2]))
    sw = ly * uniform(rng, 0.11, 0.15)
    depth = hz * uniform(rng, 0.55, 0.8)
    cutters = []
    if layout == 0:
        slots = [(0.0, 0.0, lx * uniform(rng, 0.65, 0.8))]
    elif layout == 1:
        g = ly * uniform(rng, 0.12, 0.2)
        sl = lx * uniform(rng, 0.6, 0.78)
        slots = [(0.0, -0.5 * (g + sw), sl), (0.0, 0.5 * (g + sw), sl)]
    else:
        g = ly * uniform(rng, 0.1, 0.16)
        sl = lx * uniform(rng, 0.33, 0.4)
        gx = 0.5 * sl + lx * 0.04
        slots = [(sx * gx, sy * 0.5 * (g + sw), sl) for sx in (-1, 1) for sy in (-1, 1)]
    for xc, yc, sl in slots:
        cutters.append(
            _rbox(
                (xc - 0.5 * sl, yc - 0.5 * sw, top - depth),
                (xc + 0.5 * sl, yc + 0.5 * sw, top + 0.1),
                0.3 * sw,
            )
        )
    # lever track on the +x end face
    zl = hz * uniform(rng, 0.55, 0.75)
    tw = ly * 0.05
    cutters.append(box((0.5 * lx - 0.02, -0.5 * tw, hz * 0.2), (0.5 * lx + 0.1, 0.5 * tw, hz * 0.85)))
    mesh = _diff([body] + cutters)
    lw = ly * uniform(rng, 0.15, 0.25)
    lt = hz * uniform(rng, 0.05, 0.08)
    lp = lx * uniform(rng, 0.05, 0.09)
    parts = [
        mesh,
        _rbox(
            (0.5 * lx - 0.04, -0.5 * lw, zl - 0.5 * lt),
            (0.5 * lx + lp, 0.5 * lw, zl + 0.5 * lt),
            0.3 * lt,
            0.0,
        ),
    ]
    kr = ly * uniform(rng, 0.06, 0.1)
    kz = hz * 0.2 + kr + 0.01 if rng.random() < 0.5 else None
    if kz is not None:
        knob = _cyl(kr, 0.0, lx * uniform(rng, 0.03, 0.05), 16, center=(0.0, kz), axis="x")
        knob.apply_translation((0.5 * lx - 0.005, 0.3 * ly, 0.0))
        parts.append(knob)
    if feet:
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_cyl(0.05 * ly, 0.0, zf + 0.02, 10, center=(sx * 0.4 * lx, sy * 0.35 * ly)))
    mesh = _union(parts)
    v = mesh.vertices
    body_c = _jitter(
        rng,
        [(200, 200, 205), (180, 30, 30), (240, 240, 235), (40, 40, 45), (150, 200, 210)][
            int(rng.integers(5))
        ],
        10,
    )
    cols = np.tile(body_c, (len(v), 1))
    cols[v[:, 0] > 0.5 * lx + 1e-6] = _rgba(25, 25, 25)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("microwave")
def generate_microwave(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A microwave oven: box body, door panel with a recessed window, handle, control panel.

    Front faces -y.  Parts: body (rounded vertical edges), a door panel proud of the front
    over the left 68-78 % with a recessed window, a vertical bar handle (p = 0.6, else a pull
    recess), a recessed control panel with 1-2 knobs or a button grid, feet.  Varies:
    width / depth aspect (1.15-1.45), height, corner radius, door share, window margins,
    handle size, control type; white / black / steel colours.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 1.15, 1.45)
    lx, ly = rectangle_sides_for_mean_width(W, aspect)
    hz = H
    zf = 0.02 * hz
    body = _rbox(
        (-0.5 * lx, -0.5 * ly, zf),
        (0.5 * lx, 0.5 * ly, hz),
        ly * uniform(rng, 0.01, 0.05),
        ly * 0.01,
        k=4,
        q=2,
    )
    share = uniform(rng, 0.68, 0.78)
    m = 0.03 * lx
    xd = -0.5 * lx + share * lx  # door's right edge
    zd0, zd1 = zf + 0.05 * hz, hz - 0.05 * hz
    dp = uniform(rng, 0.008, 0.015)
    y0 = -0.5 * ly
    door = _rbox((-0.5 * lx + m, y0 - dp, zd0), (xd, y0 + 0.01, zd1), 0.01, 0.0)
    parts = [body, door]
    cutters = []
    wm = uniform(rng, 0.08, 0.15) * (xd + 0.5 * lx)
    hb = 0.012
    cutters.append(
        box((-0.5 * lx + m + wm, y0 - dp - 0.1, zd0 + wm), (xd - wm - 2 * hb - 0.01, y0 - 0.5 * dp, zd1 - wm))
    )
    if rng.random() < 0.6:
        hdp = uniform(rng, 0.02, 0.035)
        parts.append(
            _rbox(
                (xd - 0.006 - 2 * hb, y0 - dp - hdp, zd0 + 0.15 * hz),
                (xd - 0.006, y0 - dp + 0.003, zd1 - 0.15 * hz),
                0.8 * hb,
            )
        )
    else:
        cutters.append(box((xd - 0.06, y0 - dp - 0.1, 0.4 * hz), (xd - 0.02, y0 - 0.3 * dp, 0.6 * hz)))
    # control panel
    px0, px1 = xd + 0.02, 0.5 * lx - m
    cutters.append(box((px0, y0 - 0.1, zd0), (px1, y0 + 0.005, zd1)))
    mesh = _diff([_union(parts)] + cutters)
    parts = [mesh]
    pw = px1 - px0
    if rng.random() < 0.5:
        nk = int(rng.integers(1, 3))
        for i in range(nk):
            zk = zd1 - (i + 1) * (zd1 - zd0) / (nk + 1)
            k = _cyl(0.3 * pw, 0.0, 0.03, 16, center=(0.5 * (px0 + px1), zk), axis="y")
            k.apply_translation((0.0, y0 - 0.018, 0.0))
            parts.append(k)
    else:
        bw = 0.25 * pw
        for i in range(3):
            for j in range(int(rng.integers(2, 5))):
                cx = px0 + (i + 0.5) * pw / 3
                cz = zd1 - 0.12 * hz - j * 1.6 * bw
                if cz - 0.5 * bw < zd0 + 0.05:
                    continue
                parts.append(
                    box((cx - 0.5 * bw, y0 - 0.008, cz - 0.5 * bw), (cx + 0.5 * bw, y0 + 0.01, cz + 0.5 * bw))
                )
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(_cyl(0.03 * ly, 0.0, zf + 0.01, 10, center=(sx * 0.42 * lx, sy * 0.4 * ly)))
    mesh = _union(parts)
    v = mesh.vertices
    body_c = _jitter(rng, [(235, 235, 235), (30, 30, 32), (190, 192, 198)][int(rng.integers(3))], 8)
    cols = np.tile(body_c, (len(v), 1))
    cols[(v[:, 1] < y0 + 1e-6) & (v[:, 0] < xd + 1e-6)] = _rgba(35, 35, 38)
    cols[v[:, 2] < zf - 1e-9] = _rgba(20, 20, 20)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("coffee_machine")
def generate_coffee_machine(
    rng: np.random.Generator, mean_size: tuple[float, float, float]
) -> trimesh.Trimesh:
    """A drip / espresso coffee machine (front faces -y).

    Parts: a base with a drip tray (optional grate slots), a back column, a head over the cup
    bay with a spout (or portafilter), a water tank on the back (p = 0.5), buttons on the
    head; a cup stands under the spout with p = 0.3.  Varies: footprint aspect, height,
    column depth share, head depth / height, tray height, spout, buttons; colours.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 0.8, 1.25)  # depth / width
    lx, ly = (
        rectangle_sides_for_mean_width(W, aspect)[::-1]
        if aspect >= 1
        else rectangle_sides_for_mean_width(W, 1 / aspect)
    )
    hz = H
    r = uniform(rng, 0.02, 0.08)
    y0, y1 = -0.5 * ly, 0.5 * ly
    dcol = ly * uniform(rng, 0.4, 0.6)
    hb = hz * uniform(rng, 0.06, 0.12)
    hh = hz * uniform(rng, 0.18, 0.3)
    xw = lx * uniform(rng, 0.8, 1.0)
    parts = [
        _rbox((-0.5 * lx, y0, 0.0), (0.5 * lx, y1, hb), r, 0.01, k=4, q=2),
        _rbox((-0.5 * xw, y1 - dcol, 0.0), (0.5 * xw, y1, hz - 0.5 * hh), r, 0.0, k=4),
        _rbox((-0.5 * xw, y0 + ly * uniform(rng, 0.0, 0.1), hz - hh), (0.5 * xw, y1, hz), r, 0.02, k=4, q=2),
    ]
    zt = hb + 0.015
    parts.append(
        _rbox((-0.3 * lx, y0 + 0.04, hb - 0.01), (0.3 * lx, y1 - dcol + 0.01, zt), 0.03)
    )  # drip tray
    sp = _cyl(
        uniform(rng, 0.012, 0.025),
        hz - hh - uniform(rng, 0.04, 0.12),
        hz - hh + 0.01,
        16,
        center=(0.0, 0.5 * (y0 + y1 - dcol)),
    )
    parts.append(sp)
    if rng.random() < 0.5:
        tx = xw * uniform(rng, 0.5, 0.8)
        parts.append(
            _rbox((-0.5 * tx, y1 - 0.02, hb), (0.5 * tx, y1 + ly * uniform(rng, 0.1, 0.2), hz * 0.92), 0.03)
        )
    for i in range(int(rng.integers(0, 4))):
        parts.append(
            _cyl(0.008, hz - 0.01, hz + 0.006, 12, center=(-0.3 * xw + 0.2 * xw * i, y0 + 0.12 * ly + 0.05))
        )
    cup = rng.random() < 0.3
    if cup:
        cr = min(uniform(rng, 0.032, 0.045), 0.3 * (ly - dcol))
        ch = min(cr * 2.0, 0.6 * (hz - hh - zt - 0.05))
        parts.append(_cyl(cr, zt - 0.005, zt + ch, 20, center=(0.0, 0.5 * (y0 + y1 - dcol))))
    mesh = _union(parts)
    if rng.random() < 0.5:  # grate slots in the tray
        cut = [
            box((-0.25 * lx, y0 + 0.07 + 0.05 * i, zt - 0.006), (0.25 * lx, y0 + 0.09 + 0.05 * i, zt + 0.01))
            for i in range(int((y1 - dcol - y0 - 0.1) / 0.05))
        ]
        if cut and not cup:
            mesh = _diff([mesh] + cut)
    v = mesh.vertices
    body_c = _jitter(
        rng, [(30, 30, 32), (200, 200, 205), (150, 30, 30), (240, 240, 235)][int(rng.integers(4))], 8
    )
    cols = np.tile(body_c, (len(v), 1))
    cols[(v[:, 2] > hb - 0.011) & (v[:, 2] < zt + 0.011) & (v[:, 1] < y1 - dcol + 0.011)] = _rgba(60, 60, 62)
    if cup:
        rr = np.linalg.norm(v[:, :2] - [0.0, 0.5 * (y0 + y1 - dcol)], axis=1)
        cols[(rr < cr + 1e-3) & (v[:, 2] > zt) & (v[:, 2] < hz - hh - 0.05)] = _rgba(245, 245, 240)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)
