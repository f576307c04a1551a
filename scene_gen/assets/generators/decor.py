"""Procedural generators: decoration (globe, plant, mirror).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._misc_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._misc_helpers import (
    _cyl,
    _difference,
    _ellipsoid,
    _fill,
    _fit_xy,
    _hull,
    _mean_h,
    _paint,
    _pick,
    _sphere_pts,
    _superellipse,
    _tube,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import factor, finalize, revolve, uniform
from scene_gen.assets.sizing import mean_yaw_width

GREEN = (60, 130, 50)


# --------------------------------------------------------------------------
# globe
# --------------------------------------------------------------------------


@register_generator("globe")
def generate_globe(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Desk globe: sphere on a tilted axis, a meridian arc (half or full ring), post and round base.

    The sphere's axis is tilted 0-25 deg about y; pins along the axis join the
    sphere to the meridian, whose lowest point sits on a vertical post standing
    on a revolved base.  The sphere, ring and base scale together (the sphere
    stays round) so the yaw-averaged width matches; the post length takes up
    the sampled height (correlated with the width factor).  Varies: size, tilt, meridian gap/thickness, half or
    full ring, base radius, thickness and profile, land-mass colouring.
    """
    f = factor(rng)  # sphere and stand scale together (proportions stay realistic)
    target_w = _mean_h(mean_size) * f
    height = mean_size[2] * f * factor(rng, 0.06)
    alpha = math.radians(uniform(rng, 0.0, 25.0))
    gap = uniform(rng, 0.03, 0.07)
    tube_r = uniform(rng, 0.02, 0.035)
    rm = 1.0 + gap + tube_r
    full = rng.random() < 0.3
    # unit-radius top assembly centred at the sphere centre
    ang = np.linspace(0.0, np.pi, 17)
    prof = np.column_stack([np.sin(ang), -np.cos(ang)])
    prof[0, 0] = prof[-1, 0] = 0.0
    sph = revolve(prof, sections=32)
    axis = np.array((math.sin(alpha), 0.0, math.cos(alpha)))
    sph.apply_transform(trimesh.transformations.rotation_matrix(alpha, (0, 1, 0)))
    if full:
        th = 2.0 * np.pi * np.arange(40) / 40
        ring = _tube(np.column_stack([rm * np.sin(th), np.zeros(40), rm * np.cos(th)]), tube_r, nv=8, closed=True)
    else:
        th = np.linspace(alpha, alpha + np.pi, 25)
        ring = _tube(np.column_stack([rm * np.sin(th), np.zeros(25), rm * np.cos(th)]), tube_r, nv=8)
    pins = [_cyl(s * 0.9 * axis, s * (rm + 0.4 * tube_r) * axis, 0.6 * tube_r, 10) for s in (-1, 1)]
    top = _union([sph, ring] + pins)
    s = target_w / mean_yaw_width(top)
    top.apply_scale(s)
    r_base = s * uniform(rng, 0.45, 0.7)
    t_base = s * uniform(rng, 0.05, 0.12)
    post_r = s * tube_r * uniform(rng, 0.8, 1.3)
    z_low = height - (top.bounds[1, 2] + s * rm)  # z of the ring's bottom centre line
    z_low = max(z_low, t_base + 0.003)
    top.apply_translation((0.0, 0.0, z_low + s * rm))
    dome = uniform(rng, 0.2, 0.6)
    base = revolve(np.array([(0.0, 0.0), (r_base, 0.0), (r_base, 0.3 * t_base), (r_base * (1 - 0.5 * dome), t_base),
                             (0.0, t_base + 0.001)]), sections=36)
    post = _cyl((0, 0, 0.5 * t_base), (0, 0, z_low + 0.3 * s * tube_r), post_r, 12)
    globe = _union([top, base, post])
    lo, hi = globe.bounds
    c_world = np.array((-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), z_low + s * rm - lo[2]))
    finalize(globe)
    # colours: sea / land on the sphere, metal elsewhere
    v = globe.vertices
    d = np.linalg.norm(v - c_world, axis=1)
    on_sphere = np.abs(d - s) < 1e-4 * s
    col = _fill(globe, _pick(rng, [(190, 160, 60), (60, 60, 60), (150, 110, 70)]))
    col[on_sphere] = (40, 90, 170)
    nland = int(rng.integers(4, 8))
    dirs = rng.standard_normal((nland, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    radii = rng.uniform(0.3, 0.7, nland)
    u = (v - c_world) / np.maximum(d, 1e-12)[:, None]
    land = np.any(u @ dirs.T > np.cos(radii)[None, :], axis=1)
    col[on_sphere & land] = (70, 140, 60)
    return _paint(globe, col)


# --------------------------------------------------------------------------
# mirror
# --------------------------------------------------------------------------


@register_generator("mirror")
def generate_mirror(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Standing table mirror: framed glass facing -y on a stand.

    Sub-types: pivot mirror (round/oval frame held at its sides by two posts
    of a yoke on an oval foot), stem mirror (frame on a single post and a round
    base) and easel mirror (rounded-rectangle frame leaning back 8-18 deg on a
    rear kick-stand).  The glass is a shallow recess in the frame's front.
    Varies: sub-type, frame shape (superellipse exponent), size and aspect,
    frame depth and rim width, post/base sizes, lean angle, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    kind = rng.choice(["pivot", "stem", "easel"], p=[0.4, 0.35, 0.25])
    fw = 0.12  # nominal frame width; _fit_xy rescales
    tf = uniform(rng, 0.01, 0.018)
    rim = uniform(rng, 0.006, 0.012)
    rec = uniform(rng, 0.0015, 0.003)
    parts = []
    if kind == "easel":
        p = uniform(rng, 4.0, 8.0)
        lean = math.radians(uniform(rng, 8.0, 18.0))
        fh = (height - 0.5 * tf * math.sin(lean)) / math.cos(lean)
        fw = fh * uniform(rng, 0.6, 0.85)
        zc = 0.5 * fh
    else:
        p = 2.0 if rng.random() < 0.6 else uniform(rng, 2.5, 4.0)
        fh = fw * uniform(rng, 1.0, 1.35)
        zc = height - 0.5 * fh
    n = 40
    outer = _superellipse(0.5 * fw, 0.5 * fh, p, n, 0.0, zc)
    inner = _superellipse(0.5 * fw - rim, 0.5 * fh - rim, p, n, 0.0, zc)
    frame = _hull(np.vstack([np.column_stack([outer[:, 0], np.full(n, y), outer[:, 1]]) for y in (-0.5 * tf, 0.5 * tf)]))
    glass = _hull(np.vstack([np.column_stack([inner[:, 0], np.full(n, y), inner[:, 1]]) for y in (-0.5 * tf - 0.01, -0.5 * tf + rec)]))
    frame = _difference([frame, glass])
    post_r = uniform(rng, 0.004, 0.007)
    if kind == "pivot":
        gap = uniform(rng, 0.004, 0.01)
        xp = 0.5 * fw + gap + post_r
        tb = uniform(rng, 0.008, 0.015)
        depth = uniform(rng, 0.05, 0.08)
        base = _hull(np.vstack([_sphere_pts((sx * xp, 0.0, z), (0.5 * depth, 0.5 * depth, 0.0)) for sx in (-1, 1) for z in (0.0, tb)]))
        parts += [base]
        for sx in (-1, 1):
            parts.append(_cyl((sx * xp, 0.0, 0.5 * tb), (sx * xp, 0.0, zc + 1.5 * post_r), post_r, 12))
            parts.append(_cyl((sx * (xp + 0.5 * post_r), 0.0, zc), (sx * (0.5 * fw - 0.5 * rim), 0.0, zc), 0.7 * post_r, 10))
    elif kind == "stem":
        tb = uniform(rng, 0.008, 0.015)
        rb = fw * uniform(rng, 0.3, 0.45)
        parts.append(revolve(np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.5 * tb), (0.7 * rb, tb), (0.0, tb + 0.001)]), sections=32))
        parts.append(_cyl((0, 0, 0.5 * tb), (0, 0, zc - 0.5 * fh + 0.6 * rim), post_r * 1.3, 12))
    else:
        # lean back (top towards +y) about the bottom edge, then a kick-stand behind
        frame.apply_transform(trimesh.transformations.rotation_matrix(-lean, (1, 0, 0), point=(0, 0.5 * tf, 0)))
        lo_z = frame.bounds[0, 2]
        frame.apply_translation((0, 0, -lo_z))
        sw = fw * uniform(rng, 0.15, 0.3)
        zt = 0.6 * fh * math.cos(lean)
        yt = 0.5 * tf + 0.6 * fh * math.sin(lean) - 0.002
        reach = uniform(rng, 0.05, 0.08)
        st = 0.004
        kp = []
        for x in (-0.5 * sw, 0.5 * sw):
            kp += [(x, yt, zt), (x, yt - st, zt), (x, yt + reach, 0.0), (x, yt + reach - st * 1.5, 0.0)]
        parts.append(_hull(kp))
    parts.insert(0, frame)
    mirror = finalize(_union(parts))
    _fit_xy(mirror, target_w)
    finalize(mirror)
    col = _fill(mirror, _pick(rng, [(200, 170, 80), (30, 30, 30), (230, 230, 230), (150, 100, 60)]))
    return _paint(mirror, col)


