"""Procedural generators: lamps and clocks (lamp, clock, alarm).

Sizing and colour conventions: see :mod:`scene_gen.assets.generators._device_helpers`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from scene_gen.assets.generators._device_helpers import (
    BLACK,
    DARK,
    GREY,
    SILVER,
    WHITE,
    _ball,
    _box,
    _cut,
    _cyl,
    _fit,
    _paint,
    _pick,
    _place,
    _rbox,
    _rod,
    _sweep,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import bezier, revolve, shell_profile, uniform

# --------------------------------------------------------------------------
# lamp
# --------------------------------------------------------------------------


def _shade(rng, r_rim, depth, thick, closed_top_r=0.0):
    """Open-bottom lamp shade (revolved shell), apex/top at z = 0, opening downward."""
    r0 = max(closed_top_r, 0.15 * r_rim)
    a1 = uniform(rng, 0.2, 0.6)
    a2 = uniform(rng, 0.2, 0.7)
    ctrl = np.array([(r0, 0.0), (r0 + a1 * (r_rim - r0), 0.0), (r_rim - a2 * 0.3 * (r_rim - r0), a2 * depth),
                     (r_rim, depth)])
    mid = np.vstack([[(0.0, 0.0)], bezier(ctrl, 10, include_start=True)])
    prof = shell_profile(mid, thick, cap_points=4)
    m = revolve(prof, 28)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi, (1, 0, 0)))  # open side down
    return m


@register_generator("lamp")
def generate_lamp(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A desk lamp: weighted base, arm segments with joints, and a shade opening downwards.

    Sub-types: articulated (p = 0.7; lower arm from the back of the base, elbow ball, upper arm
    reaching forward, head joint and a shade tilted 0-45 deg towards the front) or a straight
    stem (p = 0.3; shade on top, pointing down).  The base is a disc or a rounded square.
    Varies: base size/thickness/shape, arm lengths and angles, arm radius, shade rim radius,
    depth, curvature and tilt, colours.
    """
    rb = uniform(rng, 0.06, 0.085)
    tb = uniform(rng, 0.015, 0.03)
    ra = uniform(rng, 0.004, 0.007)
    if rng.random() < 0.65:
        base = revolve(np.array([(0.0, 0.0), (rb, 0.0), (rb, 0.6 * tb), (rb * 0.85, tb), (0.0, tb)]), 32)
    else:
        base = _rbox(2 * rb * 0.9, 2 * rb * 0.9, tb, r=0.3 * rb, bevel=0.3 * tb)
    r_rim = uniform(rng, 0.045, 0.08)
    sdep = r_rim * uniform(rng, 0.7, 1.3)
    sth = uniform(rng, 0.0015, 0.003)
    shade = _shade(rng, r_rim, sdep, sth)
    parts = [base]
    if rng.random() < 0.7:
        root = np.array([0.0, rb * uniform(rng, 0.2, 0.5), tb - 0.003])
        a1 = math.radians(uniform(rng, -25.0, 10.0))  # lower arm lean (negative: towards +y, back)
        l1 = uniform(rng, 0.18, 0.26)
        elbow = root + l1 * np.array([0.0, -math.sin(a1), math.cos(a1)])
        b2 = math.radians(uniform(rng, -25.0, 20.0))  # upper arm elevation towards the front
        l2 = uniform(rng, 0.14, 0.22)
        c = math.radians(uniform(rng, 0.0, 45.0))
        z_need = tb + 0.08 + sdep * math.cos(c) + r_rim * math.sin(c)  # shade rim clear of the base
        b2 = max(b2, math.asin(float(np.clip((z_need - elbow[2]) / l2, -1.0, 1.0))))
        tip = elbow + l2 * np.array([0.0, -math.cos(b2), math.sin(b2)])
        parts += [_cyl(2.0 * ra, 0.0, 0.004, 12), _rod(root, elbow, ra), _ball(elbow, 1.7 * ra),
                  _rod(elbow, tip, ra), _ball(tip, 1.7 * ra)]
        parts[1].apply_translation(root)
        shade.apply_transform(trimesh.transformations.rotation_matrix(-c, (1, 0, 0)))
        shade.apply_translation(tip + np.array([0.0, 0.0, -1.2 * ra]))
    else:
        hs = uniform(rng, 0.22, 0.32)
        parts += [_cyl(ra * 1.4, tb - 0.003, hs + 0.004, 12), _cyl(2.2 * ra, tb - 0.002, tb + 0.01, 16)]
        shade.apply_translation((0.0, 0.0, hs))
    parts.append(shade)
    lamp = _union(parts)
    body, sh = _pick(rng, ((BLACK, BLACK), (WHITE, WHITE), (SILVER, (200, 40, 40)), (DARK, (40, 90, 60)),
                           (GREY, (230, 200, 120)), (WHITE, (40, 60, 140))))
    z_shade = float(shade.bounds[0, 2])
    shade_lo, shade_hi = shade.bounds

    def paint(v):
        inside = np.all((v >= shade_lo - 1e-4) & (v <= shade_hi + 1e-4), axis=1) & (v[:, 2] > z_shade - 1e-4)
        return _paint(v, body, [(inside, sh)])

    return _fit(lamp, rng, mean_size, paint)


