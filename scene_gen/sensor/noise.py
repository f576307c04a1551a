"""Depth-camera noise, applied per view to a clean rendering.

The model follows how an active-stereo camera (RealSense D435/D435i) forms depth. The reference (left)
imager sees the scene; the second imager sits `baseline` metres along the reference camera's +x axis;
depth comes from the disparity d = fx * B / z between the two. In order:

1. Stereo occlusion: a pixel whose surface point the second imager cannot see has no depth. In the
   second image the point lands at column u - d; along a row, a pixel is hidden when some pixel to its
   right lands at or left of it (it is closer, so it wins). This makes the shadow band on the left of
   every foreground edge, f*B*(1/z_fg - 1/z_bg) pixels wide, and the left invalid band (u - d < 0).
2. Lateral jitter: each pixel reads the depth of a neighbour displaced by Gaussian pixel noise.
3. Disparity noise: Gaussian with sigma = `subpixel` px, of which a share `correlated_share` of the
   variance is drawn on a grid `correlated_cell` px wide (pixels of the sensor's native stream, scaled
   with the view's resolution) and upsampled bilinearly (the low-frequency "wavy" error of real units);
   then disparity is quantised to `disparity_step` px (1/32 on the D435).
4. Range limits: z outside [min_depth, max_depth] (min_depth 0 = the sensor's disparity search limit).
5. Dropout: grazing angle (probability ramps from 0 at `grazing_deg[0]` to 1 at `grazing_deg[1]`, the
   angle between the surface normal and the viewing ray), depth edges (a relative jump above `edge_jump`
   to a 4-neighbour), IR-dark surfaces (colour luminance below `dark_luminance`), materials
   (specular / transparent, per instance), and a small random fraction everywhere.
6. Output quantisation to `depth_unit` metres (the uint16 depth stream: 1 mm by default on the device,
   100 um when set for close range; the `d435i` preset uses 100 um so that plane noise at 0.3 m is the
   sensor's and not the unit's; set depth_unit=0.001 for the default stream).

`family="kinect_v1"` swaps step 3 for the axial/lateral model of Nguyen, Izadi and Lovell (2012):
sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m for angles below 60 deg, plus (0.0001 / sqrt(z)) theta^2 /
(pi/2 - theta)^2 above, and lateral sigma 0.8 + 0.035 theta / (pi/2 - theta) px; disparity is quantised
to 1/8 px. `family="none"` leaves depth untouched (only dropout and quantisation apply, if set).

All randomness comes from the generator passed in, drawn in a fixed order, so a view's noise is a
function of (clean view, parameters, seed); give each view its own generator (`view_rng`).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import numpy as np

from scene_gen.sensor import kernels
from scene_gen.sensor.camera_models import DepthCameraModel
from scene_gen.sensor.noise_presets import NOISE_PRESETS  # noqa: F401 - re-exported
from scene_gen.sensor.raycast import _ray_factors
from toolkit.config import check, in_range, non_negative, ordered_pair
from toolkit.contracts import RenderedView
from toolkit.errors import ConfigError
from toolkit.seeding import make_rng

MATERIALS = ("diffuse", "specular", "transparent")
MATERIAL_CODE = {name: i for i, name in enumerate(MATERIALS)}


@dataclass(frozen=True)
class DepthNoiseConfig:
    """Every parameter of the depth (and optional colour) noise; defaults are the `d435i` preset.

    Lengths in metres, angles in degrees, disparities and jitter in pixels of the depth stream.
    `materials` maps class names to a material: entries "<class name>=<diffuse|specular|transparent>".
    """

    preset: str = "d435i"
    family: Literal["none", "stereo", "kinect_v1"] = "stereo"
    subpixel: float = field(default=0.08, metadata=in_range(0.0, 2.0))
    correlated_share: float = field(default=0.25, metadata=in_range(0.0, 1.0))
    correlated_cell: int = field(default=8, metadata=in_range(2, 256))
    disparity_step: float = field(default=1.0 / 32.0, metadata=in_range(0.0, 1.0))
    lateral_sigma: float = field(default=0.3, metadata=in_range(0.0, 5.0))
    stereo_shadow: bool = True
    min_depth: float = field(default=0.0, metadata=non_negative())
    max_depth: float = field(default=4.0, metadata=in_range(0.01, 100.0))
    grazing_deg: tuple[float, float] = field(default=(72.0, 82.0), metadata=ordered_pair(0.0, 90.0))
    edge_jump: float = field(default=0.04, metadata=in_range(0.0, 10.0))
    edge_dropout: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    dark_luminance: float = field(default=12.0, metadata=in_range(0.0, 255.0))
    dark_dropout: float = field(default=0.6, metadata=in_range(0.0, 1.0))
    specular_dropout: float = field(default=0.3, metadata=in_range(0.0, 1.0))
    transparent_dropout: float = field(default=0.95, metadata=in_range(0.0, 1.0))
    materials: tuple[str, ...] = field(default=(), metadata=check(
        lambda v: all(len(e.split("=")) == 2 and e.split("=")[1] in MATERIALS for e in v),
        "entries 'class name=diffuse|specular|transparent'"))
    random_dropout: float = field(default=0.005, metadata=in_range(0.0, 1.0))
    depth_unit: float = field(default=0.0001, metadata=in_range(0.0, 0.1))
    color_sigma: float = field(default=0.0, metadata=in_range(0.0, 64.0))
    exposure: tuple[float, float] = field(default=(1.0, 1.0), metadata=ordered_pair(0.05, 20.0))

    def material_of(self) -> dict[str, str]:
        return dict(e.split("=") for e in self.materials)




def noise_preset(name: str, **overrides: Any) -> DepthNoiseConfig:
    """A preset with optional field overrides; ConfigError for an unknown name."""
    if name not in NOISE_PRESETS:
        raise ConfigError(f"config: unknown noise preset {name!r}; available: {', '.join(NOISE_PRESETS)}")
    return DepthNoiseConfig(**{"preset": name, **NOISE_PRESETS[name], **overrides})


def expand_noise_preset(data: dict[str, Any]) -> dict[str, Any]:
    """A config mapping for DepthNoiseConfig with its preset's values under the explicitly given ones."""
    name = data.get("preset", "d435i")
    if name not in NOISE_PRESETS:
        raise ConfigError(f"config: sensor.noise.preset is {name!r}; expected one of {', '.join(NOISE_PRESETS)}")
    base = {k: list(v) if isinstance(v, tuple) else v for k, v in NOISE_PRESETS[name].items()}
    return {**base, **data}


