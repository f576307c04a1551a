"""The depth-quality report of a noise model: Intel's metrics on flat walls and a box-on-table target.

`sensor_report(...)` renders a fronto-parallel wall at each distance and the box target, applies the
noise model to `frames` frames of each (each frame its own generator), and returns plain data:
per-distance metrics (mean over frames) beside Intel's formula, the log-log slope of RMS against
distance, and the stereo-shadow band widths beside the box against f*B*(1/z_fg - 1/z_bg).
`write_report` writes `sensor_report.json` and `rms_vs_distance.png` atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from scene_gen.sensor.camera_models import DepthCameraModel, camera_model
from scene_gen.sensor.noise import DepthNoiseConfig, describe, noisy_depth
from scene_gen.sensor.quality import box_target, depth_quality, shadow_band_width, target_camera, wall_target
from scene_gen.sensor.raycast import RaycastRenderer
from toolkit.io import atomic_path, write_json_atomic
from toolkit.seeding import make_rng

DISTANCES = (0.3, 0.5, 0.8, 1.0, 1.5, 2.0)
BOX_CASES = ((0.5, 0.8), (0.4, 1.2), (0.7, 1.0))


def sensor_report(noise: DepthNoiseConfig, sensor: DepthCameraModel, distances=DISTANCES, frames: int = 3,
                  seed: int = 0, roi: float = 0.4) -> dict[str, Any]:
    cam = target_camera(sensor.depth)
    rows = []
    for z in distances:
        clean = RaycastRenderer(wall_target(z)).render(cam)
        qs = [depth_quality(noisy_depth(clean, sensor, noise, make_rng(seed, "wall", float(z), f)), clean, sensor,
                            noise.subpixel, roi).as_dict() for f in range(frames)]
        row = {k: float(np.mean([q[k] for q in qs])) for k in qs[0]}
        row["distance"] = float(z)
        row["rms_ratio"] = row["plane_fit_rms_mm"] / row["theoretical_rms_mm"] if row["theoretical_rms_mm"] > 0 else None
        rows.append(row)
    ok = [r for r in rows if r["plane_fit_rms_mm"] > 0]
    slope = float(np.polyfit(np.log([r["distance"] for r in ok]), np.log([r["plane_fit_rms_mm"] for r in ok]), 1)[0]) if len(ok) >= 2 else None
    shadows = []
    for z_fg, z_bg in BOX_CASES:
        clean = RaycastRenderer(box_target(z_fg, z_bg)).render(cam)
        widths = [shadow_band_width(noisy_depth(clean, sensor, noise, make_rng(seed, "box", z_fg, z_bg, f)), clean)
                  for f in range(frames)]
        shadows.append({
            "z_fg": z_fg, "z_bg": z_bg,
            "predicted_px": float(sensor.depth.fx * sensor.baseline * (1.0 / z_fg - 1.0 / z_bg)),
            "left_px": float(np.mean([w[0] for w in widths])), "right_px": float(np.mean([w[1] for w in widths])),
        })
    return {
        "format": "tabletop.sensor_report", "version": 1,
        "camera": {"name": sensor.name, "width": sensor.depth.width, "height": sensor.depth.height,
                   "fx": sensor.depth.fx, "baseline": sensor.baseline, "min_depth": sensor.min_depth},
        "noise": describe(noise), "frames": frames, "seed": seed, "roi": roi,
        "walls": rows, "loglog_slope": slope, "shadows": shadows,
    }


def plot_report(report: dict[str, Any], path: Path) -> Path:
    """PNG: plane-fit RMS against distance (log-log) beside z^2 * subpixel / (f * B)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    z = np.array([r["distance"] for r in report["walls"]])
    fig, ax = plt.subplots(figsize=(6, 4.2), dpi=110)
    zz = np.geomspace(z.min(), z.max(), 100)
    cam, sub = report["camera"], report["noise"]["subpixel"]
    ax.loglog(zz, zz**2 * sub / (cam["fx"] * cam["baseline"]) * 1e3, "k--", label=f"z² · {sub} / (f·B)")
    ax.loglog(z, [r["plane_fit_rms_mm"] for r in report["walls"]], "o-", color="tab:blue", label="simulated plane-fit RMS")
    ax.set_xlabel("distance z (m)")
    ax.set_ylabel("RMS (mm)")
    slope = report["loglog_slope"]
    ax.set_title(f"{cam['name']}, noise preset {report['noise']['preset']}" + (f" (slope {slope:.2f})" if slope else ""))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


def write_report(report: dict[str, Any], out_dir: Path) -> tuple[Path, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_json_atomic(out_dir / "sensor_report.json", report), plot_report(report, out_dir / "rms_vs_distance.png")


def format_report(report: dict[str, Any]) -> str:
    lines = [f"camera {report['camera']['name']}  noise preset {report['noise']['preset']}  "
             f"({report['frames']} frames per target, ROI {report['roi']:.0%})",
             f"{'z (m)':>6} {'RMS (mm)':>9} {'formula':>8} {'ratio':>6} {'subpx':>6} {'fill %':>7} {'z-acc %':>8}"]
    for r in report["walls"]:
        ratio = f"{r['rms_ratio']:.3f}" if r["rms_ratio"] is not None else "-"
        lines.append(f"{r['distance']:6.2f} {r['plane_fit_rms_mm']:9.3f} {r['theoretical_rms_mm']:8.3f} {ratio:>6} "
                     f"{r['subpixel_rms_px']:6.3f} {r['fill_rate']:7.2f} {r['z_accuracy_pct']:8.3f}")
    if report["loglog_slope"] is not None:
        lines.append(f"log-log slope of RMS against z: {report['loglog_slope']:.3f}")
    for s in report["shadows"]:
        lines.append(f"shadow beside a box at {s['z_fg']} m before {s['z_bg']} m: left {s['left_px']:.1f} px, "
                     f"right {s['right_px']:.1f} px, predicted {s['predicted_px']:.1f} px (left)")
    return "\n".join(lines)


def report_for(preset: str, camera: str, overrides: tuple[str, ...] = (), **kwargs) -> dict[str, Any]:
    """The report of a named noise preset (with `key=value` overrides of its fields) on a named camera."""
    from scene_gen.sensor.noise import expand_noise_preset
    from toolkit.config import config_from_dict, merge_overrides

    data = expand_noise_preset(merge_overrides({"preset": preset}, overrides))
    return sensor_report(config_from_dict(DepthNoiseConfig, data, prefix="noise."), camera_model(camera), **kwargs)
