"""Scene -> binary glTF (.glb) with one node per element."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from scene_gen.export._common import check_output_file, node_name
from toolkit.contracts import Scene
from toolkit.io import write_bytes_atomic
from toolkit.taxonomy import class_name


def glb_bytes(scene: Scene) -> bytes:
    """The GLB of `scene` (see `export_glb`)."""
    import trimesh

    tm_scene = trimesh.Scene()
    tm_scene.metadata = {"scene_id": scene.scene_id, "seed": int(scene.seed), "up_axis": "z", "units": "m"}
    for index, element in enumerate(scene.elements):
        colors = element.asset.vertex_colors
        texture = element.asset.texture
        if texture is not None:
            from PIL import Image

            material = trimesh.visual.material.PBRMaterial(baseColorTexture=Image.fromarray(texture.image),
                                                           metallicFactor=0.0, roughnessFactor=1.0)
            visual = trimesh.visual.TextureVisuals(uv=texture.uv.astype(np.float64), material=material)
            mesh = trimesh.Trimesh(element.world_vertices(), element.asset.faces, process=False, visual=visual)
        else:
            rgba = np.concatenate([colors, np.full((len(colors), 1), 255, np.uint8)], axis=1)
            mesh = trimesh.Trimesh(element.world_vertices(), element.asset.faces, process=False, vertex_colors=rgba)
        mesh.metadata = {"element_index": index, "instance_id": element.instance_id,
                         "class_id": element.class_id, "class_name": class_name(element.class_id),
                         "asset_name": element.asset.name}
        name = node_name(index, element)
        tm_scene.add_geometry(mesh, geom_name=name, node_name=name)
    return tm_scene.export(file_type="glb")


def export_glb(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """Write `scene` as a GLB: the same file `tabletop generate` writes as `gt_meshes.glb`.

    Frame: world coordinates, z up, metres. The axes are NOT converted to glTF's y-up convention, so a
    glTF viewer shows the scene lying on its side; trimesh and the toolkit read it back unchanged.
    One node (and mesh) per element, in `scene.elements` order (background first, then objects), named
    `e<index>_inst<instance>_cls<class id>`, with identity transforms, the vertices already in world
    coordinates, and per-vertex RGBA colours, or for a textured asset its image as the PBR base-colour
    texture (PNG inside the GLB) with TEXCOORD_0 (glTF v-down UVs, flipped from the asset v-up).
    Each mesh glTF `extras` hold element_index,
    instance_id, class_id, class_name and asset_name; the scene's `extras` hold scene_id and seed.
    """
    path = check_output_file(path)
    return write_bytes_atomic(path, glb_bytes(scene))
