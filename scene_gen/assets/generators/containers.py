"""Procedural generators: bottles, jars, vases and candles (revolved containers).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._kitchen_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._kitchen_helpers import (
    _bez_chain,
    _diff,
    _fit,
    _jitter,
    _paint,
    _pick,
    _revolve,
    _rgba,
    _targets,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, shell_profile, uniform

# --------------------------------------------------------------------------
# containers and revolved objects
# --------------------------------------------------------------------------


@register_generator("bottle")
def generate_bottle(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed bottle with a cap (one revolved profile).

    Parts: bottom punt, cylindrical or slightly tapered body with a rounded bottom edge, a
    Bezier shoulder, a neck with a lip bead and a screw cap (or cork).  Varies: diameter and
    height, punt depth, shoulder height (wine: long shoulder and neck; water: short neck),
    neck radius and length, cap size, body taper; coloured glass/plastic with a darker cap.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    kind = rng.choice(3, p=[0.4, 0.35, 0.25])  # wine/beer, water/soda, squat sauce bottle
    if kind == 0:
        rn = R * uniform(rng, 0.28, 0.38)
        zs = H * uniform(rng, 0.5, 0.65)
        zn = zs + H * uniform(rng, 0.12, 0.2)
    elif kind == 1:
        rn = R * uniform(rng, 0.33, 0.45)
        zs = H * uniform(rng, 0.62, 0.75)
        zn = zs + H * uniform(rng, 0.08, 0.13)
    else:
        rn = R * uniform(rng, 0.4, 0.55)
        zs = H * uniform(rng, 0.55, 0.7)
        zn = zs + H * uniform(rng, 0.1, 0.16)
    hc = H * uniform(rng, 0.04, 0.08)
    rc = rn * uniform(rng, 1.05, 1.2)
    zn = min(zn, H - hc - 0.06 * H)
    r_bot = R * uniform(rng, 0.95, 1.0)
    f = R * uniform(rng, 0.08, 0.18)
    punt = H * uniform(rng, 0.0, 0.05) if kind == 0 else H * uniform(rng, 0.0, 0.015)
    lip_z = H - hc - H * 0.012
    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    prof = [(0.0, punt), (r_bot - f, 0.0)]
    prof += [(r_bot - f + f * math.sin(t), f - f * math.cos(t)) for t in arc]
    prof += [(r_bot, f)]
    shoulder = bezier(
        np.array([(R, zs), (R, zs + 0.45 * (zn - zs)), (rn, zn - 0.5 * (zn - zs)), (rn, zn)]), 8
    )
    prof += [(R, zs)] + [tuple(p) for p in shoulder]
    prof += [
        (rn, lip_z - 0.01 * H),
        (rn * 1.12, lip_z - 0.006 * H),
        (rn * 1.12, lip_z),
        (rc, lip_z + 0.004 * H),
    ]
    cf = 0.15 * (rc if rc < hc else hc)
    prof += [(rc, H - cf), (rc - cf, H), (0.0, H)]
    mesh = _revolve(prof, 40)
    glass = [(40, 110, 50), (120, 70, 30), (200, 215, 225), (60, 120, 180)][int(rng.integers(4))]
    body = _jitter(rng, glass)
    cap = _jitter(rng, [(200, 180, 60), (30, 30, 30), (210, 40, 40), (240, 240, 240)][int(rng.integers(4))])
    z = mesh.vertices[:, 2]
    cols = _pick(z > lip_z + 1e-9, cap, body)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


@register_generator("jar")
def generate_jar(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open jar (no lid): revolved outer solid minus a revolved cavity.

    Parts: rounded base edge, straight or slightly bulging body, a shoulder narrowing to a
    wide mouth, screw-thread beads on the neck, wall 2.5-5 mm, base 4-9 mm.  Varies: diameter,
    height, body bulge, shoulder height and mouth radius (0.7-0.95 of the body), neck height,
    number of thread beads (0-2); glass / ceramic colour.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    wall = uniform(rng, 0.0025, 0.005)
    base = uniform(rng, 0.004, 0.009)
    rn = R * uniform(rng, 0.7, 0.95)
    zs = H * uniform(rng, 0.65, 0.82)
    zn = zs + (H - zs) * uniform(rng, 0.3, 0.55)
    bulge = R * uniform(rng, 0.0, 0.06)
    f = R * uniform(rng, 0.08, 0.16)
    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    rb = R - bulge
    outer = [(0.0, 0.0), (rb - f, 0.0)]
    outer += [(rb - f + f * math.sin(t), f - f * math.cos(t)) for t in arc]
    body = bezier(np.array([(rb, f), (R, f + 0.3 * (zs - f)), (R, zs - 0.3 * (zs - f)), (R, zs)]), 6)
    outer += [(rb, f)] + [tuple(p) for p in body]
    sh = bezier(np.array([(R, zs), (R, zs + 0.6 * (zn - zs)), (rn, zn - 0.4 * (zn - zs)), (rn, zn)]), 6)
    outer += [tuple(p) for p in sh]
    n_thr = int(rng.integers(0, 3))
    top = H
    th = min(0.0025, 0.3 * (H - zn) / max(n_thr, 1))
    z = zn + 0.25 * (H - zn)
    for _ in range(n_thr):
        outer += [(rn, z), (rn + 0.6 * th + 0.0008, z + 0.5 * th), (rn, z + th)]
        z += 1.8 * th
    outer += [(rn, top), (0.0, top)]
    ri = rn - wall
    fi = max(f - wall, 0.002)
    cav = [(0.0, base), (R - bulge - wall - fi, base)]
    cav += [(rb - wall - fi + fi * math.sin(t), base + fi - fi * math.cos(t)) for t in arc]
    cb = bezier(
        np.array(
            [
                (rb - wall, base + fi),
                (R - wall, base + fi + 0.3 * (zs - base - fi)),
                (R - wall, zs - 0.3 * (zs - base)),
                (R - wall, zs),
            ]
        ),
        6,
    )
    cav += [(rb - wall, base + fi)] + [tuple(p) for p in cb]
    cs = bezier(
        np.array([(R - wall, zs), (R - wall, zs + 0.6 * (zn - zs)), (ri, zn - 0.4 * (zn - zs)), (ri, zn)]), 6
    )
    cav += [tuple(p) for p in cs] + [(ri, H + 0.01), (0.0, H + 0.01)]
    mesh = _diff([_revolve(outer, 36), _revolve(cav, 36)])
    mesh = _fit(mesh, W, H)
    return _paint(mesh, _jitter(rng, [(170, 200, 190), (230, 225, 210), (120, 90, 60)][int(rng.integers(3))]))


@register_generator("vase")
def generate_vase(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open vase: a thick-walled revolved shell (offset mid-surface, rounded rim).

    The mid-surface is a flat base followed by a chain of Beziers through a belly, a waist /
    neck and a (possibly flared) mouth.  Varies: diameter, height, belly height and radius,
    neck radius (0.35-0.8 of the belly), mouth flare, wall thickness (3-6 mm), optional
    vertical fluting (radial modulation, 6-12 flutes); ceramic colour.
    """
    W, H = _targets(rng, mean_size)
    t = uniform(rng, 0.003, 0.006)
    R = 0.5 * W - 0.5 * t
    rb = R * uniform(rng, 0.45, 0.75)
    zb = H * uniform(rng, 0.25, 0.5)  # belly height
    rn = R * uniform(rng, 0.35, 0.8)
    zn = H * uniform(rng, 0.7, 0.85)
    rm = min(R * uniform(rng, 0.45, 1.0), R)  # mouth radius
    z0 = 0.5 * t
    mid = _bez_chain(
        (0.0, z0),
        [
            ((0.6 * rb, z0), (rb, z0), (rb, z0 + 1e-3)),
            ((R, z0 + 0.3 * zb), (R, zb - 0.2 * zb), (R, zb)),
            ((R, zb + 0.4 * (zn - zb)), (rn, zn - 0.4 * (zn - zb)), (rn, zn)),
            ((rn, zn + 0.4 * (H - zn)), (rm, H - 0.4 * (H - zn)), (rm, H - 0.5 * t)),
        ],
        count=5,
    )
    mid = mid[np.r_[True, np.linalg.norm(np.diff(mid, axis=0), axis=1) > 1e-6]]
    prof = shell_profile(mid, t)
    mod = None
    if rng.random() < 0.35:
        k = int(rng.integers(6, 13))
        amp = uniform(rng, 0.02, 0.05)
        mod = lambda th, z: 1.0 + amp * np.cos(k * th) * np.clip(z / H, 0.0, 1.0)  # noqa: E731
    mesh = _fit(_revolve(prof, 40, mod), W, H)
    return _paint(
        mesh,
        _jitter(
            rng, [(200, 60, 50), (40, 80, 160), (230, 230, 220), (90, 140, 100)][int(rng.integers(4))], 25
        ),
    )


