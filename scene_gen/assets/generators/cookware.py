"""Procedural generators: cookware and tableware (dishes, saucepan, tea pot).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._kitchen_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._kitchen_helpers import (
    STEEL,
    _bez_chain,
    _cyl,
    _diff,
    _fit,
    _jitter,
    _paint,
    _revolve,
    _sweep,
    _targets,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, shell_profile, uniform

# --------------------------------------------------------------------------
# tableware
# --------------------------------------------------------------------------


def _plate_profile(R, h, t, fh, Rf, fw, Rw):
    """Solid plate profile: flat foot disc (z = 0) of radius Rf, well top at fh + t.

    (A recessed foot ring would seal a void when a plate stands on another.)"""
    del fw
    return [
        (0.0, 0.0),
        (Rf, 0.0),
        (Rf + 0.5 * fh, fh),
        (Rw + 0.6 * t, fh),
        (R, h - t),
        (R, h - 0.3 * t),
        (R - 0.5 * t, h),
        (Rw, fh + t),
        (0.0, fh + t),
    ]


@register_generator("dishes")
def generate_dishes(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Dishes as one solid: a stack of 2-5 plates (p = 0.6) or a plate with a bowl on it.

    Plates are revolved solids with a raised foot, a flat well and a sloped rim; each plate's
    foot sinks 0.8 mm into the well of the plate below (so the union is connected, with a
    visible gap between the rims).  The bowl is a revolved thick shell standing in the well.
    Varies: diameter, total height (stack count and spacing, or bowl size and depth), well
    and foot radii, thickness, rim height; one glaze colour per dish.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    t = uniform(rng, 0.003, 0.005)
    Rw = R * uniform(rng, 0.5, 0.7)
    Rf = Rw * uniform(rng, 0.65, 0.85)
    fw = uniform(rng, 0.003, 0.006)
    eps = 0.0008
    parts = []
    if rng.random() < 0.6:
        n = int(rng.integers(2, 6))
        hp = min(uniform(rng, 0.018, 0.03), 0.7 * H)
        s = (H - hp) / (n - 1)
        s = float(np.clip(s, t + 0.002, 0.03))
        fh = s - t + eps
        hp = max(hp, fh + 2.5 * t + 0.002)
        prof = _plate_profile(R, hp, t, fh, Rf, fw, Rw)
        for i in range(n):
            p = _revolve(prof, 36)
            p.apply_translation((0, 0, i * s))
            parts.append(p)
    else:
        hp = min(uniform(rng, 0.018, 0.028), 0.4 * H)
        fh = uniform(rng, 0.002, 0.005)
        parts.append(_revolve(_plate_profile(R, hp, t, fh, Rf, fw, Rw), 48))
        Rb = R * uniform(rng, 0.45, 0.62)
        tb = uniform(rng, 0.003, 0.005)
        hb = H - (fh + t - eps)
        rbb = min(Rb * uniform(rng, 0.3, 0.45), Rw * 0.9)
        Rm = Rb - 0.5 * tb
        z0 = 0.5 * tb
        ctrl = np.array(
            [
                (rbb, z0),
                (rbb + uniform(rng, 0.3, 0.7) * (Rm - rbb), z0),
                (Rm - uniform(rng, 0.0, 0.15) * (Rm - rbb), z0 + uniform(rng, 0.35, 0.7) * (hb - z0)),
                (Rm, hb - 0.5 * tb),
            ]
        )
        mid = np.vstack([[(0.0, z0)], bezier(ctrl, 12, include_start=True)])
        bowl = _revolve(shell_profile(mid, tb), 48)
        bowl.apply_translation((0, 0, fh + t - eps))
        parts.append(bowl)
    mesh = _union(parts)
    mesh = _fit(mesh, W, H)
    return _paint(
        mesh,
        _jitter(
            rng, [(245, 245, 240), (230, 225, 200), (70, 110, 160), (180, 80, 60)][int(rng.integers(4))], 12
        ),
    )


@register_generator("saucepan")
def generate_saucepan(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open saucepan with one long handle (outer revolve + handle, minus the cavity).

    Parts: pot body with a rounded bottom edge and slightly flared rim, wall 2-4 mm, base
    4-7 mm; a long handle (tapered, flattened superelliptic tube) rising at 8-22 degrees along
    +x, with an optional hanging hole; an optional small helper grip opposite (p = 0.25).
    Varies: diameter, height (height / diameter 0.45-0.8), flare, handle length (0.55-0.85 of
    the diameter), width, thickness and angle; steel body, dark or steel handle.
    """
    W, H = _targets(rng, mean_size)
    D = W / uniform(rng, 1.25, 1.4)  # nominal, fixed by _fit
    R = 0.5 * D
    Hn = H
    wall = uniform(rng, 0.002, 0.004)
    base = uniform(rng, 0.004, 0.007)
    fl = uniform(rng, 0.0, 0.006)
    lip = Hn * 0.08
    f = R * uniform(rng, 0.06, 0.15)
    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    outer = [(0.0, 0.0), (R - f, 0.0)] + [(R - f + f * math.sin(a), f - f * math.cos(a)) for a in arc]
    outer += [(R, f), (R, Hn - lip), (R + fl, Hn), (0.0, Hn)]
    fi = max(f - wall, 0.002)
    ri = R - wall
    cav = [(0.0, base), (ri - fi, base)] + [
        (ri - fi + fi * math.sin(a), base + fi - fi * math.cos(a)) for a in arc
    ]
    cav += [(ri, base + fi), (ri, Hn - lip), (ri + fl * (1 + 0.01 / lip), Hn + 0.01), (0.0, Hn + 0.01)]
    Lh = D * uniform(rng, 0.55, 0.85)
    ang = math.radians(uniform(rng, 8.0, 22.0))
    hw = uniform(rng, 0.009, 0.014)
    ht = uniform(rng, 0.005, 0.009)
    zh = Hn - lip - 1.2 * ht
    s = np.linspace(0.0, 1.0, 14)
    x = R * 0.6 + (Lh + 0.4 * R) * s
    dz = np.maximum(x - R, 0.0) * math.tan(ang)
    path = np.column_stack([x, np.zeros_like(x), zh + dz])
    a = hw * (0.7 + 0.45 * s)
    b = ht * (0.9 + 0.2 * s)
    handle = _sweep(path, a, b, n=12, side=(0, 1, 0), p=3.0, ext=(0.0, 0.6 * hw))
    parts = [_revolve(outer, 40), handle]
    if rng.random() < 0.25:
        grip = _sweep(
            np.array([(-R * 0.9, 0, zh), (-R - 0.02, 0, zh + 0.002), (-R - 0.035, 0, zh + 0.004)]),
            hw * 1.5,
            ht * 0.8,
            n=10,
            p=3.0,
            ext=(0, 0.01),
        )
        parts.append(grip)
    cutters = [_revolve(cav, 40)]
    if rng.random() < 0.6:
        xh = x[-1] - 0.8 * hw
        cutters.append(_cyl(0.45 * hw, zh - 0.05, zh + Lh + 0.05, 12, center=(xh, 0.0)))
    mesh = _diff([_union(parts)] + cutters)
    v = mesh.vertices
    cols = np.tile(_jitter(rng, STEEL, 8), (len(v), 1))
    if rng.random() < 0.6:
        cols[np.abs(v[:, 0]) > R + fl + 0.01] = _jitter(rng, (35, 35, 35), 10)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("tea_pot")
