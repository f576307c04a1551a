"""`tabletop export SCENE --format usd|mjcf|glb --out PATH`."""

from __future__ import annotations

import argparse

from toolkit.progress import quietable


def _run_export(args: argparse.Namespace) -> int:
    from scene_gen.assets.collision import preset as decomposition_preset
    from scene_gen.export._common import check_output_file, read_scene
    from scene_gen.export.dispatch import export_scene, resolve_format

    fmt = resolve_format(args.out, args.format)  # every check runs before the scene is read or written
    if fmt == "mjcf":
        from scene_gen.export.mjcf import check_mjcf_name

        check_mjcf_name(args.out)
    decomposition_preset(args.preset)
    check_output_file(args.out)
    scene = read_scene(args.scene)
    path = export_scene(scene, args.out, fmt, cache=args.cache, preset=args.preset)
    print(f"wrote {path}")
    return 0


def register_export(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export",
        help="export a scene to USD (Isaac Sim), MJCF (MuJoCo) or GLB",
        description="Export a saved scene (a Scene .npz, or a dataset sidecar folder holding scene.npz) to "
        "USD (.usda text / .usdc binary, with semantics and physics), MJCF (XML plus <stem>_assets/ meshes, "
        "CoACD collision hulls) or GLB (world-frame meshes, z up).",
    )
    p.add_argument("scene", metavar="SCENE", help="scene .npz file or dataset sidecar folder")
    p.add_argument("--out", required=True, metavar="PATH", help="output file (.usda/.usdc/.usd, .xml, .glb)")
    p.add_argument("--format", choices=("usd", "mjcf", "glb"), default=None,
                   help="output format (default: from the suffix of --out)")
    p.add_argument("--preset", default="fast", help="MJCF: CoACD quality preset fast|default|fine (default fast)")
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="MJCF: convex decomposition cache root (default $TABLETOP_CACHE/coacd)")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    p.set_defaults(func=quietable(_run_export))
