"""Depth pre-filter presets of `tabletop fuse --depth-filter off|<preset>` and their CLI parameters.

The pre-filter (`scene_gen.fusion.tsdf.TsdfFuser.filtered_depth`) is an edge-preserving bilateral filter
applied to each depth image in inverse depth (the disparity domain, where stereo noise is uniform), like
the RealSense SDK's spatial filter; holes stay holes. Its parameters: window `kernel` (odd, pixels), value
`sigma` (1/m of inverse depth: steps larger than a few sigma, i.e. real edges, are kept) and
`spatial_sigma` (pixels).

Presets:
    bilateral  kernel 5, sigma 0.03 1/m, spatial 2 px: the generator's own filter (`fusion.depth_filter`
               of a generate config), about 0.65 px of D435 disparity at 848x480; the default.
    strong     kernel 7, sigma 0.06 1/m, spatial 3 px: twice the value range over a wider window, for
               noisier depth (far ranges, older structured-light sensors); flattens small steps too.
    off        no filter: the depth is integrated as measured.
`--filter-kernel`, `--filter-sigma`, `--filter-spatial-sigma` override a preset's values.
"""

from __future__ import annotations

from dataclasses import dataclass

from toolkit.errors import ConfigError


@dataclass(frozen=True)
class FilterParams:
    """kernel: odd window in pixels (>= 3); sigma: value sigma in inverse depth, 1/m; spatial_sigma: pixels."""

    kernel: int
    sigma: float
    spatial_sigma: float


FILTER_PRESETS: dict[str, FilterParams] = {
    "bilateral": FilterParams(5, 0.03, 2.0),
    "strong": FilterParams(7, 0.06, 3.0),
}
FILTER_CHOICES: tuple[str, ...] = ("off", *FILTER_PRESETS)


def filter_settings(preset: str, kernel: int | None = None, sigma: float | None = None,
                    spatial_sigma: float | None = None) -> dict[str, object]:
    """The TsdfSettings fields (depth_filter, filter_kernel, filter_sigma, filter_spatial_sigma) of a preset
    with overrides. ConfigError for an unknown preset, an even or < 3 kernel, non-positive sigmas, or a
    parameter given with "off" (it would have no effect)."""
    given = {"--filter-kernel": kernel, "--filter-sigma": sigma, "--filter-spatial-sigma": spatial_sigma}
    if preset == "off":
        set_ = [name for name, value in given.items() if value is not None]
        if set_:
            raise ConfigError(f"{', '.join(set_)} given with --depth-filter off (no filter runs); drop "
                              f"{'it' if len(set_) == 1 else 'them'} or pick a preset ({', '.join(FILTER_PRESETS)})")
        return {"depth_filter": "none"}
    if preset not in FILTER_PRESETS:
        raise ConfigError(f"--depth-filter {preset!r}: expected one of {', '.join(FILTER_CHOICES)}")
    base = FILTER_PRESETS[preset]
    k = base.kernel if kernel is None else int(kernel)
    if k < 3 or k % 2 == 0:
        raise ConfigError(f"--filter-kernel {k}: expected an odd number of pixels >= 3")
    s = base.sigma if sigma is None else float(sigma)
    sp = base.spatial_sigma if spatial_sigma is None else float(spatial_sigma)
    for name, value in (("--filter-sigma", s), ("--filter-spatial-sigma", sp)):
        if not value > 0:
            raise ConfigError(f"{name} {value}: expected a value > 0")
    return {"depth_filter": "bilateral", "filter_kernel": k, "filter_sigma": s, "filter_spatial_sigma": sp}


def describe_filter(fields: dict[str, object]) -> str:
    """The summary's words for `filter_settings` output."""
    if fields["depth_filter"] == "none":
        return "off (depth integrated as measured)"
    return (f"bilateral in inverse depth, kernel {fields['filter_kernel']} px, sigma {fields['filter_sigma']:g} 1/m, "
            f"spatial sigma {fields['filter_spatial_sigma']:g} px")