# --------------------------------------------------------------------------
# plant
# --------------------------------------------------------------------------


@register_generator("plant")
def generate_plant(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Potted plant: revolved pot (optional lip) with a recessed soil surface, stems and leaves.

    Sub-types: leafy plant (4-8 curved tapering stems each ending in a leaf,
    some with a second leaf), rosette (8-12 leaves radiating from the soil)
    and upright blades (6-10 tall narrow leaves, snake-plant style).  Leaves
    are thin ellipsoids whose bases overlap their stems / the soil, so the
    whole plant is one solid.  The footprint is scaled to the yaw-averaged
    width, heights come from the height factor.  Varies: sub-type, pot height
    share, taper, lip, soil depth, stem/leaf counts, directions, curvature and
    sizes, pot colour.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    kind = rng.choice(["leafy", "rosette", "blades"], p=[0.5, 0.2, 0.3])
    hp = height * (uniform(rng, 0.3, 0.42) if kind != "rosette" else uniform(rng, 0.45, 0.6))
    rp = 0.05  # nominal pot radius; the plant spreads ~2x beyond it; _fit_xy rescales
    rb = rp * uniform(rng, 0.65, 0.85)
    wall = uniform(rng, 0.004, 0.007)
    soil_d = uniform(rng, 0.006, 0.015)
    z_soil = hp - soil_d
    prof = [(0.0, 0.0), (rb, 0.0), (rb, 0.003)]
    lip = rng.random() < 0.6
    if lip:
        lh = hp * uniform(rng, 0.12, 0.2)
        lw = uniform(rng, 0.003, 0.007)
        r_lb = rb + (rp - rb) * (hp - lh) / hp
        prof += [(r_lb, hp - lh), (r_lb + lw, hp - lh), (rp + lw, hp)]
    else:
        prof += [(rp, hp)]
    prof += [(rp - wall, hp), (rp - wall - (rp - rb) * soil_d / hp, z_soil), (0.0, z_soil)]
    pot = revolve(np.array(prof), sections=32)
    r_soil = rp - wall - (rp - rb) * soil_d / hp
    parts = [pot]
    h_fol = height - z_soil
    thick = uniform(rng, 0.0012, 0.002)

    def leaf(base, direction, ll, lw):
        dvec = np.asarray(direction, dtype=np.float64)
        dvec /= np.linalg.norm(dvec)
        side = np.cross(dvec, (0.0, 0.0, 1.0))
        if np.linalg.norm(side) < 1e-6:
            side = np.array((1.0, 0.0, 0.0))
        side /= np.linalg.norm(side)
        nrm = np.cross(dvec, side)
        rot = np.column_stack([dvec, side, nrm])
        return _ellipsoid(np.asarray(base) + 0.45 * ll * dvec, (0.5 * ll, 0.5 * lw, thick), rot)

    if kind == "leafy":
        ns = int(rng.integers(4, 9))
        az0 = uniform(rng, 0.0, 2 * np.pi)
        for i in range(ns):
            az = az0 + 2 * np.pi * i / ns + uniform(rng, -0.3, 0.3)
            reach = rp * uniform(rng, 0.5, 1.1)
            top = uniform(rng, 0.45, 0.85) * h_fol
            u = np.array((math.cos(az), math.sin(az), 0.0))
            start = np.array((0.0, 0.0, z_soil - 0.004)) + 0.3 * r_soil * u * uniform(rng, 0.25, 1.0)
            end = np.array((0.0, 0.0, z_soil + top)) + reach * u
            ctrl = np.array([start, start + (0, 0, 0.5 * top), end - 0.3 * reach * u, end])
            tpar = np.linspace(0.0, 1.0, 8)[:, None]
            path = ((1 - tpar) ** 3 * ctrl[0] + 3 * (1 - tpar) ** 2 * tpar * ctrl[1]
                    + 3 * (1 - tpar) * tpar**2 * ctrl[2] + tpar**3 * ctrl[3])
            sr = uniform(rng, 0.0015, 0.0025)
            parts.append(_tube(path, np.linspace(sr, 0.7 * sr, 8), nv=5))
            ll = h_fol * uniform(rng, 0.25, 0.4)
            ldir = u * uniform(rng, 0.6, 1.2) + np.array((0, 0, uniform(rng, -0.2, 0.5)))
            parts.append(leaf(end - 0.002 * u, ldir, ll, ll * uniform(rng, 0.35, 0.55)))
            if rng.random() < 0.5:
                mid_pt = path[4]
                side = np.cross(u, (0, 0, 1))
                sgn = 1.0 if rng.random() < 0.5 else -1.0
                d2 = 0.7 * side * sgn + 0.4 * u + np.array((0, 0, 0.3))
                parts.append(leaf(mid_pt, d2, 0.7 * ll, 0.7 * ll * 0.45))
    elif kind == "rosette":
        nl = int(rng.integers(8, 13))
        for i in range(nl):
            az = 2 * np.pi * i / nl + uniform(rng, -0.2, 0.2)
            u = np.array((math.cos(az), math.sin(az), 0.0))
            elev = uniform(rng, 0.35, 1.2)
            dvec = u * math.cos(elev) + np.array((0, 0, math.sin(elev)))
            ll = max(h_fol * uniform(rng, 0.8, 1.05) / max(math.sin(elev), 0.5), rp * 1.2)
            ll = min(ll, h_fol / max(0.9 * math.sin(elev), 0.1))
            parts.append(leaf(np.array((0.0, 0.0, z_soil - 0.003)) + 0.2 * r_soil * u, dvec, ll, ll * uniform(rng, 0.25, 0.4)))
    else:
        nl = int(rng.integers(6, 11))
        for _ in range(nl):
            az = uniform(rng, 0.0, 2 * np.pi)
            u = np.array((math.cos(az), math.sin(az), 0.0))
            tilt = uniform(rng, 0.15, 0.5)
            dvec = u * math.sin(tilt) + np.array((0, 0, math.cos(tilt)))
            ll = h_fol * uniform(rng, 0.75, 1.0) / math.cos(tilt)
            b = np.array((0.0, 0.0, z_soil - 0.01)) + 0.5 * r_soil * uniform(rng, 0.0, 1.0) * u
            parts.append(leaf(b, dvec, ll * 1.05, ll * uniform(rng, 0.1, 0.18)))
    plant = finalize(_union(parts))
    # keep the requested height (leaf tips may overshoot or undershoot a little)
    s_xy = _fit_xy(plant, target_w)
    finalize(plant)
    v = plant.vertices
    r = np.hypot(v[:, 0], v[:, 1]) / s_xy
    col = np.tile(np.array(GREEN, dtype=np.uint8), (len(v), 1))
    potc = _pick(rng, [(190, 95, 60), (230, 230, 225), (60, 60, 70), (140, 160, 180)])
    on_pot = (v[:, 2] <= hp + 1e-6) & (r >= r_soil - 1e-4)
    col[on_pot] = potc
    col[v[:, 2] < z_soil - 1e-6] = potc
    col[np.abs(v[:, 2] - z_soil) < 1e-6] = (80, 55, 35)
    return _paint(plant, col)
