"""Compiled per-pixel loops of the ray caster's scene-light mode (`Scene.lights` not empty).

Two passes around Open3D's occlusion test:

1. `shadow_rays`: for every hit pixel and every shadow-casting light the surface faces, one ray from
   the surface point (lifted `eps` along its normal) to the light: direction = light - origin, so
   `test_occlusions(..., tfar=1)` asks "is anything between the surface and the light?". Rays go
   first through a 2x2 grid of pixels; a pixel between grid samples that agree (same geometry, same
   verdict) takes their verdict, the others (shadow edges) get their own ray: about a third of the rays.
2. `shade_lit`: linear-light shading with the lights the pixel sees (`visible`), in linear RGB from
   sRGB albedo (vertex colour or texel), written back as sRGB through a lookup table:

       L = ambient * a + sum_lights [vis * I * c * max(n.l, 0) / r^2 * ((1 - m) a + ks' (n.h)^s * mix(1, a, m))]

   a: linear albedo, I * c: light intensity times colour, r: distance to the light, n: the face
   normal turned towards the camera, h: the Blinn-Phong half vector of l and the view direction,
   s: shininess, ks' = specular * (s + 8) / 8 (energy-normalised Blinn-Phong), m: metallic
   (per-face `face_mat` rows (s, ks', m), see `scene_gen.sensor.lighting.blinn_phong_params`).

Shapes: N = H * W pixels row-major, L lights. Everything float32 but the indices.
"""

from __future__ import annotations

import numba
import numpy as np

from scene_gen.sensor.kernels import _JIT, texel_index

UNTESTED = 2  # `visible` value of a (pixel, light) no shadow ray has decided yet


@numba.njit(cache=True, nogil=True, inline="always")
def _coarse_agree(gid, visible, i, v, u, w, h, j):
    """The shared verdict (0/1) of the 2x2-grid samples around pixel (v, u) for light j, or -1 when they
    differ, are untested or lie on another geometry than the pixel."""
    v0 = v - v % 2
    u0 = u - u % 2
    v1 = v0 + 2 if v0 + 2 < h else v0
    u1 = u0 + 2 if u0 + 2 < w else u0
    g = gid[i]
    first = visible[v0 * w + u0, j]
    if first == UNTESTED:
        return -1
    for vv in (v0, v1):
        for uu in (u0, u1):
            k = vv * w + uu
            if gid[k] != g or visible[k, j] != first:
                return -1
    return first


@numba.njit(**_JIT)
def shadow_rays(gid: np.ndarray, t_hit: np.ndarray, normal: np.ndarray, origin: np.ndarray, R: np.ndarray,
                x: np.ndarray, y: np.ndarray, miss: int, light_pos: np.ndarray, casts: np.ndarray,
                row_count: np.ndarray, rays: np.ndarray, ray_pixel: np.ndarray, ray_light: np.ndarray,
                visible: np.ndarray, coarse: bool) -> int:
    """Fill the first K rows of rays (>= N * L, 6) float32, ray_pixel and ray_light (int32); return K.

    A ray is made for pixel i and light j when the pixel hit something, light j casts shadows
    (casts[j]) and the surface, its normal turned towards the camera, faces the light. Two passes:
    coarse=True takes the pixels of the even rows and columns only; coarse=False the others, except
    that a pixel whose four surrounding grid samples hit its geometry and agree for a light takes
    their verdict into visible (N, L) uint8 without a ray (a shadow edge or a thin occluder between
    grid samples is traced; an occluder narrower than two pixels that none of them sees is missed).

    Rows are filled in parallel, each into its own block of the outputs (row v's block starts at
    v * W * L, so the outputs hold N * L rows), then moved to the front in row order, so the rays
    come out in pixel order whatever the thread count. row_count: (H,) int64 scratch.
    """
    h, w = y.shape[0], x.shape[0]
    n_lights = light_pos.shape[0]
    for v in numba.prange(h):
        row_count[v] = _shadow_row(v, gid, t_hit, normal, origin, R, x, y, miss, light_pos, casts,
                                   rays, ray_pixel, ray_light, visible, coarse, v * w * n_lights)
    k = 0
    for v in range(h):  # serial: a row's block only ever moves towards the front, over rows already moved
        src = v * w * n_lights
        if src != k:
            for r in range(row_count[v]):
                for c in range(6):
                    rays[k + r, c] = rays[src + r, c]
                ray_pixel[k + r] = ray_pixel[src + r]
                ray_light[k + r] = ray_light[src + r]
        k += row_count[v]
    return k


