"""What a mesh library ships beside a visual mesh: convex collision pieces, an MJCF/URDF with mass and
friction, a licence file.

Real libraries (YCB converted for MuJoCo, MuJoCo Menagerie-style object folders, scanned-object sets)
lay an object out as

    025_mug/textured.obj (+ .mtl + texture .png)    the visual mesh
    025_mug/textured_coacd_0.stl ... _coacd_N.stl    its convex collision pieces (or model_collision_K.obj)
    025_mug/model.xml (MJCF) or 025_mug.urdf         mass (inertial or geom mass), friction
    LICENSE / license.txt (object folder or root)    the licence

`is_collision_piece` tells such pieces from visual meshes; `ObjectExtras.find` collects them for one
visual mesh.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

#: File stems of collision pieces: "textured_coacd_3", "model_collision_0", "mug_convex_2", "collision".
_PIECE = re.compile(r"(?:^|[_\-.])(?:coacd|collision|convex|vhacd|col)(?:[_\-.]?\d+)?$", re.IGNORECASE)
_LICENSE_NAMES = ("LICENSE", "LICENSE.txt", "LICENSE.md", "license.txt", "license", "COPYING")


def is_collision_piece(path: Path) -> bool:
    """True for files named like collision pieces (`*_coacd_*`, `*_collision_*`, `*_convex_*`, ...)."""
    return bool(_PIECE.search(path.stem))


@dataclass(frozen=True)
class PhysicsFile:
    """Mass (kg) and sliding friction read from an MJCF or URDF file (None where the file gives none),
    and the mesh files its model names as visual and as collision geometry."""

    path: Path
    mass: float | None
    friction: float | None
    visual_files: tuple[Path, ...] = ()
    collision_files: tuple[Path, ...] = ()


def _floats(text: str | None) -> list[float]:
    try:
        return [float(x) for x in (text or "").split()]
    except ValueError:
        return []


def read_mjcf(path: Path) -> PhysicsFile | None:
    """Mass = sum of <inertial mass>, else of <geom mass>; friction = first geom's first friction value."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    if root.tag != "mujoco":
        return None
    compiler = root.find("compiler")
    meshdir = path.parent / (compiler.get("meshdir", "") if compiler is not None else "")
    meshes = {}
    for m in root.iter("mesh"):
        if m.get("file"):
            f = meshdir / m.get("file")
            meshes[m.get("name") or Path(m.get("file")).stem] = f
    inertial = [v for el in root.iter("inertial") for v in _floats(el.get("mass"))[:1]]
    geom_mass = [v for el in root.iter("geom") for v in _floats(el.get("mass"))[:1]]
    mass = sum(inertial) if inertial else (sum(geom_mass) if geom_mass else None)
    friction, visual, collision = None, [], []
    for g in root.iter("geom"):
        f = meshes.get(g.get("mesh", ""))
        cls = (g.get("class") or "").lower()
        is_visual = "visual" in cls or (g.get("contype") == "0" and g.get("conaffinity") == "0") or g.get("group") in ("1", "2")
        if f is not None:
            (visual if is_visual else collision).append(f)
        if friction is None and not is_visual and _floats(g.get("friction")):
            friction = _floats(g.get("friction"))[0]
    if friction is None:
        for el in root.iter("default"):
            for g in el.iter("geom"):
                if _floats(g.get("friction")):
                    friction = _floats(g.get("friction"))[0]
                    break
    # a model with one mesh geom uses it for both
    if not visual and len(collision) == 1:
        visual = list(collision)
    return PhysicsFile(path, mass if mass and mass > 0 else None, friction if friction and friction > 0 else None,
                       tuple(visual), tuple(c for c in collision if c not in visual))


def read_urdf(path: Path) -> PhysicsFile | None:
    """Mass = sum of <inertial><mass value>; URDF has no standard friction."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    if root.tag != "robot":
        return None
    masses = [v for el in root.iter("mass") for v in _floats(el.get("value"))[:1]]
    visual = [path.parent / m.get("filename") for v in root.iter("visual") for m in v.iter("mesh") if m.get("filename")]
    collision = [path.parent / m.get("filename") for c in root.iter("collision") for m in c.iter("mesh") if m.get("filename")]
    mass = sum(masses) if masses else None
    return PhysicsFile(path, mass if mass and mass > 0 else None, None, tuple(visual), tuple(collision))


def physics_files(folder: Path) -> list[PhysicsFile]:
    """Every readable MJCF (*.xml) and URDF (*.urdf) file directly in `folder`."""
    out = []
    for p in sorted(folder.glob("*.xml")):
        if (r := read_mjcf(p)) is not None:
            out.append(r)
    for p in sorted(folder.glob("*.urdf")):
        if (r := read_urdf(p)) is not None:
            out.append(r)
    return out


def license_text(*folders: Path) -> str | None:
    """The first non-empty line of the first licence file in `folders` (searched in order)."""
    for folder in folders:
        for name in _LICENSE_NAMES:
            p = folder / name
            if p.is_file():
                try:
                    lines = [ln.strip() for ln in p.read_text(errors="replace").splitlines() if ln.strip()]
                except OSError:
                    continue
                if lines:
                    return lines[0][:200]
    return None


@dataclass(frozen=True)
class ObjectExtras:
    """What ships with one visual mesh: its collision pieces, the physics file that names them (if any)."""

    pieces: tuple[Path, ...]
    physics: PhysicsFile | None

    @classmethod
    def find(cls, visual: Path, pieces_in_folder: list[Path]) -> ObjectExtras:
        """Pieces: those the folder's MJCF/URDF names as collision geometry, else the folder's collision-piece
        files whose stem starts with the visual mesh's stem (or all of them when none does)."""
        phys = physics_files(visual.parent)
        chosen = None
        for f in phys:
            if any(v.resolve() == visual.resolve() for v in f.visual_files):
                chosen = f
                break
        if chosen is None and phys:
            chosen = phys[0]
        if chosen is not None and chosen.collision_files:
            pieces = tuple(p for p in chosen.collision_files if p.is_file())
        else:
            own = [p for p in pieces_in_folder if p.stem.lower().startswith(visual.stem.lower())]
            pieces = tuple(sorted(own or pieces_in_folder))
        return cls(pieces, chosen)
