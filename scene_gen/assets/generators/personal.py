"""Procedural generators: personal items (comb, eye glasses).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._misc_helpers`.
"""

from __future__ import annotations

import numpy as np
import trimesh

from scene_gen.assets.generators._misc_helpers import (
    _capsule,
    _fill,
    _fit_xy,
    _hexas,
    _hull,
    _mean_h,
    _paint,
    _pick,
    _rounded_rect_prism,
    _sphere_pts,
    _superellipse,
    _tube,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, factor, finalize, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width


def _ring_xz(outer: np.ndarray, inner: np.ndarray, y0: float, y1: float) -> trimesh.Trimesh:
    """Closed ring solid between two loops (n, 2) in the xz plane, extruded y0..y1."""
    n = len(outer)

    def lift(loop, y):
        return np.column_stack([loop[:, 0], np.full(n, y), loop[:, 1]])

    loops = [lift(outer, y0), lift(outer, y1), lift(inner, y1), lift(inner, y0)]
    verts = np.vstack(loops)
    k = np.arange(n)
    k1 = (k + 1) % n
    faces = []
    for j in range(4):
        j1 = (j + 1) % 4
        a0, b0, c0, d0 = j * n + k, j * n + k1, j1 * n + k, j1 * n + k1
        faces.append(np.column_stack([a0, b0, c0]))
        faces.append(np.column_stack([b0, d0, c0]))
    mesh = trimesh.Trimesh(vertices=verts, faces=np.vstack(faces), process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


# --------------------------------------------------------------------------
# comb
# --------------------------------------------------------------------------


@register_generator("comb")
def generate_comb(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A comb lying flat: a spine (long side along x) and a row of tapered teeth towards -y.

    Sub-types: plain comb (teeth along the whole spine; with probability 0.6
    a coarse half and a fine half) or handle comb (probability 0.3; a tapered
    handle without teeth at +x).  Varies: length and width (aspect 2.4-3.4,
    yaw-averaged width factor), spine share of the width, thickness
    (3-6 mm), tooth pitch and width, colour.  Heights: realistic combs are
    3-6 mm thick; TO-Scene's mean height (32 mm) is not reproduced.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    aspect = uniform(rng, 2.4, 3.4)
    length, width = rectangle_sides_for_mean_width(target_w, aspect)
    t = uniform(rng, 0.003, 0.006)
    ws = width * uniform(rng, 0.25, 0.4)  # spine width
    y_sp = 0.5 * width - ws  # spine's lower (teeth-side) edge
    handle = rng.random() < 0.3
    x0, x1 = -0.5 * length, 0.5 * length
    teeth_x1 = x1 - (length * uniform(rng, 0.3, 0.4) if handle else 0.0)
    parts = [_rounded_rect_prism(teeth_x1 - x0, ws, 0.3 * ws, 0.0, t)]
    parts[0].apply_translation((0.5 * (x0 + teeth_x1), y_sp + 0.5 * ws, 0.0))
    if handle:
        hw = ws * uniform(rng, 0.7, 1.0)
        hp = []
        for z in (0.0, t):
            hp += [(teeth_x1 - 0.005, y_sp, z), (teeth_x1 - 0.005, y_sp + ws, z)]
            hp += list(_sphere_pts((x1 - 0.5 * hw, y_sp + 0.5 * ws, z), (0.5 * hw, 0.5 * hw, 0.0)))
        parts.append(_hull(hp))
    tt = t * uniform(rng, 0.7, 0.9)
    zt0, zt1 = 0.5 * (t - tt), 0.5 * (t + tt)
    split = rng.random() < 0.6
    coarse = uniform(rng, 0.0028, 0.0038)
    fine = uniform(rng, 0.0014, 0.002) if split else coarse
    x = x0 + 0.002
    x_mid = 0.5 * (x0 + teeth_x1)
    tl = y_sp - (-0.5 * width)
    cells = []
    while True:
        pitch = coarse if x < x_mid else fine
        tw = 0.5 * pitch
        if x + tw > teeth_x1 - 0.002:
            break
        tip = tw * 0.55
        c = np.empty((2, 2, 2, 3))
        for ix in (0, 1):
            for iz in (0, 1):
                c[ix, 1, iz] = (x + ix * tw, y_sp + 0.001, (zt0, zt1)[iz])  # root (in the spine)
                c[ix, 0, iz] = (x + 0.5 * (tw - tip) + ix * tip, y_sp - tl, (zt0 + 0.15 * tt, zt1 - 0.15 * tt)[iz])
        cells.append(c)
        x += pitch
    parts.append(_hexas(np.array(cells)))
    comb = finalize(_union(parts))
    _fit_xy(comb, target_w)
    finalize(comb)
    return _paint(comb, _fill(comb, _pick(rng, [(30, 30, 30), (120, 70, 40), (200, 60, 90), (60, 60, 160), (230, 230, 230)])))


# --------------------------------------------------------------------------
# eye_glasses
# --------------------------------------------------------------------------

#: Nominal yaw-averaged width of the generator's glasses mixture at scale 1 (calibrated).
_GLASSES_REF_W = 0.150


@register_generator("eye_glasses")
def generate_eye_glasses(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Spectacle frame standing on its rims (no lenses): two rims, a bridge and two temples.

    Rims are superellipse rings (oval to rounded-rectangular) in the xz plane;
    the arched bridge and the temples are tubes.  With probability 0.67 the
    temples are open (running back along +y, splayed, with ear bends down to
    the table), otherwise folded behind the frame.  Realistic dimensions
    (lens 44-54 mm, bridge 15-21 mm, temples 135-150 mm) are scaled by the
    class mean width relative to the mixture's nominal width and by a size
    factor.  Varies: lens shape, size and height, rim width and depth, bridge
    width and arch, temple length, radius, splay and fold, colour.
    """
    k = _mean_h(mean_size) / _GLASSES_REF_W * factor(rng, 0.07)
    lw = uniform(rng, 0.044, 0.054) * k
    lh = uniform(rng, 0.034, 0.048) * k
    rw = uniform(rng, 0.0025, 0.004) * k
    tf = uniform(rng, 0.003, 0.005) * k
    bridge = uniform(rng, 0.015, 0.021) * k
    p = uniform(rng, 2.2, 4.5)
    n = 28
    cx = 0.5 * bridge + rw + 0.5 * lw
    cz = 0.5 * lh + rw
    parts = []
    mids = []
    for sx in (-1, 1):
        outer = _superellipse(0.5 * lw + rw, 0.5 * lh + rw, p, n, sx * cx, cz)
        inner = _superellipse(0.5 * lw, 0.5 * lh, p, n, sx * cx, cz)
        parts.append(_ring_xz(outer, inner, -0.5 * tf, 0.5 * tf))
        mids.append(0.5 * (outer + inner))
    # bridge: arch between the rims' inner sides slightly above centre
    rb = max(0.45 * rw, 0.0012 * k)
    zb = cz + 0.2 * lh
    xb = 0.5 * bridge + 0.6 * rw
    arch = uniform(rng, 0.002, 0.006) * k
    ctrl = np.array([(-xb, zb), (-0.3 * xb, zb + arch), (0.3 * xb, zb + arch), (xb, zb)])
    bpath = bezier(ctrl, 10, include_start=True)
    parts.append(_tube(np.column_stack([bpath[:, 0], np.zeros(len(bpath)), bpath[:, 1]]), rb, nv=6))
    # temples
    lt = uniform(rng, 0.135, 0.15) * k
    r_t = max(0.45 * rw, 0.0013 * k)
    zh = cz + 0.25 * lh
    x_o = cx + 0.5 * lw + 0.5 * rw
    open_ = rng.random() < 0.67
    splay = uniform(rng, 0.0, 0.012) * k
    for i, sx in enumerate((-1, 1)):
        h0 = np.array((sx * (x_o - 0.3 * rw), 0.0, zh))
        h1 = np.array((sx * (x_o + 1.2 * r_t), 0.5 * tf + r_t, zh))
        if open_:
            straight = lt * uniform(rng, 0.62, 0.72)
            yy = np.linspace(h1[1] + 0.004, straight, 8)
            xs = sx * (x_o + 1.2 * r_t + splay * (yy - yy[0]) / (straight - yy[0]))
            run = np.column_stack([xs, yy, np.full(8, zh)])
            drop = zh - r_t
            bend = bezier(np.array([(straight, zh), (straight + 0.4 * (lt - straight), zh),
                                    (lt, zh - 0.4 * drop), (lt, zh - drop)]), 8)
            ear = np.column_stack([np.full(8, xs[-1]), bend[:, 0], bend[:, 1]])
            path = np.vstack([h0, h1, run, ear])
        else:
            yf = 0.5 * tf + r_t + 0.002 * k + i * (2.2 * r_t + 0.001 * k)
            zf = zh - i * 0.0005 * k
            xe = sx * x_o - sx * 0.85 * 2 * x_o
            xs = np.linspace(sx * x_o, xe, 9)
            run = np.column_stack([xs, np.full(9, yf), np.full(9, zf)])
            path = np.vstack([h0, (sx * (x_o + r_t), 0.5 * (h1[1] + yf), zh), run])
        parts.append(_tube(path, r_t, nv=6))
        # end piece joining rim and temple
        parts.append(_capsule(h0, h1, 0.6 * rw + 0.0005 * k))
    glasses = finalize(_union(parts))
    return _paint(glasses, _fill(glasses, _pick(rng, [(20, 20, 20), (90, 60, 40), (150, 150, 160), (120, 30, 40)])))