def view_rng(seed: int, view_index: int) -> np.random.Generator:
    """The generator of one view's noise: independent between views, fixed by (seed, index)."""
    return make_rng(seed, "depth-noise", view_index)


def stereo_occlusion(depth: np.ndarray, fx: float, baseline: float) -> np.ndarray:
    """(H, W) bool: pixels the second imager (at +baseline along camera x) cannot see, incl. the left band.

    depth: (H, W) float32 z-depth in metres, 0 = nothing there (which hides nothing).
    """
    out = np.empty(depth.shape, bool)
    with kernels.PARALLEL_LOCK:
        kernels.stereo_hidden(np.ascontiguousarray(depth, np.float32), np.float32(fx * baseline), out)
    return out


def _upsampled_field(rng: np.random.Generator, h: int, w: int, cell: int) -> np.ndarray:
    """(H, W) float64 Gaussian field drawn on a `cell`-px grid and upsampled bilinearly, unit variance on average.

    Interpolated with elementwise products and sums, never a BLAS product: a matrix product rounds as the
    BLAS build does (fused multiply-adds, blocking), which made the field differ from this formula, and so
    between machines, wherever `cell` is not a power of two (then the weights are not exact in binary).
    """
    gh, gw = h // cell + 2, w // cell + 2
    g = rng.standard_normal((gh, gw), dtype=np.float32)
    y = (np.arange(h, dtype=np.float32) + 0.5) / cell
    x = (np.arange(w, dtype=np.float32) + 0.5) / cell
    y0, x0 = y.astype(np.int64), x.astype(np.int64)
    fy, fx = (y - y0)[:, None], (x - x0)[None, :]  # float64 (float32 minus int64)
    along_x = g[:, x0] * (1 - fx) + g[:, x0 + 1] * fx  # (gh, W): interpolate the grid rows first
    out = along_x[y0] * (1 - fy) + along_x[y0 + 1] * fy  # then the columns
    # bilinear mixing lowers the variance between nodes; rescale to unit variance on average
    return out / np.float32(np.sqrt(np.mean((1 - fy) ** 2 + fy**2) * np.mean((1 - fx) ** 2 + fx**2)))