def generate_tea_pot(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A teapot: revolved body with foot, lid and knob, plus a spout and a handle.

    Parts: body (foot ring, Bezier belly, shoulder), lid dome with a rounded knob (all one
    revolved profile), a tapered spout tube curving up from the +x side, and a C-shaped
    handle tube on the -x side.  Varies: width, height, belly height and squatness, lid
    radius, knob size, spout length / angle / radius, handle span and thickness; glaze colour.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W / uniform(rng, 1.5, 1.75)  # body radius, nominal (fixed by _fit)
    Hb = H * uniform(rng, 0.62, 0.75)  # top of body (lid seat)
    Rf = R * uniform(rng, 0.5, 0.7)
    fh = Hb * uniform(rng, 0.02, 0.05)
    zm = Hb * uniform(rng, 0.35, 0.5)
    Rl = R * uniform(rng, 0.45, 0.65)
    Hl = Hb + (H - Hb) * uniform(rng, 0.45, 0.65)
    rk = Rl * uniform(rng, 0.12, 0.2)
    Hk = H - Hl
    body = _bez_chain(
        (Rf, fh),
        [
            ((R * 0.95, fh), (R, zm - 0.4 * zm), (R, zm)),
            ((R, zm + 0.5 * (Hb - zm)), (Rl * 1.2, Hb), (Rl, Hb)),
        ],
        count=6,
    )
    lid = bezier(np.array([(Rl * 0.97, Hb + 0.01 * H), (Rl * 0.9, Hl), (rk * 2, Hl), (rk, Hl)]), 5)
    knob = bezier(np.array([(rk, Hl + 0.3 * Hk), (rk * 2.3, Hl + 0.5 * Hk), (rk * 2.0, H), (0.001, H)]), 5)
    prof = [(0.0, 0.0), (Rf * 0.97, 0.0)] + [tuple(p) for p in body] + [(Rl * 0.97, Hb)]
    prof += [tuple(p) for p in lid] + [tuple(p) for p in knob[:-1]] + [(0.0, H)]
    main = _revolve(prof, 36)
    # radius of the body at height z (for attaching spout / handle inside the body)
    bz = body[:, 1]
    br = body[:, 0]

    def rad(z):
        return float(np.interp(z, bz, br))

    # spout
    zs0 = Hb * uniform(rng, 0.25, 0.4)
    Ls = R * uniform(rng, 0.4, 0.6)
    zs1 = Hb * uniform(rng, 0.9, 1.05)
    c = np.array(
        [(rad(zs0) * 0.5, zs0), (R + 0.3 * Ls, zs0), (R + 0.6 * Ls, zs1 - 0.4 * (zs1 - zs0)), (R + Ls, zs1)]
    )
    sp = bezier(c, 10, include_start=True)
    r0 = R * uniform(rng, 0.22, 0.3)
    r1 = R * uniform(rng, 0.07, 0.11)
    rs = r0 + (r1 - r0) * np.linspace(0, 1, len(sp)) ** 0.7
    spout = _sweep(np.column_stack([sp[:, 0], np.zeros(len(sp)), sp[:, 1]]), rs, rs, n=12, side=(0, 1, 0))
    # handle
    za = Hb * uniform(rng, 0.75, 0.9)
    zb = Hb * uniform(rng, 0.2, 0.35)
    Lh = R * uniform(rng, 0.22, 0.32)
    ht = R * uniform(rng, 0.07, 0.1)
    hc = np.array(
        [(-rad(za) * 0.8, za), (-R - 1.3 * Lh, za + 0.15 * Hb), (-R - 1.2 * Lh, zb), (-rad(zb) * 0.8, zb)]
    )
    hp = bezier(hc, 14, include_start=True)
    handle = _sweep(
        np.column_stack([hp[:, 0], np.zeros(len(hp)), hp[:, 1]]), ht * 1.2, ht, n=10, side=(0, 1, 0), p=2.5
    )
    mesh = _union([main, spout, handle])
    mesh = _fit(mesh, W, H)
    return _paint(
        mesh,
        _jitter(
            rng,
            [(240, 240, 235), (60, 90, 140), (150, 60, 40), (40, 40, 40), (120, 160, 120)][
                int(rng.integers(5))
            ],
            15,
        ),
    )
