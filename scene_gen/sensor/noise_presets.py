"""Named depth-noise presets: overrides of `scene_gen.sensor.noise.NoiseSettings` fields.

Plain data (no numba, no numpy), so the `tabletop` argument parsers can list the names without loading the
noise kernels.
"""

from __future__ import annotations

from typing import Any

NOISE_PRESETS: dict[str, dict[str, Any]] = {
    # the clean rendering, recorded through the same path (no dropout, no quantisation)
    "ideal": dict(family="none", subpixel=0.0, correlated_share=0.0, disparity_step=0.0, lateral_sigma=0.0,
                  stereo_shadow=False, max_depth=100.0, grazing_deg=(90.0, 90.0), edge_jump=0.0, edge_dropout=0.0,
                  dark_luminance=0.0, dark_dropout=0.0, specular_dropout=0.0, transparent_dropout=0.0,
                  random_dropout=0.0, depth_unit=0.0),
    "d435i": {},
    "kinect_v1": dict(family="kinect_v1", disparity_step=1.0 / 8.0, correlated_share=0.0, min_depth=0.45,
                      max_depth=4.0, grazing_deg=(75.0, 85.0), depth_unit=0.001),
}