@functools.lru_cache(maxsize=16)
def _rounded_gaussian_table(sigma: float) -> np.ndarray:
    """(65536,) int8: offset k with probability P(rint(N(0, sigma)) = k), quantised to 1/65536."""
    from scipy.special import ndtr

    ks = np.arange(-8, 9)
    cdf = ndtr((ks + 0.5) / sigma)  # P(X < k + 1/2)
    edges = np.rint(cdf * 65536).astype(np.int64)
    table = np.searchsorted(edges, np.arange(65536), side="right") - 8
    out = np.clip(table, -8, 8).astype(np.int8)
    out.setflags(write=False)
    return out


def _jitter_lookup(depth: np.ndarray, sigma: np.ndarray | float, rng: np.random.Generator) -> np.ndarray:
    """Each pixel takes the depth of the pixel nearest to its position displaced by N(0, sigma) px per axis.

    A scalar sigma draws the rounded offsets from a 16-bit table of their exact probabilities (one uint16
    per axis and pixel, several times cheaper than Gaussian draws); a per-pixel sigma draws Gaussians.
    """
    h, w = depth.shape
    if np.ndim(sigma) == 0:
        table = _rounded_gaussian_table(float(sigma))
        du = table[rng.integers(0, 65536, (h, w), dtype=np.uint16)]
        dv = table[rng.integers(0, 65536, (h, w), dtype=np.uint16)]
    else:
        du = np.rint(rng.standard_normal((h, w), dtype=np.float32) * sigma).astype(np.int64)
        dv = np.rint(rng.standard_normal((h, w), dtype=np.float32) * sigma).astype(np.int64)
    moved = np.flatnonzero((du != 0) | (dv != 0))  # most pixels keep their own depth
    rows, cols = np.divmod(moved, w)
    src = np.clip(rows + dv.ravel()[moved], 0, h - 1) * w + np.clip(cols + du.ravel()[moved], 0, w - 1)
    out = depth.copy()
    out.ravel()[moved] = depth.ravel()[src]
    return out


def _edge_pixels(depth: np.ndarray, jump: float) -> np.ndarray:
    """(H, W) bool: valid pixels with a 4-neighbour whose depth differs by more than jump * z (or is empty)."""
    out = np.empty(depth.shape, bool)
    with kernels.PARALLEL_LOCK:
        kernels.depth_edges(np.ascontiguousarray(depth, np.float32), np.float32(jump), out)
    return out


def _luminance(color: np.ndarray) -> np.ndarray:
    """(H, W) uint16 Rec. 601 luma of uint8 RGB, in 0-255 (integer weights 77/150/29 out of 256)."""
    c = color.astype(np.uint16)
    return (c[..., 0] * 77 + c[..., 1] * 150 + c[..., 2] * 29) >> 8


