"""Scene lights: sampling them for a composed scene, colour temperature, and the shading constants
both renderers share (sRGB <-> linear tables, Blinn-Phong parameters of a `Material`).

Shading model of the scene-light mode (`Scene.lights` not empty), in linear RGB:

    L = ambient * a + sum_lights visible * I * c * max(n.l, 0) / r^2 * ((1 - m) a + ks' (n.h)^s mix(1, a, m))

with a the albedo (vertex colour or texel, decoded from sRGB), I and c a light's intensity and colour,
r the distance to it, s and ks' from `blinn_phong_params`, m the metallic factor; the result is encoded
back to sRGB bytes. A surface facing a light of intensity I at 1 m with no ambient gets I * a: the
convention of `toolkit.contracts.Light`.
"""

from __future__ import annotations

import functools

import numpy as np

from toolkit.contracts import Light, Material

#: Colour temperatures sampled for scene lights (kelvin): warm incandescent .. overcast daylight.
TEMPERATURE_RANGE = (2700.0, 6500.0)
#: Light heights above the floor (metres): ceiling lamps.
HEIGHT_RANGE = (1.5, 2.5)
#: Target direct irradiance on the table top summed over lights (relative units: 1 = a surface shows
#: its full albedo) and the ambient share; together they keep a mid-grey table top mid-grey.
IRRADIANCE_RANGE = (0.45, 0.85)
AMBIENT_RANGE = (0.08, 0.2)
MAX_SHININESS = 2000.0


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding of sRGB values in 0..1 (float64)."""
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encoding of linear values in 0..1 (float64)."""
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


@functools.lru_cache(maxsize=1)
def srgb_tables() -> tuple[np.ndarray, np.ndarray]:
    """(to_linear (256,) float32: sRGB byte -> linear 0..1, to_srgb (4096,) uint8: linear round(x * 4095) -> sRGB byte)."""
    to_linear = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)
    to_srgb = np.rint(linear_to_srgb(np.arange(4096) / 4095.0) * 255.0).astype(np.uint8)
    for a in (to_linear, to_srgb):
        a.setflags(write=False)
    return to_linear, to_srgb


def kelvin_to_rgb(kelvin: float) -> tuple[float, float, float]:
    """Linear RGB (max component 1) of a black body at `kelvin` (1000-40000 K).

    Tanner Helland's fit of the CIE 1964 10-degree black-body colours ("How to convert temperature
    (K) to RGB", 2012), which gives sRGB bytes; decoded to linear and scaled so the largest component
    is 1. Accurate to a few sRGB levels over 1000-40000 K, which is plenty for lamp tints.
    """
    t = float(np.clip(kelvin, 1000.0, 40000.0)) / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    srgb = np.clip(np.array([r, g, b]), 0.0, 255.0) / 255.0
    lin = srgb_to_linear(srgb)
    lin = lin / lin.max()
    return tuple(float(x) for x in lin)


def blinn_phong_params(materials: tuple[Material, ...] | list[Material]) -> np.ndarray:
    """(M, 3) float32 rows (shininess s, normalised strength ks', metallic) of each material.

    GGX-to-Blinn-Phong: alpha = roughness^2, s = 2 / alpha^2 - 2 (clipped to 0..MAX_SHININESS);
    ks' = specular * (s + 8) / 8, so a rough surface's broad lobe and a smooth one's sharp highlight
    reflect about the same energy.
    """
    out = np.zeros((len(materials), 3), np.float32)
    for i, m in enumerate(materials):
        alpha = max(m.roughness, 0.02) ** 2
        s = float(np.clip(2.0 / alpha**2 - 2.0, 0.0, MAX_SHININESS))
        out[i] = (s, m.specular * (s + 8.0) / 8.0, m.metallic)
    return out


def sample_lights(rng: np.random.Generator, table_top_height: float, table_size: tuple[float, float],
                  n_range: tuple[int, int] = (1, 4)) -> tuple[tuple[Light, ...], float]:
    """1-4 ceiling lights above a table and an ambient share: (lights, ambient).

    rng: the scene's generator (e.g. make_rng(scene_seed, "lights")); table_top_height: z of the top
    (m); table_size: (dx, dy) of the top (m); n_range: inclusive count range.
    Each light: x, y uniform over the table grown by 1 m on each side; z uniform in HEIGHT_RANGE
    (at least 0.6 m above the top); colour temperature uniform in TEMPERATURE_RANGE; casts shadows.
    Intensities share a total direct irradiance at the table centre drawn from IRRADIANCE_RANGE
    (so the top is neither black nor saturated), split by random weights; ambient from AMBIENT_RANGE.
    """
    lo, hi = int(n_range[0]), int(n_range[1])
    if not 1 <= lo <= hi:
        raise ValueError(f"sample_lights: n_range must be 1 <= lo <= hi, got {n_range}")
    n = int(rng.integers(lo, hi + 1))
    half = np.asarray(table_size, np.float64) / 2.0 + 1.0
    target = float(rng.uniform(*IRRADIANCE_RANGE))
    weights = rng.dirichlet(np.full(n, 2.0))
    centre = np.array([0.0, 0.0, float(table_top_height)])
    lights = []
    for j in range(n):
        xy = rng.uniform(-half, half)
        z = max(float(rng.uniform(*HEIGHT_RANGE)), float(table_top_height) + 0.6)
        pos = np.array([xy[0], xy[1], z])
        d = pos - centre
        r2 = float(d @ d)
        cos = d[2] / np.sqrt(r2)  # the top faces +z
        kelvin = float(rng.uniform(*TEMPERATURE_RANGE))
        color = kelvin_to_rgb(kelvin)
        luminance = 0.2126 * color[0] + 0.7152 * color[1] + 0.0722 * color[2]
        intensity = target * weights[j] * r2 / max(cos, 0.2) / luminance
        lights.append(Light(tuple(pos.tolist()), intensity, color, kelvin, True))
    ambient = float(rng.uniform(*AMBIENT_RANGE))
    return tuple(lights), ambient
