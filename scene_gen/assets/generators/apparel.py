"""Procedural generators: bags and headwear (bag, cap, hat).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._misc_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._misc_helpers import (
    FABRIC,
    _dedupe,
    _difference,
    _ellipsoid,
    _fill,
    _fit_xy,
    _hull,
    _mean_h,
    _paint,
    _pick,
    _sphere_pts,
    _tube,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import factor, finalize, revolve, shell_profile, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width

# --------------------------------------------------------------------------
# bag
# --------------------------------------------------------------------------


@register_generator("bag")
def generate_bag(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Handbag / tote: rounded, upward-tapering body plus one or two handle loops.

    Parts: convex body (hull of eight corner spheres, narrower at the top),
    one centred or two front/back arched handle tubes rooted in the top, and
    optionally a front flap.  Varies: footprint aspect (1.4-1.8), size
    (factor on the yaw-averaged width and on the height), handle share of the
    height (20-38 %), tapers, corner radius, handle count/span/thickness,
    flap presence and size, colours.
    """
    aspect = uniform(rng, 1.3, 1.7)
    target_w = _mean_h(mean_size) * factor(rng)
    w, d = rectangle_sides_for_mean_width(target_w, aspect)
    height = mean_size[2] * factor(rng)
    hb = height * (1.0 - uniform(rng, 0.2, 0.38))
    tw, td = uniform(rng, 0.72, 1.0), uniform(rng, 0.6, 0.95)
    rc = min(d * uniform(rng, 0.1, 0.2), 0.2 * hb)
    pts = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            pts.append(_sphere_pts((sx * (0.5 * w - rc), sy * (0.5 * d - rc), rc), (rc, rc, rc)))
            pts.append(_sphere_pts((sx * (0.5 * w * tw - rc), sy * (0.5 * d * td - rc), hb - rc), (rc, rc, rc)))
    body = _hull(np.vstack(pts))
    parts = [body]
    tube_r = uniform(rng, 0.004, 0.007)
    two = rng.random() < 0.7
    hx = (0.5 * w * tw - rc) * uniform(rng, 0.45, 0.8)
    rise = height - hb - tube_r
    ys = [0.0] if not two else [s * 0.5 * (0.5 * d * td - rc) for s in (-1, 1)]
    phi = np.linspace(0.0, np.pi, 17)
    for y in ys:
        arc = np.column_stack([hx * np.cos(phi), np.full(17, y), hb + rise * np.sin(phi)])
        path = np.vstack([[(hx, y, hb - 0.012)], arc, [(-hx, y, hb - 0.012)]])
        parts.append(_tube(path, tube_r, nv=8))
    flap = rng.random() < 0.4
    if flap:
        fw = 0.5 * w * tw * uniform(rng, 0.5, 0.85)
        z0 = hb * uniform(rng, 0.45, 0.7)
        ft = uniform(rng, 0.002, 0.004)

        def y_front(z):  # front (-y) face of the body's flat region at height z
            f = (z - rc) / (hb - 2 * rc)
            return -(0.5 * d + (0.5 * d * td - 0.5 * d) * f)

        fpts = []
        for z in (z0, hb - 0.5 * rc):
            for x in (-fw, fw):
                fpts += [(x, y_front(z) - ft, z), (x, y_front(z) + 0.01, z)]
        parts.append(_hull(fpts))
    bag = finalize(_union(parts))
    _fit_xy(bag, target_w)
    finalize(bag)
    body_c = _pick(rng, FABRIC)
    handle_c = (body_c * 0.55).astype(np.uint8)
    col = _fill(bag, body_c)
    col[bag.vertices[:, 2] > hb + 0.001] = handle_c
    return _paint(bag, col)


# --------------------------------------------------------------------------
# cap
# --------------------------------------------------------------------------