@numba.njit(cache=True, nogil=True)
def _shadow_row(v, gid, t_hit, normal, origin, R, x, y, miss, light_pos, casts, rays, ray_pixel, ray_light,
                visible, coarse, k0) -> int:
    """The rays of row v (see `shadow_rays`) written from row k0 of rays on; returns how many."""
    w = x.shape[0]
    h = y.shape[0]
    n_lights = light_pos.shape[0]
    k = k0
    yv = y[v]
    for u in range(w):
        i = v * w + u
        if gid[i] >= miss:
            continue
        on_grid = v % 2 == 0 and u % 2 == 0
        if coarse != on_grid:
            continue
        xu = x[u]
        d0 = xu * R[0, 0] + yv * R[0, 1] + R[0, 2]
        d1 = xu * R[1, 0] + yv * R[1, 1] + R[1, 2]
        d2 = xu * R[2, 0] + yv * R[2, 1] + R[2, 2]
        t = t_hit[i]
        p0, p1, p2 = origin[0] + t * d0, origin[1] + t * d1, origin[2] + t * d2
        n0, n1, n2 = normal[i, 0], normal[i, 1], normal[i, 2]
        if n0 * d0 + n1 * d1 + n2 * d2 > 0:
            n0, n1, n2 = -n0, -n1, -n2
        eps = np.float32(1e-4) * (np.float32(1.0) + t)
        o0, o1, o2 = p0 + eps * n0, p1 + eps * n1, p2 + eps * n2
        for j in range(n_lights):
            if not casts[j]:
                continue
            l0, l1, l2 = light_pos[j, 0] - o0, light_pos[j, 1] - o1, light_pos[j, 2] - o2
            if n0 * l0 + n1 * l1 + n2 * l2 <= 0:
                continue
            if not coarse:
                verdict = _coarse_agree(gid, visible, i, v, u, w, h, j)
                if verdict >= 0:
                    visible[i, j] = verdict
                    continue
            rays[k, 0], rays[k, 1], rays[k, 2] = o0, o1, o2
            rays[k, 3], rays[k, 4], rays[k, 5] = l0, l1, l2
            ray_pixel[k] = i
            ray_light[k] = j
            k += 1
    return k - k0


@numba.njit(cache=True, nogil=True)
def mark_shadowed(occluded: np.ndarray, ray_pixel: np.ndarray, ray_light: np.ndarray, visible: np.ndarray) -> None:
    """visible (N, L) uint8 := 0 where the shadow ray of (pixel, light) is occluded, 1 where it is not."""
    for k in range(occluded.shape[0]):
        visible[ray_pixel[k], ray_light[k]] = 0 if occluded[k] else 1