def incidence_cosine(view: RenderedView) -> np.ndarray:
    """(H, W) float32 |cos| of the angle between each pixel's surface normal and its viewing ray (0 where no hit)."""
    k = view.camera.intrinsics
    R = np.ascontiguousarray(view.camera.T_world_from_camera[:3, :3], np.float32)
    x, y, inv = _ray_factors(k)
    out = np.empty((k.height, k.width), np.float32)
    with kernels.PARALLEL_LOCK:
        kernels.incidence_cosine(view.normal.reshape(-1, 3), R, x.ravel(), y.ravel(), inv, out)
    return out


def _grazing_ramp(cos: np.ndarray, lo_deg: float, hi_deg: float) -> np.ndarray:
    """(H, W) float32 dropout probability from the incidence angle: 0 below lo_deg, 1 above hi_deg, linear between.

    The angle (arccos) is only taken where it can exceed lo_deg: most pixels face the camera well enough.
    """
    lo, hi = float(np.deg2rad(lo_deg)), float(np.deg2rad(hi_deg))
    ramp = np.zeros(cos.shape, np.float32)
    near = np.flatnonzero(cos.ravel() < np.float32(np.cos(lo) + 1e-3))  # a margin for float32 rounding
    theta = np.arccos(np.clip(cos.ravel()[near], 0.0, 1.0))
    part = np.clip((theta - lo) / max(hi - lo, 1e-6), 0.0, 1.0) if hi > lo else (theta >= lo).astype(np.float32)
    ramp.ravel()[near] = part
    return ramp


