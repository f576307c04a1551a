"""Scene exporters: GLB (meshes + labels), MJCF (MuJoCo physics) and USD (Isaac Sim semantics + physics).

Every exporter writes world-frame geometry in the toolkit's conventions (metres, z up), one entry
per `scene.elements` item, atomically and byte-deterministically. Heavy dependencies (trimesh,
mujoco, pxr, coacd) are imported inside the functions that need them, so importing this package is cheap.
"""

from scene_gen.export._common import node_name, parse_node_name, read_scene
from scene_gen.export.dispatch import FORMATS, export_scene, infer_format
from scene_gen.export.glb import export_glb
from scene_gen.export.mjcf import export_mjcf
from scene_gen.export.usd import export_usd

__all__ = ["FORMATS", "export_glb", "export_mjcf", "export_scene", "export_usd", "infer_format", "node_name",
           "parse_node_name", "read_scene"]