# --------------------------------------------------------------------------
# clock
# --------------------------------------------------------------------------


@register_generator("clock")
def generate_clock(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A standing desk clock facing -y, with a recessed dial and raised hands.

    Sub-types: round face on a pedestal base (p = 0.5; revolved bezel/dial disc, short neck, rounded
    plinth), round face on two feet (p = 0.2), or an upright rectangular case with a round dial
    (p = 0.3).  Hour and minute hands (thin boxes at sampled angles) stand on the dial.  Varies:
    face diameter, case depth, bezel width, dial recess, neck height, base/feet size, hand angles,
    colours.
    """
    df = uniform(rng, 0.1, 0.13)
    rf = 0.5 * df
    depth = df * uniform(rng, 0.2, 0.4)
    kind = int(rng.choice(3, p=[0.5, 0.2, 0.3]))
    rec = uniform(rng, 0.002, 0.005)
    rdial = rf * uniform(rng, 0.78, 0.9)
    parts = []
    if kind < 2:
        neck_h = df * uniform(rng, 0.08, 0.35) if kind == 0 else df * uniform(rng, 0.03, 0.08)
        base_h = df * uniform(rng, 0.06, 0.12)
        zc = base_h + neck_h + rf
        face = revolve(np.array([(0.0, 0.0), (rf * 0.97, 0.0), (rf, 0.1 * depth), (rf, depth), (rdial, depth),
                                 (rdial, depth - rec), (0.0, depth - rec)]), 40)
        parts.append(_place(face, "-y", (0.0, 0.5 * depth, zc)))
        if kind == 0:
            bw = df * uniform(rng, 0.7, 1.0)
            bd = max(depth * uniform(rng, 1.5, 2.4), df * 0.5)
            parts.append(_rbox(bw, bd, base_h, r=0.2 * bd, bevel=0.3 * base_h))
            nw = df * uniform(rng, 0.15, 0.4)
            parts.append(_rbox(nw, depth * 0.8, neck_h + 0.2 * rf, r=0.2 * nw, z0=base_h - 0.002))
        else:
            fd = max(depth * uniform(rng, 1.5, 2.5), df * 0.5)
            for sx in (-1.0, 1.0):
                fx = sx * rf * uniform(rng, 0.45, 0.6)
                parts.append(_rbox(df * 0.12, fd, base_h + neck_h + 0.3 * rf, r=0.01, bevel=0.002,
                                   center=(fx, 0.0)))
    else:
        cw = df * uniform(rng, 1.0, 1.15)
        ch = cw * uniform(rng, 1.1, 1.45)
        cd = max(depth * uniform(rng, 1.2, 2.0), 0.4 * cw)
        parts.append(_rbox(cw, cd, ch, r=cw * uniform(rng, 0.03, 0.15), bevel=0.004, steps=1))
        zc = ch - 0.5 * cw
        depth = cd
        rdial = min(rdial, 0.5 * cw - 0.004)
        hole = _place(_cyl(rdial, 0.0, rec + 0.01, 40), "-y", (0.0, -0.5 * cd + rec, zc))
        parts[0] = _cut(parts[0], [hole])
    y_dial = -0.5 * depth + rec
    hands = []
    for length, width, ang in ((0.55, 0.06, uniform(rng, 0, 2 * np.pi)), (0.8, 0.04, uniform(rng, 0, 2 * np.pi))):
        hl, hw = length * rdial, width * rdial
        hand = _box((-0.5 * hw, -0.0015, -0.1 * hl), (0.5 * hw, 0.0005, hl))
        hand.apply_transform(trimesh.transformations.rotation_matrix(ang, (0, 1, 0)))
        hand.apply_translation((0.0, y_dial, zc))
        hands.append(hand)
    hands.append(_place(_cyl(0.06 * rdial, -0.0005, 0.0022, 12), "-y", (0.0, y_dial, zc)))
    clock = _union(parts + [_union(hands)])
    case, dial = _pick(rng, ((DARK, WHITE), (SILVER, WHITE), ((120, 80, 50), (235, 225, 200)), (WHITE, WHITE),
                             (BLACK, (240, 240, 240))))

    def paint(v):
        on_face = (v[:, 1] > y_dial - 2e-4) & (np.hypot(v[:, 0], v[:, 2] - zc) < rdial + 1e-4)
        on_face &= v[:, 1] < -0.5 * depth + rec + 2e-4
        hand_pts = v[:, 1] < y_dial - 5e-4
        hand_pts &= np.hypot(v[:, 0], v[:, 2] - zc) < rdial
        return _paint(v, case, [(on_face, dial), (hand_pts, BLACK)])

    return _fit(clock, rng, mean_size, paint)


# --------------------------------------------------------------------------
# alarm
# --------------------------------------------------------------------------


@register_generator("alarm")
def generate_alarm(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A twin-bell alarm clock: round body facing -y, two bells, hammer, two feet, dial and hands.

    Parts: revolved body (drum with front bezel and recessed dial, slightly domed back), two
    revolved bells tilted outwards at +-(30-48) deg from the top on short posts, a hammer post
    between them (lower than the bells), optional carry handle arc, two ball-ended legs at
    +-(30-45) deg from the bottom, and two hands.  Varies: body radius and depth, bell size and
    angle, leg angle and length, handle, hand angles, colours.
    """
    r = 0.05
    depth = r * uniform(rng, 0.85, 1.25)
    rec = uniform(rng, 0.002, 0.004)
    rdial = r * uniform(rng, 0.78, 0.88)
    drum = revolve(np.array([(0.0, 0.0), (0.9 * r, 0.0), (r, 0.12 * depth), (r, depth), (rdial, depth),
                             (rdial, depth - rec), (0.0, depth - rec)]), 40)
    leg_a = math.radians(uniform(rng, 30.0, 45.0))
    leg_l = r * uniform(rng, 0.2, 0.45)
    zc = r * math.cos(leg_a) + leg_l + 0.3 * r
    parts = [_place(drum, "-y", (0.0, 0.5 * depth, zc))]
    rbell = r * uniform(rng, 0.34, 0.46)
    hbell = rbell * uniform(rng, 0.6, 0.9)
    bell_a = math.radians(uniform(rng, 30.0, 48.0))
    bell_prof = np.vstack([[(0.0, 0.0), (rbell, 0.0)],
                           np.column_stack([rbell * np.cos(np.linspace(0.15, 1.3, 6)),
                                            hbell * np.sin(np.linspace(0.15, 1.3, 6))]),
                           [(0.0, hbell)]])
    for sx in (-1.0, 1.0):
        a = sx * bell_a
        d = np.array([math.sin(a), 0.0, math.cos(a)])
        p_body = np.array([0.0, 0.0, zc]) + (r - 0.004) * d
        p_bell = np.array([0.0, 0.0, zc]) + (r + 0.2 * r) * d
        parts.append(_rod(p_body, p_bell + 0.003 * d, 0.12 * rbell, 10))
        bell = revolve(bell_prof, 24)
        bell.apply_transform(trimesh.transformations.rotation_matrix(a, (0, 1, 0)))
        bell.apply_translation(p_bell)
        parts.append(bell)
        la = sx * leg_a
        dl = np.array([math.sin(la), 0.0, -math.cos(la)])
        p0 = np.array([0.0, 0.0, zc]) + (r - 0.004) * dl
        foot = np.array([p0[0] + sx * 0.2 * leg_l, 0.0, 0.0045])
        parts.append(_rod(p0, foot, 0.004, 10))
        parts.append(_ball(foot, 0.0045))
    # hammer: post above the top, lower than the bell tops
    top = zc + r
    parts.append(_rod((0.0, 0.0, top - 0.004), (0.0, 0.0, top + 0.35 * rbell), 0.003, 8))
    parts.append(_ball((0.0, 0.0, top + 0.35 * rbell), 0.005))
    if rng.random() < 0.4:
        hr = r * uniform(rng, 0.45, 0.65)
        t = np.linspace(0.0, np.pi, 20)
        z_end = zc + math.sqrt(r * r - hr * hr) - 0.004
        path = np.column_stack([hr * np.cos(t), np.full_like(t, 0.25 * depth), z_end + (top - z_end + 0.5 * hr) * np.sin(t)])
        sec = 0.0025 * np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 8, endpoint=False)),
                                        np.sin(np.linspace(0, 2 * np.pi, 8, endpoint=False))])
        parts.append(_sweep(path, sec, (0.0, 1.0, 0.0)))
    y_dial = -0.5 * depth + rec
    for length, ang in ((0.55, uniform(rng, 0, 2 * np.pi)), (0.8, uniform(rng, 0, 2 * np.pi))):
        hand = _box((-0.03 * rdial, -0.0015, -0.1 * length * rdial), (0.03 * rdial, 0.0005, length * rdial))
        hand.apply_transform(trimesh.transformations.rotation_matrix(ang, (0, 1, 0)))
        hand.apply_translation((0.0, y_dial, zc))
        parts.append(hand)
    alarm = _union(parts)
    case = _pick(rng, ((200, 40, 40), SILVER, BLACK, (40, 90, 160), (240, 200, 60), WHITE))

    def paint(v):
        rr = np.hypot(v[:, 0], v[:, 2] - zc)
        dial = (rr < rdial + 1e-4) & (v[:, 1] > y_dial - 2e-4) & (v[:, 1] < y_dial + 2e-4)
        hands = (rr < rdial) & (v[:, 1] < y_dial - 5e-4) & (v[:, 1] > -0.5 * depth - 0.003)
        return _paint(v, case, [(dial, WHITE), (hands, BLACK)])

    return _fit(alarm, rng, mean_size, paint)
