"""Procedural generators: cutlery and the cutting board.

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._kitchen_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._kitchen_helpers import (
    STEEL,
    _cyl,
    _diff,
    _fit,
    _jitter,
    _paint,
    _pick,
    _rbox,
    _revolve,
    _rgba,
    _sweep,
    _targets,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, box, shell_profile, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width

# --------------------------------------------------------------------------
# cutlery
# --------------------------------------------------------------------------


@register_generator("knife")
def generate_knife(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A knife lying flat (long axis x, blade towards +x, flat bottom on the table).

    One swept solid of superelliptic sections along x: a rounded handle (bulged,
    2.5-4 x thicker than the blade), a short bolster transition and a thin blade whose
    spine and edge curves meet at the tip (table knife: rounded tip; kitchen knife: pointed,
    straight spine).  Varies: length (via the yaw-averaged width), blade share, widths,
    thicknesses, tip style; dark / wooden / steel handle, steel blade.
    """
    W, H = _targets(rng, mean_size)
    kitchen = rng.random() < 0.45
    L = W * math.pi / 2.0 / 1.12  # real length (refined by _fit)
    Lb = L * uniform(rng, 0.55, 0.62)
    Lh = L - Lb - 0.03
    wb = L * (uniform(rng, 0.13, 0.2) if kitchen else uniform(rng, 0.08, 0.11))
    hw = L * uniform(rng, 0.04, 0.055)  # handle half width
    bt = H * uniform(rng, 0.1, 0.18)  # blade thickness (real units, fixed by _fit)
    ht = H  # handle thickness = height
    xh = np.linspace(0.0, Lh, 8)
    u = xh / Lh
    ah = hw * (0.85 + 0.25 * np.sin(np.pi * u) ** 0.8)
    # blade
    sb = np.linspace(0.0, 1.0, 16)
    s1 = uniform(rng, 0.6, 0.8) if not kitchen else 0.95
    s2 = uniform(rng, 0.55, 0.8) if not kitchen else uniform(rng, 0.35, 0.6)
    y_tip = 0.5 * wb * (uniform(rng, 0.2, 0.6) if not kitchen else uniform(rng, 0.75, 0.9))
    hs = np.clip((sb - s1) / (1 - s1), 0, 1) ** 2
    gs = np.clip((sb - s2) / (1 - s2), 0, 1) ** (1.6 if kitchen else 2.0)
    ys = 0.5 * wb - (0.5 * wb - y_tip) * hs
    ye = -0.5 * wb + (0.5 * wb + y_tip) * gs
    ab = np.maximum(0.5 * (ys - ye), 0.004 * wb)
    cyb = 0.5 * (ys + ye)
    tb = 0.5 * bt * (1.0 - 0.6 * sb)
    xb = L - Lb + Lb * sb
    # bolster: handle end -> blade start
    xt = np.array([Lh + 0.012, Lh + 0.022])
    x = np.concatenate([xh, xt, xb])
    a = np.concatenate([ah, [0.85 * hw, 0.7 * hw], ab])
    cy = np.concatenate([np.full(8, cyb[0] * 0.3), [0.3 * cyb[0], 0.6 * cyb[0]], cyb])
    bz = np.concatenate([np.full(8, 0.5 * ht), [0.42 * ht, 0.3 * ht], tb])
    pe = np.concatenate([np.full(8, 3.0), [3.0, 3.0], np.full(16, 2.2)])
    path = np.column_stack([x, cy, bz])  # flat bottom: centre height = half thickness
    mesh = _sweep(path, a, bz, n=16, tangent=(1, 0, 0), side=(0, 1, 0), p=pe, ext=(0.6 * hw, 0.0))
    handle_col = [(30, 30, 30), (120, 75, 40), (190, 192, 198), (20, 40, 90)][int(rng.integers(4))]
    cols = _pick(mesh.vertices[:, 0] < Lh + 0.005, _jitter(rng, handle_col, 10), _jitter(rng, STEEL, 6))
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("fork")
def generate_fork(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A fork lying face up (long axis x, tines towards +x).

    A swept flat band of rounded sections along x with a bent profile (resting on the
    handle end and tine tips, raised at the neck), widening into a head in which 2-3 tine
    slots are cut (3 or 4 tines).  Varies: length, head length, tine count and length, slot
    width, handle / head widths, thickness, neck lift; steel, sometimes a coloured handle.
    """
    W, H = _targets(rng, mean_size)
    L = W * math.pi / 2.0 / 1.13
    Lhd = L * uniform(rng, 0.24, 0.3)
    Lt = Lhd * uniform(rng, 0.5, 0.65)
    xn = L - Lhd
    hwh = L * uniform(rng, 0.055, 0.07)  # head half width
    hwe = L * uniform(rng, 0.035, 0.05)  # handle end half width
    hwn = L * uniform(rng, 0.018, 0.025)  # neck half width
    t = H * uniform(rng, 0.16, 0.25)
    lift = H - t
    x = np.concatenate([np.linspace(0.0, xn, 14), np.linspace(xn, L, 12)[1:]])
    a = np.where(
        x <= xn,
        hwe + (hwn - hwe) * (x / xn) ** 2.2,
        hwn + (hwh - hwn) * np.clip((x - xn) / (0.45 * Lhd), 0, 1) ** 0.6,
    )
    gamma = math.log(0.5) / math.log(xn / L)
    bump = np.sin(np.pi * (x / L) ** gamma) ** 1.3
    z = 0.5 * t + lift * bump
    tz = 0.5 * t * np.where(x <= xn, 1.2, 1.0)
    mesh = _sweep(
        np.column_stack([x, np.zeros_like(x), z]),
        a,
        tz,
        n=14,
        tangent=(1, 0, 0),
        side=(0, 1, 0),
        p=3.0,
        ext=(0.5 * hwe, 0.0),
    )
    n_t = 4 if rng.random() < 0.7 else 3
    ws = hwh * uniform(rng, 0.12, 0.2)
    tw = (2 * hwh - (n_t - 1) * ws) / n_t
    cut = []
    for j in range(n_t - 1):
        yc = -hwh + (j + 1) * tw + (j + 0.5) * ws
        cut.append(box((L - Lt, yc - 0.5 * ws, -1.0), (L + 0.05, yc + 0.5 * ws, 1.0)))
        cut.append(_cyl(0.5 * ws, -1.0, 1.0, 8, center=(L - Lt, yc)))
    mesh = _diff([mesh] + cut)
    cols = np.tile(_jitter(rng, STEEL, 6), (len(mesh.vertices), 1))
    if rng.random() < 0.3:
        cols[mesh.vertices[:, 0] < 0.6 * xn] = _jitter(
            rng, [(30, 30, 30), (120, 75, 40)][int(rng.integers(2))]
        )
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("spoon")
def generate_spoon(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A spoon lying on its back: an elliptic dished bowl plus a swept handle (union).

    The bowl is a revolved thick shell scaled to an ellipse; the handle starts flush with the
    bowl rim, narrows at the neck and widens to a rounded end that rests on the table.
    Varies: length, bowl length share (0.3-0.38), bowl width / length, depth, thickness,
    handle widths; steel or (p = 0.2) wooden.
    """
    W, H = _targets(rng, mean_size)
    L = W * math.pi / 2.0 / 1.22
    Lb = L * uniform(rng, 0.3, 0.38)
    wb = L * uniform(rng, 0.2, 0.25)
    d = H  # bowl height incl. thickness (real units, z fixed by _fit)
    t = min(uniform(rng, 0.0015, 0.0025), 0.25 * d)
    Rr = 0.5 * wb
    z0 = 0.5 * t
    rb = 0.15 * Rr
    ctrl = np.array([(rb, z0), (rb + 0.5 * (Rr - rb), z0), (Rr, z0 + 0.3 * (d - t - z0)), (Rr, d - 0.5 * t)])
    mid = np.vstack([[(0.0, z0)], bezier(ctrl, 10, include_start=True)])
    bowl = _revolve(shell_profile(mid, t, cap_points=4), 32)
    bowl.apply_transform(np.diag([0.5 * Lb / Rr, 1.0, 1.0, 1.0]))
    x0 = 0.5 * Lb - 0.01
    s = np.linspace(0.0, 1.0, 14)
    x = x0 + (L - x0) * s
    hwn = L * uniform(rng, 0.015, 0.022)
    hwe = L * uniform(rng, 0.035, 0.05)
    a = hwn + (hwe - hwn) * np.clip((s - 0.1) / 0.9, 0, 1) ** 1.5
    a[0] = hwn * 1.6
    tz = np.full_like(s, 0.5 * t * 1.3)
    zc = (d - 0.65 * t) * (1 - s) ** 1.6 + tz * (1 - (1 - s) ** 1.6)
    handle = _sweep(
        np.column_stack([x, np.zeros_like(x), zc]),
        a,
        tz,
        n=12,
        tangent=(1, 0, 0),
        side=(0, 1, 0),
        p=3.0,
        ext=(0.0, 0.7 * hwe),
    )
    mesh = _union([bowl, handle])
    col = _jitter(rng, (170, 120, 70), 15) if rng.random() < 0.2 else _jitter(rng, STEEL, 6)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, col)