@register_generator("candle")
def generate_candle(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A candle (one revolved profile): a pillar candle, or a taper candle in a candlestick.

    Pillar (p = 0.6): chamfered cylinder with a melted, dished top and a wick.  Candlestick
    (p = 0.4): a wide base disc, a Bezier stem, a drip cup and a thin taper candle with a
    pointed tip and a wick.  Varies: sub-type, overall width and height, dish depth, stem
    shape, cup size, candle radius; wax colour, black wick, metal holder.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    rw = max(0.0012, 0.012 * R)
    wick = H * uniform(rng, 0.03, 0.06)
    if rng.random() < 0.6:
        kind = "pillar"
        c = R * uniform(rng, 0.03, 0.08)
        hc = H - wick
        dip = min(uniform(rng, 0.005, 0.02), 0.2 * hc)
        prof = [
            (0.0, 0.0),
            (R - c, 0.0),
            (R, c),
            (R, hc - 0.6 * dip),
            (R * 0.96, hc),
            (R * 0.85, hc - 0.5 * dip),
            (R * 0.4, hc - dip),
            (rw, hc - dip),
            (rw, H),
            (0.0, H),
        ]
        wax_z = hc - dip + 1e-9
    else:
        kind = "taper"
        tb = H * uniform(rng, 0.02, 0.04)
        rs = R * uniform(rng, 0.12, 0.22)
        zc = H * uniform(rng, 0.2, 0.45)
        rc = R * uniform(rng, 0.35, 0.6)
        rcand = min(R * uniform(rng, 0.2, 0.3), 0.8 * rc)
        tip = H * uniform(rng, 0.03, 0.06)
        top = H - wick
        stem = bezier(np.array([(R, tb), (rs, tb + 0.1 * zc), (rs * 1.2, zc * 0.5), (rs, zc - 0.15 * zc)]), 6)
        cup = bezier(
            np.array([(rs, zc - 0.15 * zc), (rs * 1.5, zc - 0.03 * zc), (rc, zc - 0.05 * zc), (rc, zc)]), 4
        )
        prof = [(0.0, 0.0), (R, 0.0)] + [tuple(p) for p in stem] + [tuple(p) for p in cup]
        prof += [
            (rc, zc + 0.02 * H),
            (rcand, zc + 0.02 * H),
            (rcand, top - tip),
            (rcand * 0.5, top),
            (rw, top),
            (rw, H),
            (0.0, H),
        ]
        wax_z = zc + 0.02 * H + 1e-9
    mesh = _revolve(prof, 32)
    v = mesh.vertices
    r = np.linalg.norm(v[:, :2], axis=1)
    wax = _jitter(
        rng, [(245, 240, 225), (200, 30, 40), (240, 220, 150), (150, 190, 220)][int(rng.integers(4))], 10
    )
    cols = np.tile(wax, (len(v), 1))
    cols[(r <= rw * 1.0001) & (v[:, 2] > wax_z)] = _rgba(20, 20, 20)
    if kind == "taper":
        cols[v[:, 2] < wax_z] = _jitter(rng, (200, 170, 90))
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)
