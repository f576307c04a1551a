"""Procedural generators: stationery (eraser, notebook, pencil, ruler).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._misc_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._misc_helpers import (
    FABRIC,
    _cyl,
    _dedupe,
    _difference,
    _fill,
    _flip_degenerate,
    _hull,
    _mean_h,
    _paint,
    _pick,
    _rounded_box,
    _rounded_rect_prism,
    _sphere_pts,
    _tube,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import box, clean, factor, finalize, revolve, uniform
from scene_gen.assets.sizing import rectangle_sides_for_mean_width

# --------------------------------------------------------------------------
# eraser
# --------------------------------------------------------------------------


@register_generator("eraser")
def generate_eraser(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A rubber eraser: rounded block, optionally with a paper sleeve or a bevelled end.

    Sub-types: plain rounded block (0.5), block with a slightly larger sleeve
    around its middle (0.3), block with one end bevelled (0.2).  Varies:
    aspect (1.45-1.9), size (yaw-averaged width and height factors), edge
    radius, sleeve length and thickness, bevel depth, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    length, width = rectangle_sides_for_mean_width(target_w, uniform(rng, 1.25, 1.65))
    sleeve_t = uniform(rng, 0.0006, 0.001)
    kind = rng.choice(["plain", "sleeve", "bevel"], p=[0.5, 0.3, 0.2])
    if kind == "sleeve":
        width -= 2 * sleeve_t
        hb = height - 2 * sleeve_t
    else:
        hb = height
    r = min(width, hb) * uniform(rng, 0.08, 0.25)
    lo = np.array((-0.5 * length, -0.5 * width, 0.0))
    hi = np.array((0.5 * length, 0.5 * width, hb))
    if kind == "bevel":
        bev = length * uniform(rng, 0.08, 0.2)
        pts = []
        for x in (lo[0] + r, hi[0] - r):
            for y in (lo[1] + r, hi[1] - r):
                for z in (lo[2] + r, hi[2] - r):
                    xx = x - bev if (x > 0 and z > 0.5 * hb) else x
                    pts.append(_sphere_pts((xx, y, z), (r, r, r)))
        body = _hull(np.vstack(pts))
    else:
        body = _rounded_box(lo, hi, r)
    parts = [body]
    if kind == "sleeve":
        body.apply_translation((0, 0, sleeve_t))
        sl = length * uniform(rng, 0.45, 0.7)
        sx0 = uniform(rng, -0.15, 0.15) * (length - sl)
        parts.append(_rounded_box((sx0 - 0.5 * sl, lo[1] - sleeve_t, 0.0), (sx0 + 0.5 * sl, hi[1] + sleeve_t, height),
                                  min(r + sleeve_t, 0.45 * height)))
    eraser = finalize(_union(parts))
    rubber = _pick(rng, [(245, 245, 240), (240, 150, 170), (120, 160, 220), (250, 240, 200)])
    col = _fill(eraser, rubber)
    if kind == "sleeve":
        v = eraser.vertices
        y_out = np.abs(v[:, 1]) > 0.5 * width + 0.3 * sleeve_t
        z_out = (v[:, 2] < 0.7 * sleeve_t) | (v[:, 2] > height - 0.7 * sleeve_t)
        col[y_out | z_out] = _pick(rng, [(40, 80, 160), (200, 40, 40), (30, 30, 30)])
    return _paint(eraser, col)


# --------------------------------------------------------------------------
# notebook
# --------------------------------------------------------------------------


@register_generator("notebook")
def generate_notebook(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed notebook lying flat: page block with covers, spiral rings or an elastic band.

    Sub-types: spiral-bound (0.5; partial wire rings loop around the -x edge
    through the block), hardcover with an elastic closure band (0.25), plain
    (0.25).  Varies: aspect (1.3-1.45), size (yaw-averaged width factor),
    thickness (height factor), corner radius, ring pitch and wire radius,
    band position, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    height = mean_size[2] * factor(rng)
    length, width = rectangle_sides_for_mean_width(target_w, uniform(rng, 1.3, 1.45))
    kind = rng.choice(["spiral", "band", "plain"], p=[0.5, 0.25, 0.25])
    rc = uniform(rng, 0.001, 0.008)
    parts = []
    if kind == "spiral":
        wire = uniform(rng, 0.0006, 0.001)
        delta = uniform(rng, 0.0015, 0.003)
        t = height - 2 * (delta + wire)
        rho = 0.5 * t + delta
        inset = uniform(rng, 0.004, 0.007)
        # block along y = length, x = width; spiral edge at x = -width/2 (rings outside it)
        bw = width - (rho - inset + wire)
        block = _rounded_rect_prism(bw, length, rc, 0.0, t)
        block.apply_translation((0.5 * (width - bw), 0.0, 0.0))
        x_edge = 0.5 * width - bw
        xc = x_edge + inset - rho  # ring centre: the ring passes through the hole at x_edge + inset
        parts.append(block)
        pitch = uniform(rng, 0.008, 0.012)
        nring = max(int((length - 0.02) / pitch), 3)
        ys = (np.arange(nring) - 0.5 * (nring - 1)) * pitch
        phi = 2.0 * np.pi * np.arange(12) / 12
        for y in ys:
            # closed wire loop; its inner arc runs through the block near the edge
            path = np.column_stack([xc + rho * np.cos(phi), np.full(12, y), 0.5 * t + rho * np.sin(phi)])
            parts.append(_tube(path, wire, nv=5, closed=True))
        z_lo = -(delta + wire)
    else:
        t = height
        block = _rounded_rect_prism(width, length, rc, 0.0, t)
        parts.append(block)
        z_lo = 0.0
        if kind == "band":
            bt = 0.0008
            xb = 0.5 * width - width * uniform(rng, 0.1, 0.2)
            bwid = uniform(rng, 0.004, 0.007)
            t = height - 2 * bt
            block = _rounded_rect_prism(width, length, rc, 0.0, t)
            outer = box((xb - 0.5 * bwid, -0.5 * length - bt, -bt), (xb + 0.5 * bwid, 0.5 * length + bt, t + bt))
            cut = box((xb - bwid, -0.5 * length + 0.0003, 0.0003), (xb + bwid, 0.5 * length - 0.0003, t - 0.0003))
            parts = [block, _difference([outer, cut])]
    nb = finalize(_union(parts))
    cover = _pick(rng, FABRIC)
    col = _fill(nb, cover)
    v = nb.vertices
    if kind == "spiral":
        x_in = v[:, 0] < nb.bounds[0, 0] + (rho + wire - inset) * 1.02
        z_out = (v[:, 2] < -z_lo - 1e-6) | (v[:, 2] > -z_lo + t + 1e-6)
        col[x_in | z_out] = (180, 180, 190)
    elif kind == "band":
        col[(v[:, 2] < bt - 1e-6) | (v[:, 2] > t + bt + 1e-6) | (np.abs(v[:, 1]) > 0.5 * length + 1e-6)] = (20, 20, 20)
    return _paint(nb, col)


# --------------------------------------------------------------------------
# pencil
# --------------------------------------------------------------------------


@register_generator("pencil")
def generate_pencil(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A wooden pencil lying flat along x (a rod, not a holder cup: TO-Scene's widths fit a lying pencil).

    Hexagonal (resting on a flat, sharpened as the intersection of the hex
    prism and a cone, 0.65) or round body; graphite tip; with probability 0.6
    a round metal ferrule and eraser at the back end.  Varies: length (from
    the yaw-averaged width factor), diameter (7-8 mm, jumbo 9.5-11 mm with
    probability 0.2), cone length, lead size, ferrule/eraser lengths, colours.
    Height: a real pencil is 7-11 mm tall; TO-Scene's 19 mm mean is not
    reproduced.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    jumbo = rng.random() < 0.2
    d = uniform(rng, 0.0095, 0.011) if jumbo else uniform(rng, 0.0069, 0.008)
    length = target_w * math.pi / 2.0 - d  # yaw-averaged width of a thin rod of length L: 2 (L + d) / pi
    hexa = rng.random() < 0.65
    R = d / math.cos(math.pi / 6) / 2.0 if hexa else 0.5 * d  # circumradius
    cone = d * uniform(rng, 2.0, 3.0)
    r_lead = uniform(rng, 0.0009, 0.0014) * (1.4 if jumbo else 1.0)
    tip = r_lead * uniform(rng, 0.05, 0.3)
    eraser = rng.random() < 0.6
    fer_l = uniform(rng, 0.008, 0.012) if eraser else 0.0
    er_l = uniform(rng, 0.005, 0.009) if eraser else 0.0
    body_end = length - fer_l - er_l
    # along z: tip at z = 0
    lead_h = cone * r_lead / R
    sharp = revolve(np.array([(0.0, 0.0), (tip, 0.0), (1.15 * R, cone * 1.15 - 0.0), (1.15 * R, body_end), (0.0, body_end)]),
                    sections=24)
    if hexa:
        prism = revolve(np.array([(0.0, 0.0), (R, 0.0), (R, body_end), (0.0, body_end)]), sections=6)
        wood = _flip_degenerate(clean(trimesh.boolean.intersection([sharp, prism], engine="manifold", check_volume=False)))
    else:
        wood = revolve(np.array([(0.0, 0.0), (tip, 0.0), (R, cone), (R, body_end), (0.0, body_end)]), sections=16)
    parts = [wood]
    if eraser:
        rf = 0.5 * d * 0.99
        parts.append(revolve(np.array([(0.0, body_end - 0.001), (rf, body_end - 0.001), (rf, body_end + fer_l),
                                       (0.0, body_end + fer_l)]), sections=16))
        re = rf * 0.93
        a = np.linspace(0.0, 0.5 * np.pi, 4)[1:]
        rnd = re * 0.35
        er = [(0.0, body_end + fer_l - 0.001), (re, body_end + fer_l - 0.001), (re, length - rnd)]
        er += [(re - rnd + rnd * math.cos(q), length - rnd + rnd * math.sin(q)) for q in a]
        er[-1] = (0.0, length)
        er.insert(-1, (re - rnd, length))
        parts.append(revolve(_dedupe(np.array(er)), sections=16))
    pencil = clean(_union(parts))
    # rotate so a hex flat faces down, then lay the axis along +x
    pencil.apply_transform(_rot_z(math.pi / 6 if hexa else 0.0))
    pencil.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, (0, 1, 0)))
    finalize(pencil)
    v = pencil.vertices
    tipd = v[:, 0] - pencil.bounds[0, 0]  # distance from the tip (the tip is at -x)
    xs = pencil.bounds[1, 0] - v[:, 0]  # distance from the back end
    body = _pick(rng, [(240, 200, 40), (200, 40, 40), (40, 90, 160), (30, 30, 30), (60, 140, 60)])
    col = _fill(pencil, body)
    r_axis = np.hypot(v[:, 1], v[:, 2] - 0.5 * pencil.extents[2])
    col[(tipd < cone) & (r_axis < 0.999 * 0.5 * d)] = (225, 190, 140)
    col[tipd < lead_h * 1.05] = (50, 50, 50)
    if eraser:
        col[xs < fer_l + er_l + 1e-6] = (190, 190, 190)
        col[xs < er_l - 1e-6] = (240, 140, 150)
    return _paint(pencil, col)


def _rot_z(a: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(a, (0, 0, 1))


# --------------------------------------------------------------------------
# ruler
# --------------------------------------------------------------------------


@register_generator("ruler")
def generate_ruler(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A ruler lying along x: flat bevelled bar, triangular scale rule, or safety ruler.

    Sub-types: flat ruler (0.3; 2-4 mm with a bevelled reading edge, optional
    hanging hole), triangular architect's scale (0.45; equilateral section
    with truncated edges, 19-25 mm faces) and safety ruler (0.25; thin plate
    with a raised finger-guard ridge).  The mixture's mean height is close to
    TO-Scene's 14 mm.  Varies: sub-type, length (yaw-averaged width factor),
    width, thickness, bevel, ridge size, hole, colours.
    """
    target_w = _mean_h(mean_size) * factor(rng)
    kind = rng.choice(["flat", "triangle", "safety"], p=[0.2, 0.55, 0.25])
    if kind == "flat":
        w = uniform(rng, 0.025, 0.04)
        t = uniform(rng, 0.002, 0.004)
        bev = w * uniform(rng, 0.1, 0.25)
        sec = [(-0.5 * w, 0.0), (0.5 * w, 0.0), (0.5 * w, 0.35 * t), (0.5 * w - bev, t), (-0.5 * w, t)]
    elif kind == "triangle":
        s = uniform(rng, 0.019, 0.025)
        w = s
        h = s * math.sqrt(3) / 2
        c = s * uniform(rng, 0.06, 0.12)  # truncation of each edge
        sec = [(-0.5 * s + c, 0.0), (0.5 * s - c, 0.0), (0.5 * s - 0.5 * c, c * 0.866), (0.5 * c, h - c * 0.866),
               (-0.5 * c, h - c * 0.866), (-0.5 * s + 0.5 * c, c * 0.866)]
    else:
        w = uniform(rng, 0.03, 0.045)
        t = uniform(rng, 0.0015, 0.0025)
        rh = uniform(rng, 0.01, 0.016)
        rwid = w * uniform(rng, 0.25, 0.4)
        sec = None
    length = target_w * math.pi / 2.0 - w
    if sec is not None:
        pts = [(x, y, z) for x in (-0.5 * length, 0.5 * length) for (y, z) in sec]
        ruler = _hull(pts)
        if kind == "flat" and rng.random() < 0.5:
            hr = uniform(rng, 0.002, 0.004)
            xh = 0.5 * length - 0.012
            ruler = _difference([ruler, _cyl((xh, 0.0, -0.01), (xh, 0.0, 0.02), hr, 12)])
    else:
        plate = box((-0.5 * length, -0.5 * w, 0.0), (0.5 * length, 0.5 * w, t))
        ry = uniform(rng, -0.1, 0.1) * w
        rl = length * uniform(rng, 0.96, 1.0)
        rp = [(x, ry + sy * 0.5 * rwid * (1.0 if z < 0.1 * rh else 0.45), z)
              for x in (-0.5 * rl, 0.5 * rl) for sy in (-1, 1) for z in (t - 0.0005, rh)]
        ruler = _union([plate, _hull(rp)])
    ruler = finalize(ruler)
    return _paint(ruler, _fill(ruler, _pick(rng, [(230, 230, 235), (200, 170, 110), (180, 180, 190), (240, 220, 60)])))
