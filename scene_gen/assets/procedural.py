"""Procedural mesh generators for TO-Scene tabletop classes: the public API.

The registry lives in `scene_gen.assets.registry`, shape helpers in `scene_gen.assets.shapes`,
and the generators themselves in `scene_gen.assets.generators` (one module per group of
classes; importing a module registers its generators). Conventions of every generated mesh:
metres, z up, canonical upright pose, lowest point at z = 0, axis-aligned box centred at
x = y = 0, watertight with outward winding, randomness only from the `rng` passed in.
"""

from scene_gen.assets.registry import GeneratorFn, generate_mesh, generator_names, register_generator
from scene_gen.assets.shapes import SIZE_CLIP_HI, SIZE_CLIP_LO, SIZE_SD

__all__ = [
    "GeneratorFn",
    "SIZE_CLIP_HI",
    "SIZE_CLIP_LO",
    "SIZE_SD",
    "generate_mesh",
    "generator_names",
    "register_generator",
]
