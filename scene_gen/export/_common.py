"""Helpers shared by the scene exporters: element names and labels, physics, scene input, output checks."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toolkit.contracts import Scene, SceneElement, load
from toolkit.errors import OutputError
from toolkit.io import ensure_writable_dir
from toolkit.taxonomy import class_name

_NODE_RE = re.compile(r"^e(\d+)_inst(\d+)_cls(\d+)$")


def node_name(index: int, element: SceneElement) -> str:
    """`e<index>_inst<instance>_cls<class id>`: the GLB node (and USD prim) name of `scene.elements[index]`
    (also the node names of the `gt_meshes.glb` that `tabletop generate` writes)."""
    return f"e{index:03d}_inst{element.instance_id}_cls{element.class_id}"


def parse_node_name(name: str) -> tuple[int, int, int] | None:
    """(element index, instance id, class id) of a name made by `node_name`, or None."""
    m = _NODE_RE.match(name)
    return (int(m.group(1)), int(m.group(2)), int(m.group(3))) if m else None


def safe_class_name(class_id: int) -> str:
    """The class name with anything outside [A-Za-z0-9_] replaced by '_' (for MJCF / USD names)."""
    return re.sub(r"[^A-Za-z0-9_]", "_", class_name(class_id))


def is_object(element: SceneElement) -> bool:
    return element.instance_id >= 1


@dataclass(frozen=True)
class RigidProperties:
    """Rigid-body properties of an element in its object frame (see `scene_gen.assets.physics`).

    Attributes:
        mass: kg.  com: (3,) metres, object frame.  inertia: (3, 3) kg m^2 about the COM, object axes.
        density: kg/m^3 used.  friction: sliding friction.  from_hull: True when the mesh was not
        watertight and the properties come from its convex hull instead.
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    density: float
    friction: float
    from_hull: bool = False


def rigid_properties(element: SceneElement) -> RigidProperties:
    """Mass, COM and inertia: the asset's own mass and friction if it has them, else the class density
    (`asset_physical_properties`).

    A mesh that is not watertight gets the properties of its convex hull (an upper bound on the mass).
    """
    from scene_gen.assets.physics import asset_physical_properties

    props, from_hull = asset_physical_properties(element.asset, class_name(element.class_id))
    return RigidProperties(mass=props.mass, com=np.asarray(props.center_of_mass, np.float64),
                           inertia=np.asarray(props.inertia, np.float64), density=props.density,
                           friction=props.friction, from_hull=from_hull)


def read_scene(path: str | os.PathLike[str]) -> Scene:
    """A Scene from any scene reference (`scene_gen.dataset.scene_ref`): DIR/idN, a sidecar folder, its
    scene.npz, a saved Scene .npz, or a generated dataset's TO-Scene cloud that has a sidecar.

    FormatError (naming the path) when it does not exist or does not hold a scene.
    """
    from scene_gen.dataset.scene_ref import resolve_scene_ref

    return load(Scene, resolve_scene_ref(path).require_scene("export"))


def check_output_file(path: str | os.PathLike[str]) -> Path:
    """Prove `path` can be written as a file (its folder is created if needed); OutputError otherwise."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"output path {path} is a folder; expected a file name")
    ensure_writable_dir(path.parent if str(path.parent) else Path("."))
    return path