def _kinect_axial_sigma(z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    steep = theta > np.deg2rad(60.0)
    extra = (0.0001 / np.sqrt(np.maximum(z, 1e-3))) * theta**2 / np.maximum(np.pi / 2 - theta, 1e-3) ** 2
    return np.where(steep, sigma + extra, sigma).astype(np.float32)


def noisy_depth(
    view: RenderedView,
    sensor: DepthCameraModel,
    cfg: DepthNoiseConfig,
    rng: np.random.Generator,
    material_codes: np.ndarray | None = None,
) -> np.ndarray:
    """(H, W) float32 noisy z-depth (m, 0 = invalid) of a clean view.

    sensor: gives fx (of the view's intrinsics: the view may be a resized stream) and the baseline.
    material_codes: optional (H, W) uint8 codes of MATERIALS per pixel (0 diffuse).
    Draws, in order: jitter (2 fields), disparity noise (white, then correlated), dropout (1 field).
    """
    k = view.camera.intrinsics
    fb = np.float32(k.fx * sensor.baseline)
    clean = view.depth
    valid = clean > 0
    hidden = stereo_occlusion(clean, k.fx, sensor.baseline) if cfg.stereo_shadow else np.zeros(clean.shape, bool)

    grazing = cfg.grazing_deg[0] < 90.0
    cos = incidence_cosine(view) if cfg.family == "kinect_v1" or grazing else None
    theta = np.arccos(np.clip(cos, 0.0, 1.0)) if cfg.family == "kinect_v1" else None  # per-pixel kinect sigmas

    if cfg.family == "kinect_v1":
        lateral = 0.8 + 0.035 * theta / np.maximum(np.pi / 2 - theta, 1e-3)
        z = _jitter_lookup(clean, lateral, rng)
    elif cfg.lateral_sigma > 0:
        z = _jitter_lookup(clean, cfg.lateral_sigma, rng)
    else:
        z = clean.copy()
    valid &= z > 0

    safe = np.where(valid, z, np.float32(1.0))
    if cfg.family == "stereo":
        d = fb / safe
        if cfg.subpixel > 0:
            white_sigma = np.float32(cfg.subpixel * np.sqrt(1.0 - cfg.correlated_share))
            d += rng.standard_normal(d.shape, dtype=np.float32) * white_sigma
            if cfg.correlated_share > 0:
                corr_sigma = np.float32(cfg.subpixel * np.sqrt(cfg.correlated_share))
                cell = max(2, int(round(cfg.correlated_cell * k.width / sensor.depth.width)))  # same optics, any resolution
                d += _upsampled_field(rng, *d.shape, cell) * corr_sigma
        if cfg.disparity_step > 0:
            step = np.float32(cfg.disparity_step)
            d = np.rint(d / step) * step
        valid &= d > 0
        z = fb / np.where(valid, d, np.float32(1.0))
    elif cfg.family == "kinect_v1":
        z = safe + rng.standard_normal(z.shape, dtype=np.float32) * _kinect_axial_sigma(safe, theta)
        if cfg.disparity_step > 0:
            step = np.float32(cfg.disparity_step)
            z = fb / np.maximum(np.rint(fb / np.maximum(z, 1e-3) / step) * step, step)
    else:
        z = safe

    z_min = cfg.min_depth if cfg.min_depth > 0 else sensor.min_depth * k.fx / sensor.depth.fx
    valid &= (z >= z_min) & (z <= cfg.max_depth) & ~hidden

    p_drop = np.full(clean.shape, np.float32(cfg.random_dropout))
    if grazing:
        p_drop = np.maximum(p_drop, _grazing_ramp(cos, *cfg.grazing_deg))
    if cfg.edge_jump > 0 and cfg.edge_dropout > 0:
        p_drop = np.maximum(p_drop, np.where(_edge_pixels(clean, cfg.edge_jump), np.float32(cfg.edge_dropout), 0))
    if cfg.dark_luminance > 0 and cfg.dark_dropout > 0:
        p_drop = np.maximum(p_drop, np.where(_luminance(view.color) < cfg.dark_luminance, np.float32(cfg.dark_dropout), 0))
    if material_codes is not None:
        per_code = np.array([0.0, cfg.specular_dropout, cfg.transparent_dropout], np.float32)
        p_drop = np.maximum(p_drop, per_code[material_codes])
    valid &= rng.random(clean.shape, dtype=np.float32) >= p_drop

    out = np.where(valid, z, np.float32(0.0)).astype(np.float32)
    if cfg.depth_unit > 0:
        unit = np.float32(cfg.depth_unit)
        out = np.rint(out / unit) * unit
    return out


def noisy_color(color: np.ndarray, cfg: DepthNoiseConfig, rng: np.random.Generator) -> np.ndarray:
    """(H, W, 3) uint8 colour with an exposure gain drawn per view and Gaussian pixel noise (optional)."""
    if cfg.color_sigma <= 0 and cfg.exposure == (1.0, 1.0):
        return color
    gain = np.float32(rng.uniform(*cfg.exposure))
    c = color.astype(np.float32) * gain
    if cfg.color_sigma > 0:
        c += rng.standard_normal(c.shape, dtype=np.float32) * np.float32(cfg.color_sigma)
    return np.clip(np.rint(c), 0, 255).astype(np.uint8)


def material_codes_of(view: RenderedView, material_by_instance: dict[int, str]) -> np.ndarray | None:
    """(H, W) uint8 material codes from instance ids, or None when every instance is diffuse."""
    special = {i: MATERIAL_CODE[m] for i, m in material_by_instance.items() if m != "diffuse"}
    if not special:
        return None
    lut_size = max(max(special) + 2, int(view.instance.max(initial=0)) + 2)
    lut = np.zeros(lut_size, np.uint8)
    for i, code in special.items():
        lut[i + 1] = code
    return lut[view.instance + 1]  # instance -1 (nothing hit) -> lut[0] = diffuse


def apply_noise(
    view: RenderedView,
    sensor: DepthCameraModel,
    cfg: DepthNoiseConfig,
    rng: np.random.Generator,
    material_by_instance: dict[int, str] | None = None,
) -> RenderedView:
    """A new view with noisy depth (and colour effects, if configured); labels and normals stay the clean ones."""
    codes = material_codes_of(view, material_by_instance or {})
    depth = noisy_depth(view, sensor, cfg, rng, codes)
    color = noisy_color(view.color, cfg, rng)
    return replace(view, depth=depth, color=color)


def describe(cfg: DepthNoiseConfig) -> dict[str, Any]:
    """Plain-data record of every parameter (written with the views)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}
