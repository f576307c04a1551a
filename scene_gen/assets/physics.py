"""Physical properties of assets: mass from volume and a per-class density, inertia, friction.

Densities are *effective* densities of the closed mesh volume (kg/m^3). For a solid model of a
hollow thing (a printer, a laptop) they are well below the material's density. For a model with
real walls (a mug, a bowl) they are the wall material's density. They aim at realistic masses: a
350 g mug, a 1-2 kg laptop, a 0.5 kg book.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from scene_gen.assets.memo import ContentMemo, mesh_key
from toolkit.errors import ContractError

# (effective density kg/m^3, sliding friction coefficient) per class name
_CLASS_PHYSICS: dict[str, tuple[float, float]] = {
    "bag": (150, 0.8), "bottle": (900, 0.5), "bowl": (2300, 0.6), "camera": (700, 0.7), "can": (1000, 0.45),
    "cap": (120, 0.9), "clock": (500, 0.6), "keyboard": (700, 0.7), "display": (450, 0.6),
    "earphone": (500, 0.8), "jar": (1000, 0.5), "knife": (7800, 0.4), "lamp": (600, 0.6),
    "laptop": (650, 0.6), "microphone": (900, 0.7), "microwave": (230, 0.6), "mug": (2300, 0.6),
    "printer": (300, 0.6), "remote_control": (600, 0.8), "phone": (1500, 0.6), "alarm": (500, 0.6),
    "book": (700, 0.6), "cake": (450, 0.9), "calculator": (700, 0.7), "candle": (900, 0.6),
    "charger": (1200, 0.6), "chessboard": (600, 0.5), "coffee_machine": (250, 0.6), "comb": (1100, 0.5),
    "cutting_board": (700, 0.6), "dishes": (2300, 0.5), "doll": (300, 0.9), "eraser": (1300, 1.0),
    "eye_glasses": (1100, 0.5), "file_box": (700, 0.6), "fork": (7800, 0.4), "fruit": (850, 0.7),
    "globe": (150, 0.6), "hat": (100, 0.9), "mirror": (1500, 0.5), "notebook": (650, 0.6),
    "pencil": (700, 0.5), "plant": (600, 0.7), "plate": (2300, 0.5), "radio": (500, 0.6),
    "ruler": (1200, 0.5), "saucepan": (2700, 0.5), "spoon": (7800, 0.4), "tea_pot": (1500, 0.6),
    "toaster": (350, 0.6), "vase": (1500, 0.5), "vegetables": (700, 0.7),
}
DEFAULT_PHYSICS = (600.0, 0.6)


@dataclass(frozen=True)
class PhysicalProperties:
    """Rigid-body properties in the asset's canonical frame.

    Attributes:
        mass: kg.  center_of_mass: (3,) metres.  inertia: (3, 3) kg m^2 about the centre of mass.
        friction: sliding friction coefficient.  density: the effective density used (kg/m^3).
    """

    mass: float
    center_of_mass: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    friction: float
    density: float


def class_physics(class_name: str) -> tuple[float, float]:
    """(effective density kg/m^3, friction) of a class; classes not listed get DEFAULT_PHYSICS."""
    return _CLASS_PHYSICS.get(class_name, DEFAULT_PHYSICS)


def physical_properties(vertices: np.ndarray, faces: np.ndarray, density: float, friction: float) -> PhysicalProperties:
    """Mass, centre of mass and inertia of a closed mesh of uniform `density`.

    The mesh must enclose a positive volume (watertight once coincident vertices, e.g. duplicated along
    texture seams, are merged; outward winding). ContractError otherwise.
    """
    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False)
    if not mesh.is_watertight:  # vertices duplicated along texture seams still close the surface
        mesh.merge_vertices(merge_tex=True, merge_norm=True)
    if not mesh.is_watertight or not mesh.volume > 0:
        raise ContractError("physical properties need a watertight mesh with positive volume (outward winding)")
    mesh.density = float(density)
    props = mesh.mass_properties
    inertia = np.asarray(props["inertia"], np.float64)
    return PhysicalProperties(
        mass=float(props["mass"]),
        center_of_mass=tuple(float(x) for x in props["center_mass"]),
        inertia=tuple(tuple(float(x) for x in row) for row in inertia),
        friction=float(friction),
        density=float(density),
    )


_PROPERTIES = ContentMemo(1024)


def physical_properties_or_hull(vertices: np.ndarray, faces: np.ndarray, density: float,
                                friction: float) -> tuple[PhysicalProperties, bool]:
    """`physical_properties`, or those of the convex hull when the mesh encloses no volume (an open
    mesh). Returns (properties, whether the hull was used); memoised by mesh content within the process."""
    key = (mesh_key(vertices, faces), float(density), float(friction))
    return _PROPERTIES.get(key, lambda: _physical_properties_or_hull(vertices, faces, density, friction))


def _physical_properties_or_hull(vertices: np.ndarray, faces: np.ndarray, density: float,
                                 friction: float) -> tuple[PhysicalProperties, bool]:
    try:
        return physical_properties(vertices, faces, density, friction), False
    except ContractError:
        hull = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces), process=False).convex_hull
        return physical_properties(hull.vertices, hull.faces, density, friction), True


def asset_physical_properties(asset, class_name: str) -> tuple[PhysicalProperties, bool]:
    """Rigid-body properties of a MeshAsset: its own `mass` and `friction` where it carries them (a library
    asset whose MJCF/URDF gave them), else the class density and friction; the mass distribution (centre
    of mass, inertia shape) is that of the mesh (or its hull when open) at uniform density.
    Returns (properties, whether the hull was used)."""
    density, friction = class_physics(class_name)
    if asset.friction is not None:
        friction = asset.friction
    props, from_hull = physical_properties_or_hull(asset.vertices, asset.faces, density, friction)
    if asset.mass is not None and props.mass > 0:
        k = asset.mass / props.mass  # inertia is linear in density
        props = PhysicalProperties(mass=float(asset.mass), center_of_mass=props.center_of_mass,
                                   inertia=tuple(tuple(x * k for x in row) for row in props.inertia),
                                   friction=props.friction, density=props.density * k)
    return props, from_hull
