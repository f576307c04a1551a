"""Generators of the first six classes: book, can, bowl, plate, mug, file_box."""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import (
    bezier,
    box,
    clean,
    factor,
    finalize,
    revolve,
    shell_profile,
    stadium_tube,
    uniform,
)
from scene_gen.assets.sizing import rectangle_sides_for_mean_width


@register_generator("book")
def generate_book(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed book lying flat: two cover boards, a spine and a page block.

    Built as the outer block minus a C-shaped slot so that the page block is
    recessed behind the covers on the head, tail and fore-edge (spine along
    -x side, long side along y).  Varies: the two horizontal sides (a long and
    a short side with aspect ratio ~N(1.38, 0.05) whose yaw-averaged AABB
    width matches the dataset's mean horizontal size), thickness (each side scaled by the clipped size factor,
    thickness clipped to 15-70 mm), cover board thickness and page recess.
    """
    mean_h = 0.5 * (mean_size[0] + mean_size[1])
    aspect = float(np.clip(rng.normal(1.38, 0.05), 1.28, 1.5))
    # sides whose yaw-averaged AABB width (2 (l + w) / pi) is the dataset mean
    long0, short0 = rectangle_sides_for_mean_width(mean_h, aspect)
    length = long0 * factor(rng)  # along y (spine length)
    width = short0 * factor(rng)  # along x
    if width > length:
        width, length = length, width
    thick = float(np.clip(mean_size[2] * factor(rng, 0.2), 0.015, 0.07))
    cover = uniform(rng, 0.0012, 0.003)
    recess = uniform(rng, 0.0015, 0.004)
    spine = cover * uniform(rng, 1.0, 1.6)
    d = 0.01  # overshoot of the cutters beyond the outer block

    outer = box((0.0, 0.0, 0.0), (width, length, thick))
    slot = box((spine, -d, cover), (width + d, length + d, thick - cover))
    pages = box((spine - d, recess, cover - d), (width - recess, length - recess, thick - cover + d))
    cutter = trimesh.boolean.difference([slot, pages], engine="manifold")
    book = trimesh.boolean.difference([outer, cutter], engine="manifold")
    return finalize(clean(book))


@register_generator("can")
def generate_can(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A closed cylindrical can (revolved profile).

    With probability 0.75 a beverage/food-can profile: domed bottom standing on
    a narrower foot ring, bottom and top necks, a slightly narrower top rim
    bead and a recessed lid; otherwise a plain cylinder with small chamfers.
    Varies: diameter and height (clipped size factors), rim radius, neck
    heights, lid recess depth, dome depth and chamfer size.
    """
    diameter = max(mean_size[0], mean_size[1]) * factor(rng)
    height = mean_size[2] * factor(rng)
    r = 0.5 * diameter
    if rng.random() < 0.75:
        rb_out = r * uniform(rng, 0.84, 0.92)
        rb_in = rb_out - r * uniform(rng, 0.03, 0.06)
        dome = height * uniform(rng, 0.02, 0.05)
        neck_b = height * uniform(rng, 0.03, 0.07)
        neck_t = height * uniform(rng, 0.04, 0.09)
        rim_r = r * uniform(rng, 0.90, 0.96)
        rim_w = r * uniform(rng, 0.04, 0.07)
        rim_h = height * uniform(rng, 0.01, 0.02)
        lid = height * uniform(rng, 0.015, 0.035)
        prof = [
            (0.0, dome),
            (rb_in, 0.0),
            (rb_out, 0.0),
            (r, neck_b),
            (r, height - neck_t),
            (rim_r, height - rim_h),
            (rim_r, height),
            (rim_r - rim_w, height),
            (rim_r - rim_w, height - lid),
            (0.0, height - lid),
        ]
    else:
        ch = min(r, height) * uniform(rng, 0.03, 0.08)
        prof = [
            (0.0, 0.0),
            (r - ch, 0.0),
            (r, ch),
            (r, height - ch),
            (r - ch, height),
            (0.0, height),
        ]
    return finalize(revolve(np.asarray(prof), sections=48))


@register_generator("bowl")
def generate_bowl(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open-top bowl with wall thickness (one revolved closed profile).

    The mid-surface is a flat base disc followed by a cubic-Bezier curved wall
    up to the rim; it is offset to an outer wall and an inner wall joined by a
    rounded rim, so the revolved solid is watertight.  Varies: diameter and
    height (clipped size factors), base radius fraction, wall curvature
    (Bezier handle lengths), rim flare and wall thickness (2.5-6 mm).
    """
    diameter = max(mean_size[0], mean_size[1]) * factor(rng)
    height = mean_size[2] * factor(rng)
    t = uniform(rng, 0.0025, 0.006)
    R = 0.5 * diameter - 0.5 * t
    H = height - 0.5 * t
    z0 = 0.5 * t
    rb = R * uniform(rng, 0.25, 0.5)
    a1 = uniform(rng, 0.25, 0.7)
    a2 = uniform(rng, 0.3, 0.75)
    flare = uniform(rng, 0.0, 0.3)
    ctrl = np.array(
        [
            (rb, z0),
            (rb + a1 * (R - rb), z0),
            (R - flare * (R - rb) * 0.5, z0 + a2 * (H - z0)),
            (R, H),
        ]
    )
    mid = np.vstack([[(0.0, z0)], bezier(ctrl, 16, include_start=True)])
    prof = shell_profile(mid, t)
    return finalize(revolve(prof, sections=48))


@register_generator("plate")
def generate_plate(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A shallow plate with a flat well and a raised rim, with wall thickness.

    Mid-surface: flat well disc, cubic-Bezier rise to the rim (ending nearly
    horizontal like a plate's marly), offset to both sides and closed by a
    rounded edge, then revolved.  Varies: diameter and height (clipped size
    factors), well radius fraction, rim curve shape and thickness (3-6 mm).
    """
    diameter = max(mean_size[0], mean_size[1]) * factor(rng)
    height = mean_size[2] * factor(rng)
    t = min(uniform(rng, 0.003, 0.006), 0.4 * height)
    R = 0.5 * diameter - 0.5 * t
    H = height - t
    z0 = 0.5 * t
    rw = R * uniform(rng, 0.45, 0.7)
    a1 = uniform(rng, 0.2, 0.5)
    a2 = uniform(rng, 0.1, 0.45)
    ctrl = np.array(
        [
            (rw, z0),
            (rw + a1 * (R - rw), z0),
            (R - a2 * (R - rw), H + 0.5 * t),
            (R, H + 0.5 * t),
        ]
    )
    mid = np.vstack([[(0.0, z0)], bezier(ctrl, 14, include_start=True)])
    prof = shell_profile(mid, t)
    return finalize(revolve(prof, sections=56))


@register_generator("mug")
def generate_mug(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A mug: revolved cup with wall thickness and a base, plus a handle.

    The cup is a revolved outer solid (slight taper, rounded bottom edge)
    unioned with a stadium-shaped (D-loop) handle tube of circular section on
    the +x side, then minus a revolved cavity, leaving a flat rim, a wall and
    a thick base; the result is one watertight genus-1 solid (manifold
    booleans).  Varies:
    cup diameter (the horizontal mean is split so that the bbox with handle
    is ~1.21x the diameter), height, taper, wall and base thickness, handle
    protrusion, height, vertical position and tube radius.
    """
    mean_h = 0.5 * (mean_size[0] + mean_size[1])
    ratio = float(np.clip(rng.normal(1.21, 0.03), 1.16, 1.3))  # bbox dx / cup diameter
    # 1.03: the handle-less sides of the yaw-randomised box come out small otherwise
    diameter = 1.03 * 2.0 * mean_h / (1.0 + ratio) * factor(rng)
    height = mean_size[2] * factor(rng)
    r_top = 0.5 * diameter
    r_bot = r_top * uniform(rng, 0.85, 1.0)
    wall = uniform(rng, 0.0025, 0.005)
    base = uniform(rng, 0.004, 0.009)
    fil = min(r_bot, height) * uniform(rng, 0.05, 0.12)

    def radius(z: float) -> float:
        return r_bot + (r_top - r_bot) * z / height

    arc = np.linspace(0.0, 0.5 * np.pi, 5)[1:-1]
    outer = np.vstack(
        [
            [(0.0, 0.0), (r_bot - fil, 0.0)],
            np.column_stack([r_bot - fil + fil * np.sin(arc), fil - fil * np.cos(arc)]),
            [(radius(fil), fil), (r_top, height), (0.0, height)],
        ]
    )
    ri_b = r_bot - wall
    ri_t = r_top - wall
    margin = 0.01
    fil_i = max(fil - wall, 0.002)
    ri_m = ri_t + (ri_t - ri_b) * margin / (height - base)
    cavity = np.vstack(
        [
            [(0.0, base), (ri_b - fil_i, base)],
            np.column_stack([ri_b - fil_i + fil_i * np.sin(arc), base + fil_i - fil_i * np.cos(arc)]),
            [(ri_b + (ri_t - ri_b) * fil_i / (height - base), base + fil_i), (ri_m, height + margin), (0.0, height + margin)],
        ]
    )
    body = revolve(outer, sections=40)
    hole = revolve(cavity, sections=40)

    # handle: stadium loop in the xz plane centred on the outer wall surface;
    # its inner half lies in the wall/cavity and is absorbed/removed below
    zc = height * uniform(rng, 0.5, 0.58)
    rw = radius(zc)
    protrude = ratio * diameter - r_top - rw  # handle's outermost x beyond the wall
    tube = min(uniform(rng, 0.0042, 0.0065), 0.3 * protrude)
    loop_r = protrude - tube
    span = height * uniform(rng, 0.5, 0.7)  # outer vertical extent of the handle
    hs = max(0.5 * span - loop_r - tube, 0.0)
    top_clear = height - 0.004 - (hs + loop_r + tube)
    bottom_clear = base + 0.002 + hs + loop_r + tube
    zc = float(np.clip(zc, bottom_clear, max(bottom_clear, top_clear)))
    rw = radius(zc)
    handle = stadium_tube((rw, 0.0, zc), loop_r, hs, tube, n_arc=12, nv=10)

    solid = trimesh.boolean.union([body, handle], engine="manifold")
    mug = trimesh.boolean.difference([solid, hole], engine="manifold")
    return finalize(clean(mug))


@register_generator("file_box")
def generate_file_box(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """An open-top magazine-file / storage box with a base.

    Outer box minus an inner box (walls 4-6 mm, base 4-8 mm, open top); with
    probability 0.5 also minus a slanted half-space so that the front (-x)
    wall is lower and the side walls are cut diagonally.  Varies: the three
    outer dimensions (footprint aspect ~N(1.2, 0.1) in [1, 1.5], sides chosen
    so the yaw-averaged AABB width matches the dataset mean, then clipped
    size factors), wall and base thickness and the
    slant (front height fraction 0.35-0.65, start of full height 0.3-0.7).
    """
    mean_h = 0.5 * (mean_size[0] + mean_size[1])
    aspect = float(np.clip(rng.normal(1.2, 0.1), 1.0, 1.5))
    # sides whose yaw-averaged AABB width (2 (l + w) / pi) is the dataset mean
    long0, short0 = rectangle_sides_for_mean_width(mean_h, aspect)
    dx = long0 * factor(rng)
    dy = short0 * factor(rng)
    dz = mean_size[2] * factor(rng)
    wall = uniform(rng, 0.004, 0.006)
    base = uniform(rng, 0.004, 0.008)
    d = 0.02
    outer = box((-0.5 * dx, -0.5 * dy, 0.0), (0.5 * dx, 0.5 * dy, dz))
    inner = box((-0.5 * dx + wall, -0.5 * dy + wall, base), (0.5 * dx - wall, 0.5 * dy - wall, dz + d))
    parts = [outer, inner]
    if rng.random() < 0.5:
        z_front = dz * uniform(rng, 0.35, 0.65)
        x_full = -0.5 * dx + dx * uniform(rng, 0.3, 0.7)
        angle = math.atan2(dz - z_front, x_full + 0.5 * dx)
        big = 4.0 * max(dx, dy, dz)
        cut = trimesh.creation.box(extents=(big, big, big))
        # bottom face of the cutter on the plane through (-dx/2, z_front) and (x_full, dz)
        cut.apply_translation((0.0, 0.0, 0.5 * big))
        rot = trimesh.transformations.rotation_matrix(-angle, (0.0, 1.0, 0.0))
        cut.apply_transform(rot)
        cut.apply_translation((-0.5 * dx, 0.0, z_front))
        parts.append(cut)
    solid = trimesh.boolean.difference(parts, engine="manifold")
    return finalize(clean(solid))