# --------------------------------------------------------------------------
# cutting board
# --------------------------------------------------------------------------


@register_generator("cutting_board")
def generate_cutting_board(
    rng: np.random.Generator, mean_size: tuple[float, float, float]
) -> trimesh.Trimesh:
    """A cutting board: rounded-rectangle slab with bevelled edges (long axis x).

    Options: a handle (none / through hole near one end / paddle tab with a hole), a juice
    groove on top (p = 0.35), four feet (p = 0.25; thinner slab).  Varies: aspect ratio
    (1.2-1.5), corner radius, edge bevel, thickness (butcher blocks are thick), handle
    type and size; wood or plastic colour.
    """
    W, H = _targets(rng, mean_size)
    aspect = uniform(rng, 1.2, 1.5)
    lx, ly = rectangle_sides_for_mean_width(W, aspect)
    feet = rng.random() < 0.25
    zf = H * uniform(rng, 0.15, 0.3) if feet else 0.0
    th = H - zf
    parts = [
        _rbox(
            (-0.5 * lx, -0.5 * ly, zf),
            (0.5 * lx, 0.5 * ly, zf + th),
            ly * uniform(rng, 0.03, 0.15),
            th * uniform(rng, 0.1, 0.3),
            k=5,
            q=2,
        )
    ]
    cutters = []
    handle = int(rng.choice(3, p=[0.4, 0.3, 0.3]))
    if handle == 2:
        tl, tw = ly * uniform(rng, 0.12, 0.2), ly * uniform(rng, 0.25, 0.4)
        parts.append(
            _rbox(
                (0.5 * lx - 0.05, -0.5 * tw, zf),
                (0.5 * lx + tl, 0.5 * tw, zf + th),
                0.45 * tw,
                th * 0.2,
                k=5,
                q=2,
            )
        )
        cutters.append(_cyl(0.22 * tw, -1.0, 2.0, 16, center=(0.5 * lx + 0.55 * tl, 0.0)))
    elif handle == 1:
        hl, hr = ly * uniform(rng, 0.15, 0.3), ly * uniform(rng, 0.03, 0.05)
        xc = 0.5 * lx - ly * uniform(rng, 0.08, 0.12)
        cutters.append(
            _rbox((xc - hr, -0.5 * hl - hr, -1.0), (xc + hr, 0.5 * hl + hr, 2.0), 0.99 * hr, 0.0, k=5)
        )
    if rng.random() < 0.35:
        m = ly * uniform(rng, 0.05, 0.08)
        gw = ly * 0.025
        gd = 0.25 * th
        out = _rbox(
            (-0.5 * lx + m, -0.5 * ly + m, zf + th - gd),
            (0.5 * lx - m, 0.5 * ly - m, zf + th + 1.0),
            0.1 * ly,
            0.0,
        )
        inn = _rbox(
            (-0.5 * lx + m + gw, -0.5 * ly + m + gw, zf + th - gd - 0.1),
            (0.5 * lx - m - gw, 0.5 * ly - m - gw, zf + th + 1.1),
            0.1 * ly - gw,
            0.0,
        )
        cutters.append(_diff([out, inn]))
    if feet:
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_cyl(0.05 * ly, 0.0, zf + 0.1 * th, 12, center=(sx * 0.38 * lx, sy * 0.35 * ly)))
    mesh = _union(parts) if len(parts) > 1 else parts[0]
    if cutters:
        mesh = _diff([mesh] + cutters)
    v = mesh.vertices
    wood = _jitter(
        rng, [(190, 140, 90), (150, 100, 60), (230, 230, 225), (90, 160, 90)][int(rng.integers(4))], 15
    )
    cols = np.tile(wood, (len(v), 1))
    if feet:
        cols[v[:, 2] < zf - 1e-9] = _rgba(40, 40, 40)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)
