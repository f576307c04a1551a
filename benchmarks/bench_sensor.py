"""Sensor simulation speed: ms per 848x480 frame for each renderer and for the noise models.

    python benchmarks/bench_sensor.py [--views 8] [--triangles 100000]

The scene is a composed (unsettled) crowd table whose object meshes are subdivided until the scene
holds about `--triangles` triangles (the issue's reference size). Prints the median over three passes through `--views`
orbit views: Open3D's cast_rays alone, the whole raycast renderer (ids, normals, shading; headlight,
then 2 sampled lights with shadow rays, then with checker-textured objects), pyrender
(if the `gl` extra and an EGL/OSMesa context are available), and each noise preset.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import trimesh

from scene_gen.dataset.config import resolve_generate_config
from scene_gen.scenes.compose import compose_scene
from scene_gen.sensor.camera_models import camera_model
from scene_gen.sensor.noise import noise_preset, noisy_depth, view_rng
from scene_gen.sensor.raycast import RaycastRenderer
from scene_gen.sensor.trajectory import OrbitScan
from toolkit.contracts import MeshAsset, Scene, SceneElement
from toolkit.errors import MissingExtraError
from toolkit.seeding import make_rng


def dense_scene(target_triangles: int, seed: int = 0) -> Scene:
    cfg = resolve_generate_config("crowd")
    scene = compose_scene("bench", seed, cfg.scene).scene
    objects = list(scene.objects)
    total = lambda: sum(len(e.asset.faces) for e in scene.background) + sum(len(o.asset.faces) for o in objects)  # noqa: E731
    while total() < target_triangles:
        i = int(np.argmin([len(o.asset.faces) for o in objects]))
        o = objects[i]
        v, f = trimesh.remesh.subdivide(o.asset.vertices, o.asset.faces)
        colors = np.tile(o.asset.vertex_colors[:1], (len(v), 1))
        objects[i] = SceneElement(o.instance_id, MeshAsset(o.asset.name, o.asset.class_id, v, f, colors), o.T_world_from_object)
    return Scene(scene.scene_id, scene.seed, tuple(objects), scene.background, scene.table_top_height, scene.table_top_size,
                 scene.table_top_shape)


def textured_scene(scene: Scene) -> Scene:
    """`scene` with every object wrapped in a 64x64 checker texture (planar UVs from x, y): the texture path's cost."""
    from dataclasses import replace

    from toolkit.contracts import Texture

    r, c = np.mgrid[:64, :64]
    image = np.where(((r // 8 + c // 8) % 2 == 0)[..., None], np.uint8([200, 60, 60]), np.uint8([60, 60, 200])).astype(np.uint8)
    objects = tuple(SceneElement(o.instance_id, replace(o.asset, texture=Texture(o.asset.vertices[:, :2] * 10.0, image)),
                                 o.T_world_from_object) for o in scene.objects)
    return replace(scene, objects=objects)


def timed(fn, items, passes: int = 3) -> float:
    """Median ms per call over `passes` passes through `items` (the median resists the spikes of a shared machine)."""
    fn(items[0])  # warm-up (caches, GL context, compiled kernels)
    times = []
    for _ in range(passes):
        for x in items:
            t = time.perf_counter()
            fn(x)
            times.append(time.perf_counter() - t)
    return float(np.median(times)) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=8)
    ap.add_argument("--triangles", type=int, default=100_000)
    args = ap.parse_args()
    sensor = camera_model("d435i_848x480")
    scene = dense_scene(args.triangles)
    cams = OrbitScan(args.views, (0.4, 1.0), (35.0, 65.0)).cameras(make_rng(0, "bench"), sensor.depth,
                                                                     scene.table_top_height, scene.table_top_size)
    rc = RaycastRenderer(scene)
    n_tri = int(rc.geometry.face_offset[-1])
    print(f"{os.cpu_count()} CPUs; {sensor.depth.width}x{sensor.depth.height}; scene of {n_tri:,} triangles; {args.views} views")
    import open3d as o3d

    rays = []
    for c in cams:
        u, v = np.meshgrid((np.arange(848) - sensor.depth.cx) / sensor.depth.fx, (np.arange(480) - sensor.depth.cy) / sensor.depth.fy)
        d = np.stack([u, v, np.ones_like(u)], -1)
        r = np.concatenate([np.broadcast_to(c.T_world_from_camera[:3, 3], (480, 848, 3)),
                            d @ c.T_world_from_camera[:3, :3].T], -1).reshape(-1, 6).astype(np.float32)
        rays.append(o3d.core.Tensor(r))
    print(f"  {'open3d cast_rays alone':<34} {timed(rc._rs.cast_rays, rays):8.1f} ms/frame")
    print(f"  {'raycast renderer (all outputs)':<34} {timed(rc.render, cams):8.1f} ms/frame")
    from dataclasses import replace

    from scene_gen.sensor.lighting import sample_lights

    lights, ambient = sample_lights(make_rng(0, "lights"), scene.table_top_height, scene.table_top_size, (2, 2))
    lit = RaycastRenderer(replace(scene, lights=lights, ambient=ambient))
    print(f"  {'raycast, 2 lights + shadows':<34} {timed(lit.render, cams):8.1f} ms/frame")
    textured = RaycastRenderer(textured_scene(scene))
    print(f"  {'raycast, textured objects':<34} {timed(textured.render, cams):8.1f} ms/frame")
    try:
        from scene_gen.sensor.gl import PyrenderRenderer

        gl = PyrenderRenderer(scene)
        print(f"  {'pyrender renderer (2 passes)':<34} {timed(gl.render, cams):8.1f} ms/frame")
    except (MissingExtraError, ImportError, RuntimeError) as exc:
        print(f"  {'pyrender renderer':<34} unavailable ({type(exc).__name__}: {exc})")
    views = [rc.render(c) for c in cams]
    for preset in ("d435i", "kinect_v1", "ideal"):
        cfg = noise_preset(preset)
        model = camera_model("kinect_v1") if preset == "kinect_v1" else sensor
        ms = timed(lambda v, cfg=cfg, model=model: noisy_depth(v, model, cfg, view_rng(0, 0)), views)
        print(f"  {'noise ' + preset:<34} {ms:8.1f} ms/frame")


if __name__ == "__main__":
    main()
