"""Procedural generators: food (cake, fruit, vegetables).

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
    _sweep,
    _targets,
    _union,
)
from scene_gen.assets.registry import register_generator
from scene_gen.assets.shapes import uniform


def _drop_voids(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Fill enclosed voids (inward-facing shells) that a union of many blobs may leave."""
    if mesh.body_count == 1:
        return mesh
    shells = mesh.split(only_watertight=False)
    keep = [m for m in shells if m.volume > 0]
    return trimesh.util.concatenate(keep) if len(keep) > 1 else keep[0]


@register_generator("cake")
def generate_cake(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A round cake: 1-3 stacked tiers, optionally on a cake board, with optional decorations.

    Parts: cake board (p = 0.5), tiers (rounded top edge; each upper tier 0.55-0.75 of the
    radius below), a ring of cream dollops on the top edge (p = 0.5), a cut-out slice wedge
    (p = 0.3).  Varies: radius, height, tier count and heights, board overhang, number of
    dollops, slice angle; sponge/frosting colours.
    """
    W, H = _targets(rng, mean_size)
    R = 0.5 * W
    n_tiers = int(rng.choice([1, 2, 3], p=[0.55, 0.33, 0.12]))
    board = rng.random() < 0.5
    tb = uniform(rng, 0.008, 0.016) if board else 0.0
    r0 = R * uniform(rng, 0.8, 0.92) if board else R
    shares = rng.uniform(0.8, 1.2, n_tiers) * (0.8 ** np.arange(n_tiers))
    heights = (H - tb) * shares / shares.sum()
    prof = [(0.0, 0.0)]
    if board:
        prof += [(R, 0.0), (R, tb)]
    z = tb
    r = r0
    tops = []
    for i, h in enumerate(heights):
        fil = min(0.15 * h, 0.1 * r)
        prof += [(r, z + (0.0 if not (board or i > 0) else 0.0))] if (board or i > 0) else [(r, 0.0)]
        prof += [(r, z + h - fil), (r - 0.3 * fil, z + h - 0.3 * fil), (r - fil, z + h)]
        tops.append((r, z + h))
        z += h
        if i + 1 < n_tiers:
            r *= uniform(rng, 0.55, 0.75)
            prof += [(r, z)]
    prof += [(0.0, z)]
    # drop consecutive duplicates
    pr = [prof[0]]
    for p in prof[1:]:
        if abs(p[0] - pr[-1][0]) > 1e-9 or abs(p[1] - pr[-1][1]) > 1e-9:
            pr.append(p)
    parts = [_revolve(pr, 48)]
    rt, zt = tops[-1]
    wedge = rng.random() < 0.3
    a0 = uniform(rng, 0.0, 2 * np.pi)
    span = uniform(rng, 0.5, 1.0)
    if rng.random() < 0.5:
        nd = int(rng.integers(8, 16))
        rd = min(uniform(rng, 0.05, 0.09) * rt, 0.5 * heights[-1])
        for j in range(nd):
            ang = (
                a0 + span + 0.2 + (2 * np.pi - span - 0.4) * j / max(nd - 1, 1)
                if wedge
                else a0 + 2 * np.pi * j / nd
            )
            s = trimesh.creation.icosphere(subdivisions=1, radius=rd)
            s.apply_translation((0.8 * rt * math.cos(ang), 0.8 * rt * math.sin(ang), zt + 0.2 * rd))
            parts.append(s)
    mesh = _drop_voids(_union(parts)) if len(parts) > 1 else parts[0]
    if wedge:
        L = 2 * R
        pts = np.array(
            [
                (0.0, 0.0),
                (L * math.cos(a0), L * math.sin(a0)),
                (L * math.cos(a0 + span), L * math.sin(a0 + span)),
            ]
        )
        cut = trimesh.Trimesh(
            vertices=np.vstack(
                [
                    np.column_stack([pts, np.full(3, tb + 0.002 if board else -0.01)]),
                    np.column_stack([pts, np.full(3, H + 0.05)]),
                ]
            ),
            faces=[[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]],
            process=False,
        )
        if cut.volume < 0:
            cut.invert()
        cut.apply_translation(
            (-0.02 * R * math.cos(a0 + 0.5 * span), -0.02 * R * math.sin(a0 + 0.5 * span), 0.0)
        )
        mesh = _diff([mesh, cut])
    v = mesh.vertices
    sponge = _jitter(rng, [(225, 190, 140), (110, 60, 40), (240, 220, 190)][int(rng.integers(3))])
    frost = _jitter(
        rng, [(250, 245, 240), (245, 180, 200), (90, 50, 30), (250, 230, 160)][int(rng.integers(4))]
    )
    cols = np.tile(frost, (len(v), 1))
    if board:
        cols[v[:, 2] < tb + 1e-6] = _rgba(225, 225, 230)
    if wedge:
        cols[
            (v[:, 2] > tb + 1e-6) & (np.linalg.norm(v[:, :2], axis=1) < 0.97 * rt) & (v[:, 2] < zt - 0.02 * H)
        ] = sponge
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


# --------------------------------------------------------------------------
# produce
# --------------------------------------------------------------------------


def _round_fruit_profile(R, Hh, d_bot, d_top, widen, n=22):
    """(r, z) profile of an apple/orange-like body: axis dimples at bottom and top."""
    phi = np.linspace(0.0, np.pi, n + 1)
    r = R * np.sin(phi) * (1.0 - widen * np.cos(phi))
    z = -Hh * np.cos(phi)
    w = 0.35
    z = z + d_bot * np.exp(-((phi / w) ** 2)) - d_top * np.exp(-(((np.pi - phi) / w) ** 2))
    r[0] = r[-1] = 0.0
    return np.column_stack([r, z])


def _stem_top(prof: np.ndarray, rs: float, sl: float, lean: float = 0.0) -> np.ndarray:
    """Replace a profile's top axis point by a short stem of radius ``rs`` and length ``sl``."""
    z_top = prof[-1, 1]
    body = prof[:-1]
    keep = body[:, 0] > 1.6 * rs
    keep[0] = True
    body = body[keep]
    return np.vstack(
        [body, [(rs * 1.3, z_top), (rs, z_top + 0.6 * sl), (rs * 0.8, z_top + sl), (0.0, z_top + sl)]]
    )


# natural (yaw-averaged width, height) of the fruit kinds, m, and their probabilities
_FRUIT = {
    "apple": (0.085, 0.08, 0.32),
    "orange": (0.085, 0.08, 0.28),
    "pear": (0.075, 0.11, 0.25),
    "banana": (0.14, 0.04, 0.15),
}


@register_generator("fruit")
def generate_fruit(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """One piece of fruit: apple, orange, pear or banana.

    Apple: revolved profile with top/bottom dimples, wider shoulders, 5 soft lobes and a
    stem.  Orange: oblate sphere with a navel and tiny calyx, slight irregularity.  Pear:
    Bezier bulb-neck profile with a stem, slight lean-free asymmetry by modulation.  Banana:
    tapered, rounded-pentagonal tube swept along a curved arc lying on its side, with a
    stalk.  Sizes of each kind keep their natural ratios; the class mean matches the prior.
    Varies: kind, size, squatness, lobes, dimple depths, stem, banana curvature; colours.
    """
    kinds = list(_FRUIT)
    probs = np.array([_FRUIT[k][2] for k in kinds])
    wm = float(np.dot(probs, [_FRUIT[k][0] for k in kinds]))
    hm = float(np.dot(probs, [_FRUIT[k][1] for k in kinds]))
    kind = kinds[int(rng.choice(len(kinds), p=probs))]
    nw, nh, _ = _FRUIT[kind]
    W, H = _targets(rng, mean_size, nw / wm, nh / hm)
    R = 0.5 * W
    if kind in ("apple", "orange"):
        if kind == "apple":
            prof = _round_fruit_profile(
                R,
                0.5 * H,
                0.08 * H * uniform(rng, 0.5, 1.5),
                0.12 * H * uniform(rng, 0.5, 1.5),
                uniform(rng, 0.05, 0.15),
            )
            prof = _stem_top(prof, 0.035 * R, 0.25 * H * uniform(rng, 0.6, 1.2))
            lobes = uniform(rng, 0.01, 0.04)
            ph = uniform(rng, 0, 2 * np.pi)
            mod = lambda th, z: 1.0 + lobes * np.cos(5 * th + ph) * np.clip(0.5 - z / H, 0, 1)  # noqa: E731
            base = [(200, 30, 30), (120, 190, 60), (230, 200, 60), (170, 40, 40)][int(rng.integers(4))]
        else:
            prof = _round_fruit_profile(R, 0.5 * H, 0.02 * H, 0.03 * H, 0.0)
            prof = _stem_top(prof, 0.04 * R, 0.02 * H)
            amps = rng.normal(0, 0.012, 3)
            phs = rng.uniform(0, 2 * np.pi, 3)

            def mod(th, z, amps=amps, phs=phs):
                return (
                    1.0
                    + amps[0] * np.cos(2 * th + phs[0])
                    + amps[1] * np.cos(3 * th + phs[1])
                    + amps[2] * np.cos(z / H * 6 + phs[2])
                )

            base = (240, 140, 20) if rng.random() < 0.8 else (230, 220, 60)
        mesh = _revolve(prof, 32, mod)
        stem_z = prof[-5, 1] + 1e-9
        v = mesh.vertices
        cols = _pick(
            (v[:, 2] > stem_z) & (np.linalg.norm(v[:, :2], axis=1) < 0.06 * R),
            _rgba(90, 60, 30),
            _jitter(rng, base, 15),
        )
    elif kind == "pear":
        Rb = R
        zb = H * uniform(rng, 0.3, 0.38)
        Rn = Rb * uniform(rng, 0.45, 0.6)
        zn = H * uniform(rng, 0.7, 0.8)
        ht = H * 0.9
        prof = _bez_chain(
            (0.0, 0.0),
            [
                ((0.6 * Rb, 0.0), (Rb, 0.3 * zb), (Rb, zb)),
                ((Rb, zb + 0.4 * (zn - zb)), (Rn, zn - 0.4 * (zn - zb)), (Rn, zn)),
                ((Rn, zn + 0.5 * (ht - zn)), (0.5 * Rn, ht), (0.08 * Rb, ht)),
            ],
            count=7,
        )
        prof = np.vstack([prof, [(0.04 * Rb, ht + 0.04 * H), (0.035 * Rb, H), (0.0, H)]])
        ph = uniform(rng, 0, 2 * np.pi)
        amp = uniform(rng, 0.0, 0.04)
        mesh = _revolve(prof, 32, lambda th, z: 1.0 + amp * np.cos(th + ph) * (z / H))
        v = mesh.vertices
        cols = _pick(
            v[:, 2] > ht + 1e-9,
            _rgba(90, 60, 30),
            _jitter(rng, [(170, 200, 70), (200, 170, 60), (150, 90, 40)][int(rng.integers(3))], 15),
        )
    else:
        L = 1.0
        Rc = L * uniform(rng, 0.5, 0.9)
        span = L / Rc
        s = np.linspace(0.0, 1.0, 20)
        ang = -0.5 * span + span * s
        r = 0.09 * L * uniform(rng, 0.85, 1.15) * np.sin(np.pi * np.clip(0.04 + 0.92 * s, 0, 1)) ** 0.45
        stalk = s > 0.9
        r = np.where(stalk, np.minimum(r, 0.028 * L), r)
        path = np.column_stack([Rc * np.sin(ang), -Rc * np.cos(ang), r + 0.15 * L * (2 * s - 1) ** 4])
        mesh = _sweep(path, r, r, n=10, side=(0, 0, 1), p=2.6, ext=(0.6 * r[0], 0.3 * r[-1]))
        v = mesh.vertices
        tip = (np.abs(v[:, 0] - path[0, 0]) < 0.05 * L) & (np.abs(v[:, 1] - path[0, 1]) < 0.05 * L)
        cols = np.tile(_jitter(rng, (240, 210, 60), 12), (len(v), 1))
        ends = np.linalg.norm(v[:, :2] - path[-1, :2], axis=1) < 0.1 * L
        cols[ends | tip] = _rgba(110, 90, 40)
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)


_VEG = {
    "carrot": (0.2, 0.035, 0.12),
    "pepper": (0.09, 0.1, 0.22),
    "eggplant": (0.18, 0.075, 0.12),
    "broccoli": (0.14, 0.14, 0.22),
    "cucumber": (0.16, 0.045, 0.08),
    "cabbage": (0.16, 0.13, 0.24),
}


@register_generator("vegetables")
def generate_vegetables(rng: np.random.Generator, mean_size: tuple[float, float, float]) -> trimesh.Trimesh:
    """A vegetable: carrot(s), bell pepper, eggplant, broccoli, cucumber / zucchini or cabbage.

    Carrot: 1-3 tapered tubes lying fanned out from a common top, each with 2-4 leaf stalks.
    Pepper: standing revolved body with 3-4 lobes (radial modulation), dimpled top and a thick
    stem.  Eggplant: bulbous tube on a slight arc with a green calyx and stem.  Broccoli:
    tapered stem and a crown of floret spheres.  Cucumber: long, nearly cylindrical tube with
    rounded ends.  Cabbage / lettuce: oblate head with twisted leaf ribs (radial modulation)
    and a flat stalk base.  Each kind keeps natural proportions; the class mean matches the prior.
    Varies: kind, size, lengths / radii, lobes, curvature, counts; colours per part.
    """
    kinds = list(_VEG)
    probs = np.array([_VEG[k][2] for k in kinds])
    wm = float(np.dot(probs, [_VEG[k][0] for k in kinds]))
    hm = float(np.dot(probs, [_VEG[k][1] for k in kinds]))
    kind = kinds[int(rng.choice(len(kinds), p=probs))]
    nw, nh, _ = _VEG[kind]
    W, H = _targets(rng, mean_size, nw / wm, nh / hm)
    green = _jitter(rng, (60, 140, 50), 15)
    if kind == "carrot":
        n = int(rng.choice([1, 2, 3], p=[0.3, 0.35, 0.35]))
        parts = []
        L = 1.0
        rmax = 0.075 * L
        for i in range(n):
            yaw = (i - 0.5 * (n - 1)) * uniform(rng, 0.3, 0.5)
            Li = L * uniform(rng, 0.8, 1.1)
            ri = rmax * uniform(rng, 0.8, 1.15)
            s = np.linspace(0.0, 1.0, 12)
            r = ri * (1.0 - 0.9 * s**1.2)
            x = s * Li
            pts = np.column_stack([x * math.cos(yaw), x * math.sin(yaw), r])
            c = _sweep(pts, r, r, n=10, side=(0, 0, 1), ext=(0.5 * ri, 0.08 * Li))
            parts.append(c)
            for _ in range(int(rng.integers(2, 5))):
                gy = yaw + math.pi + uniform(rng, -0.5, 0.5)
                gl = L * uniform(rng, 0.25, 0.45)
                gs = np.linspace(0.0, 1.0, 5)
                gp = np.column_stack(
                    [
                        -0.2 * ri * math.cos(yaw) + gs * gl * math.cos(gy),
                        -0.2 * ri * math.sin(yaw) + gs * gl * math.sin(gy),
                        ri * (1 - gs) + 0.012 * gs,
                    ]
                )
                parts.append(_sweep(gp, 0.012, 0.012, n=6, side=(0, 0, 1), ext=(0, 0.01)))
        mesh = _drop_voids(_union(parts))
        v = mesh.vertices
        # the greens fan out behind the carrots' tops (towards -x)
        cols = _pick(v[:, 0] > -0.25 * rmax, _jitter(rng, (240, 120, 20), 12), green)
    elif kind == "pepper":
        R = 0.5 * W
        prof = _round_fruit_profile(R, 0.5 * H * 0.85, 0.1 * H, 0.12 * H, -0.05)
        prof[:, 0] = np.where(prof[:, 0] > 0, prof[:, 0] ** 0.85 * R**0.15, 0.0)
        prof = _stem_top(prof, 0.07 * R, 0.22 * H)
        k = int(rng.integers(3, 5))
        ph = uniform(rng, 0, 2 * np.pi)
        amp = uniform(rng, 0.05, 0.1)
        mesh = _revolve(prof, 36, lambda th, z: 1.0 + amp * np.cos(k * th + ph))
        v = mesh.vertices
        col = _jitter(
            rng, [(210, 30, 25), (240, 200, 30), (60, 150, 40), (240, 130, 20)][int(rng.integers(4))], 12
        )
        cols = _pick(
            (v[:, 2] > prof[-5, 1] + 1e-9) & (np.linalg.norm(v[:, :2], axis=1) < 0.15 * R), green, col
        )
    elif kind in ("eggplant", "cucumber"):
        L = 1.0
        s = np.linspace(0.0, 1.0, 16)
        if kind == "eggplant":
            rmax = 0.22 * L * uniform(rng, 0.85, 1.15)
            r = (
                rmax
                * (0.45 + 0.55 * np.clip(s / 0.75, 0, 1) ** 1.5)
                * np.sqrt(np.clip(1.0 - ((s - 0.75) / 0.26) ** 2, 0.05, 1) * (s > 0.75) + (s <= 0.75))
            )
            bend = uniform(rng, 0.0, 0.15)
        else:
            rmax = 0.12 * L * uniform(rng, 0.8, 1.2)
            r = rmax * np.sqrt(np.clip(1.0 - ((s - 0.5) / 0.52) ** 8, 0.05, 1.0))
            bend = uniform(rng, 0.0, 0.08)
        r = np.maximum(r, 0.2 * rmax)
        path = np.column_stack([s * L, bend * L * np.sin(np.pi * s), r])
        body = _sweep(path, r, r, n=14, side=(0, 0, 1), ext=(0.3 * r[0], 0.4 * r[-1]))
        calyx_r = 1.15 * r[1]
        parts = [body]
        if kind == "eggplant":
            cp = np.array([(-0.02, 0.0, r[1]), (0.05, 0.0, r[1]), (0.09, 0.0, r[1])])
            parts.append(
                _sweep(
                    cp,
                    [calyx_r, calyx_r * 1.02, 0.7 * calyx_r],
                    [calyx_r, calyx_r * 1.02, 0.7 * calyx_r],
                    n=14,
                    side=(0, 0, 1),
                )
            )
        sp = np.array([(0.02, 0.0, r[0]), (-0.06, 0.0, r[0]), (-0.1, 0.0, r[0] + 0.01)])
        parts.append(_sweep(sp, 0.035 * L, 0.035 * L, n=8, side=(0, 0, 1), ext=(0, 0.01)))
        mesh = _union(parts)
        v = mesh.vertices
        col = (70, 30, 80) if kind == "eggplant" else (40, 90, 40)
        cols = _pick(v[:, 0] < (0.09 if kind == "eggplant" else 0.0) - 1e-9, green, _jitter(rng, col, 10))
    elif kind == "cabbage":
        R = 0.5 * W
        prof = _round_fruit_profile(R, 0.5 * H, 0.03 * H, 0.05 * H, uniform(rng, -0.05, 0.05))
        k = int(rng.integers(5, 9))
        amp = uniform(rng, 0.03, 0.06)
        tw = uniform(rng, 2.0, 5.0)
        ph = uniform(rng, 0, 2 * np.pi)
        mesh = _revolve(
            prof,
            40,
            lambda th, z: 1.0 + amp * np.cos(k * th + ph + tw * z / H) * np.sin(np.pi * np.clip(z / H, 0, 1)),
        )
        v = mesh.vertices
        r = np.linalg.norm(v[:, :2], axis=1)
        cols = _pick(
            (r < 0.35 * R) & (v[:, 2] < 0.1 * H),
            _jitter(rng, (200, 230, 160), 10),
            _jitter(rng, [(120, 180, 80), (90, 160, 70), (130, 60, 120)][int(rng.integers(3))], 12),
        )
    else:  # broccoli
        R = 0.5 * W
        rs = R * uniform(rng, 0.15, 0.22)
        rf = min(R * uniform(rng, 0.4, 0.5), 0.3 * H)
        top = H - rf
        zc = top - 0.5 * rf  # stem top, inside the central floret
        stem = _revolve([(0.0, 0.0), (rs, 0.0), (rs * 0.9, zc * 0.6), (rs * 1.6, zc), (0.0, zc)], 16)
        parts = [stem]
        parts.append(trimesh.creation.icosphere(subdivisions=1, radius=rf))
        parts[-1].apply_translation((0, 0, top))
        nf = int(rng.integers(5, 8))
        ph = uniform(rng, 0, 2 * np.pi)
        for j in range(nf):
            a = ph + 2 * np.pi * j / nf + uniform(rng, -0.2, 0.2)
            rr = rf * uniform(rng, 0.7, 0.9)
            s = trimesh.creation.icosphere(subdivisions=1, radius=rr)
            dz = uniform(rng, 0.25, 0.5) * rf
            d = math.sqrt(max((0.8 * (rf + rr)) ** 2 - dz**2, 0.0))
            s.apply_translation((d * math.cos(a), d * math.sin(a), top - dz))
            parts.append(s)
        mesh = _drop_voids(_union(parts))
        v = mesh.vertices
        cols = _pick(
            v[:, 2] < zc - 0.5 * rf, _jitter(rng, (150, 190, 100), 10), _jitter(rng, (40, 100, 40), 10)
        )
    mesh = _fit(mesh, W, H)
    return _paint(mesh, cols)