@numba.njit(**_JIT)
def shade_lit(gid: np.ndarray, t_hit: np.ndarray, prim: np.ndarray, uvs: np.ndarray, normal: np.ndarray,
              origin: np.ndarray, R: np.ndarray, x: np.ndarray, y: np.ndarray, miss: int,
              instance_lut: np.ndarray, semantic_lut: np.ndarray, face_start: np.ndarray,
              corner_rgb: np.ndarray, flat: bool, face_tex: np.ndarray, corner_uv: np.ndarray,
              texels: np.ndarray, tex_info: np.ndarray, face_mat: np.ndarray,
              light_pos: np.ndarray, light_rgb: np.ndarray, visible: np.ndarray, ambient: float,
              to_linear: np.ndarray, to_srgb: np.ndarray,
              depth: np.ndarray, instance: np.ndarray, semantic: np.ndarray, color: np.ndarray,
              normal_out: np.ndarray) -> None:
    """Like `kernels.shade_hits`, but colour from the scene's lights (module docstring).

    light_pos (L, 3) world metres; light_rgb (L, 3) intensity * colour; visible (N, L) uint8 (1: the
    light reaches the pixel's surface); face_mat (F + 1, 3) (shininess, ks', metallic); to_linear (256,)
    float32 sRGB byte -> linear; to_srgb (4096,) uint8 linear (index round(x * 4095), x clipped to 1) -> sRGB.
    """
    h, w = y.shape[0], x.shape[0]
    n_lights = light_pos.shape[0]
    amb = np.float32(ambient)
    one = np.float32(1.0)
    top = np.float32(to_srgb.shape[0] - 1)
    for v in numba.prange(h):
        yv = y[v]
        for u in range(w):
            i = v * w + u
            g = gid[i]
            hit = g < miss
            e = g if hit else miss
            instance[i] = instance_lut[e]
            semantic[i] = semantic_lut[e]
            if not hit:
                depth[i] = np.float32(0.0)
                for c in range(3):
                    color[i, c] = 0
                    normal_out[i, c] = np.float32(0.0)
                continue
            t = t_hit[i]
            depth[i] = t
            f = face_start[e] + prim[i]
            n0, n1, n2 = normal[i, 0], normal[i, 1], normal[i, 2]
            normal_out[i, 0], normal_out[i, 1], normal_out[i, 2] = n0, n1, n2
            # albedo (linear)
            tex = face_tex[f]
            if tex >= 0:
                j = texel_index(corner_uv, f, uvs[i, 0], uvs[i, 1], tex_info[tex, 0], tex_info[tex, 1], tex_info[tex, 2])
                a0, a1, a2 = to_linear[texels[j, 0]], to_linear[texels[j, 1]], to_linear[texels[j, 2]]
            elif flat:
                a0, a1, a2 = to_linear[corner_rgb[f, 0, 0]], to_linear[corner_rgb[f, 0, 1]], to_linear[corner_rgb[f, 0, 2]]
            else:
                b1, b2 = uvs[i, 0], uvs[i, 1]
                b0 = one - b1 - b2
                a0 = b0 * to_linear[corner_rgb[f, 0, 0]] + b1 * to_linear[corner_rgb[f, 1, 0]] + b2 * to_linear[corner_rgb[f, 2, 0]]
                a1 = b0 * to_linear[corner_rgb[f, 0, 1]] + b1 * to_linear[corner_rgb[f, 1, 1]] + b2 * to_linear[corner_rgb[f, 2, 1]]
                a2 = b0 * to_linear[corner_rgb[f, 0, 2]] + b1 * to_linear[corner_rgb[f, 1, 2]] + b2 * to_linear[corner_rgb[f, 2, 2]]
            # geometry: world ray, hit point, normal towards the camera, unit view vector
            xu = x[u]
            d0 = xu * R[0, 0] + yv * R[0, 1] + R[0, 2]
            d1 = xu * R[1, 0] + yv * R[1, 1] + R[1, 2]
            d2 = xu * R[2, 0] + yv * R[2, 1] + R[2, 2]
            p0, p1, p2 = origin[0] + t * d0, origin[1] + t * d1, origin[2] + t * d2
            if n0 * d0 + n1 * d1 + n2 * d2 > 0:
                n0, n1, n2 = -n0, -n1, -n2
            dn = one / np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            v0, v1, v2 = -d0 * dn, -d1 * dn, -d2 * dn
            shin, ks, metal = face_mat[f, 0], face_mat[f, 1], face_mat[f, 2]
            kd = one - metal
            s0, s1, s2 = one + metal * (a0 - one), one + metal * (a1 - one), one + metal * (a2 - one)
            r0, r1, r2 = amb * a0, amb * a1, amb * a2
            for lj in range(n_lights):
                if visible[i, lj] == 0:
                    continue
                l0, l1, l2 = light_pos[lj, 0] - p0, light_pos[lj, 1] - p1, light_pos[lj, 2] - p2
                d2l = l0 * l0 + l1 * l1 + l2 * l2
                il = one / np.sqrt(d2l)
                l0, l1, l2 = l0 * il, l1 * il, l2 * il
                ndl = n0 * l0 + n1 * l1 + n2 * l2
                if ndl <= 0:
                    continue
                irr = ndl / d2l
                spec = np.float32(0.0)
                if ks > 0:
                    h0, h1, h2 = l0 + v0, l1 + v1, l2 + v2
                    hn = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
                    if hn > 0:
                        ndh = (n0 * h0 + n1 * h1 + n2 * h2) / hn
                        if ndh > 0:
                            spec = ks * ndh ** shin
                r0 += irr * light_rgb[lj, 0] * (kd * a0 + spec * s0)
                r1 += irr * light_rgb[lj, 1] * (kd * a1 + spec * s1)
                r2 += irr * light_rgb[lj, 2] * (kd * a2 + spec * s2)
            color[i, 0] = to_srgb[np.int64(min(r0, one) * top + np.float32(0.5))]
            color[i, 1] = to_srgb[np.int64(min(r1, one) * top + np.float32(0.5))]
            color[i, 2] = to_srgb[np.int64(min(r2, one) * top + np.float32(0.5))]
