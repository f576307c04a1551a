"""`tabletop sensor-report --preset d435i --out DIR [--json]`: the depth-quality report of a noise model."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from toolkit.progress import quietable


def _run(args: argparse.Namespace) -> int:
    from scene_gen.sensor.report import format_report, report_for, write_report
    from toolkit.io import ensure_writable_dir

    out = ensure_writable_dir(args.out)
    distances = tuple(float(z) for z in args.distances.split(",")) if args.distances else None
    kwargs = {"frames": args.frames, "seed": args.seed, "roi": args.roi}
    if distances:
        kwargs["distances"] = distances
    report = report_for(args.preset, args.camera, tuple(args.overrides), **kwargs)
    json_path, png_path = write_report(report, Path(out))
    if args.json:
        print(json.dumps(report, indent=2, sort_keys=True))
    else:
        print(format_report(report))
        print(f"wrote {json_path} and {png_path}")
    return 0


def register_sensor_report(sub: argparse._SubParsersAction) -> None:
    from scene_gen.sensor.camera_models import CAMERA_MODELS
    from scene_gen.sensor.noise_presets import NOISE_PRESETS

    p = sub.add_parser(
        "sensor-report",
        help="depth-quality report of a depth-noise model (plane-fit RMS, subpixel, fill rate, z-accuracy)",
        description="Render flat walls at 0.3-2.0 m and a box-on-table target, apply the noise model, and compute "
        "Intel's depth-quality metrics; writes sensor_report.json and rms_vs_distance.png (RMS against distance "
        "beside z^2 * subpixel / (f * B)). Noise fields can be overridden: subpixel=0.1 depth_unit=0.001.",
    )
    p.add_argument("--preset", default="d435i", choices=tuple(NOISE_PRESETS), help="noise preset (default d435i)")
    p.add_argument("--camera", default="d435i_848x480", choices=tuple(CAMERA_MODELS), help="camera model")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--json", action="store_true", help="print the report as JSON instead of a table")
    p.add_argument("--frames", type=int, default=3, help="noisy frames per target (default 3)")
    p.add_argument("--distances", default=None, metavar="Z,Z,...", help="wall distances in metres (default 0.3,...,2.0)")
    p.add_argument("--roi", type=float, default=0.4, help="central region of interest, share of width and height")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="noise fields to override")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors (the files are still written)")
    p.set_defaults(func=quietable(_run))