@register_generator("cap")
def generate_cap(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Baseball cap: hollow oval dome crown, flat D-shaped front brim, top button.

    The crown is a filled superellipse dome minus a slightly smaller dome (so it
    is a shell open at the bottom); the brim is a convex D-shaped slab,
    optionally tilted up at the front, joined to the crown front and cut by
    the crown's interior.  Varies: crown oval ratio, dome fullness, brim length,
    width and tilt, shell and brim thickness, button size, overall size
    (yaw-averaged width and height factors), colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    ay = 0.095  # nominal half-length; _fit_xy rescales
    ax = ay * uniform(rng, 0.82, 0.92)
    btn = uniform(rng, 0.004, 0.007)
    hc = height - 0.8 * btn
    t = uniform(rng, 0.003, 0.005)
    pw = uniform(rng, 2.0, 2.8)  # superellipse fullness of the dome
    ang = np.linspace(0.0, 0.5 * np.pi, 14)
    s, c = np.sin(ang), np.cos(ang)
    r_out = s ** (2.0 / pw)
    z_out = hc * c ** (2.0 / pw)
    outer = np.vstack([[(0.0, 0.0)], np.column_stack([r_out, z_out])[::-1][:-1], [(0.0, hc)]])
    outer[:, 0] *= ay
    outer = np.vstack([[(0.0, 0.0), (ay, 0.0)], outer[1:]])
    # inner dome: same shape shrunk by t, bottom below z = 0
    inner = np.column_stack([(ay - t) * r_out, (hc - t) * c ** (2.0 / pw)])[::-1][:-1]
    inner = np.vstack([[(0.0, -0.01), (ay - t, -0.01)], inner, [(0.0, hc - t)]])
    crown = revolve(_dedupe(outer), sections=40)
    hole = revolve(_dedupe(inner), sections=40)
    sx = np.diag([ax / ay, 1.0, 1.0, 1.0])
    crown.apply_transform(sx)
    hole.apply_transform(sx)
    bl = ay * uniform(rng, 0.5, 0.75)  # brim reach beyond the crown front
    bw = ax * uniform(rng, 0.85, 1.0)
    tb = uniform(rng, 0.0025, 0.004)
    tilt = math.tan(math.radians(uniform(rng, 0.0, 10.0)))
    y_join = -0.3 * ay
    ph = np.linspace(0.0, np.pi, 15)
    ox = bw * np.cos(ph)
    oy = y_join - (ay - 0.3 * ay + bl) * np.sin(ph)
    lift = tilt * np.maximum(-(oy + ay), 0.0)
    bpts = np.vstack([np.column_stack([ox, oy, lift]), np.column_stack([ox, oy, lift + tb])])
    brim = _hull(bpts)
    button = _ellipsoid((0.0, 0.0, hc - 0.3 * btn), (btn, btn, 0.8 * btn))
    cap = _difference([_union([crown, brim, button]), hole])
    finalize(cap)
    _fit_xy(cap, target_w)
    finalize(cap)
    main = _pick(rng, FABRIC)
    col = _fill(cap, main)
    if rng.random() < 0.35:
        col[(cap.vertices[:, 2] < tb + lift.max() + 1e-4) & (cap.vertices[:, 1] < cap.bounds[0, 1] + 0.6 * bl)] = _pick(rng, FABRIC)
    return _paint(cap, col)


# --------------------------------------------------------------------------
# hat
# --------------------------------------------------------------------------


@register_generator("hat")
def generate_hat(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Brimmed hat resting on its brim: hollow crown and a wide brim, one revolved shell.

    The mid-surface runs from the crown top over a rounded shoulder down the
    (tapered) crown wall and out along the brim, which may curl up or droop;
    it is thickened with :func:`shell_profile`, revolved, and made oval.  An
    optional hat band is unioned around the crown base.  Varies: brim width
    share, crown taper and shoulder rounding, brim curl, thickness, oval
    ratio, band presence/height, overall size, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    rt_ = 0.11  # nominal outer radius; _fit_xy rescales
    t = uniform(rng, 0.003, 0.005)
    rc = rt_ * (1.0 - uniform(rng, 0.22, 0.36))
    r_top = rc * uniform(rng, 0.8, 1.0)
    sh = min(r_top, height) * uniform(rng, 0.1, 0.45)  # shoulder rounding
    curl = uniform(rng, -0.35, 0.5) * height * 0.25
    zb = 0.5 * t + max(0.0, -curl)  # brim root mid-surface height
    ht = height - 0.5 * t
    pts = [(0.0, ht), (r_top - sh, ht)]
    a = np.linspace(0.0, 0.5 * np.pi, 6)[1:]
    pts += [(r_top - sh + sh * math.sin(q), ht - sh + sh * math.cos(q)) for q in a]
    f = 0.006
    wall = np.linspace(0.0, 1.0, 6)[1:-1]
    pts += [(r_top + (rc - r_top) * w, ht - sh + (zb + f - (ht - sh)) * w) for w in wall]
    pts += [(rc, zb + f), (rc + 0.4 * f, zb + 0.3 * f)]
    bx = np.linspace(0.0, 1.0, 7)[1:]
    pts += [(rc + f + (rt_ - 0.5 * t - rc - f) * u, zb + curl * u**2) for u in bx]
    mid = np.array(pts)
    prof = shell_profile(mid, t)
    hat_shell = revolve(prof, sections=40)
    parts = [hat_shell]
    band = rng.random() < 0.6
    band_h = uniform(rng, 0.15, 0.3) * (ht - zb)
    if band:
        z0 = zb + f
        rr0 = rc + (r_top - rc) * (band_h / (ht - sh - zb))
        bp = np.array([(0.0, z0), (rc - 0.002, z0), (rc + 0.0025, z0), (rr0 + 0.0025, z0 + band_h), (rr0 - 0.002, z0 + band_h),
                       (0.0, z0 + band_h)])
        ring = revolve(bp, sections=40)
        inner = revolve(np.array([(0.0, z0 - 0.01), (rc - 0.5 * t - 0.0005, z0 - 0.01), (rr0 - 0.5 * t - 0.0005, z0 + band_h + 0.01),
                                  (0.0, z0 + band_h + 0.01)]), sections=40)
        parts = [_difference([_union([hat_shell, ring]), inner])]
    hat = parts[0]
    hat.apply_transform(np.diag([uniform(rng, 0.84, 0.95), 1.0, 1.0, 1.0]))
    finalize(hat)
    _fit_xy(hat, target_w)
    finalize(hat)
    col = _fill(hat, _pick(rng, FABRIC + [(210, 190, 140)]))
    if band:
        v = hat.vertices
        zmin = hat.bounds[0, 2]
        bandz = (v[:, 2] > zb + f - 0.5 * t - 1e-4 + (zmin - 0.0)) & (v[:, 2] < zb + f + band_h + 1e-4)
        col[bandz] = _pick(rng, [(20, 20, 20), (120, 30, 30), (230, 230, 220)])
    return _paint(hat, col)
