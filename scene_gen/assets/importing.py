"""Importing a mesh file as a MeshAsset: load, check, repair, normalise units and up axis, canonicalise.

Supported: OBJ, GLB/GLTF (textures are baked into vertex colours), STL, PLY, OFF. A file that cannot
become a usable asset raises `MeshRejected` with one line saying why. Callers that import many files
catch it, record the reason and go on.

Steps, in order:
1. Cheap header checks before loading (empty file; declared face count over `max_faces` for binary
   STL and PLY).
2. Load (scenes are flattened into one mesh in the file's frame, with textures baked).
3. Reject NaN/inf vertices, zero faces, meshes that collapse to nothing.
4. Repair: merge duplicate vertices, drop degenerate and duplicate faces, fix winding and normals,
   fill small holes.
5. Units (metres, cm, mm, inches, or automatic from the class size prior) and up axis (y-up -> z-up).
6. Optional rescale to the class size prior; then the canonical frame: lowest point at z = 0,
   box centred at x = y = 0.
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from toolkit.contracts import MeshAsset
from toolkit.errors import ToolkitError

SUPPORTED_SUFFIXES = (".obj", ".glb", ".gltf", ".stl", ".ply", ".off")
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
DEFAULT_MAX_FACES = 1_000_000


class MeshRejected(ToolkitError):
    """A mesh file that cannot be used; the message is one line naming the file and the reason."""


@dataclass(frozen=True)
class ImportSettings:
    """How to interpret and clean an imported mesh.

    Attributes:
        units: "m", "cm", "mm", "in", or "auto" (pick the scale that brings the mesh closest to the
            class size prior).
        up: "z" or "y" (the file's up axis; y-up files are rotated to z-up).
        rescale_to_prior: scale uniformly so the mesh's sorted extents best match the class prior.
        max_faces: refuse meshes with more faces than this.
        fill_holes: try to close small holes (repair).
    """

    units: str = "m"
    up: str = "z"
    rescale_to_prior: bool = False
    max_faces: int = DEFAULT_MAX_FACES
    fill_holes: bool = True

    def __post_init__(self) -> None:
        if self.units not in (*UNIT_SCALES, "auto"):
            raise ToolkitError(f"units must be one of {', '.join((*UNIT_SCALES, 'auto'))}, got {self.units!r}")
        if self.up not in ("z", "y"):
            raise ToolkitError(f"up must be 'z' or 'y', got {self.up!r}")


@dataclass(frozen=True)
class ImportReport:
    """What import did to one file."""

    scale: float
    repaired: tuple[str, ...]
    watertight: bool
    faces: int


def _declared_faces(path: Path) -> int | None:
    """Face count from a binary STL or PLY header without loading the file (None if unknown)."""
    suffix = path.suffix.lower()
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError as exc:
        raise MeshRejected(f"{path}: cannot read ({exc.strerror})") from exc
    if suffix == ".stl" and not head[:5].lower().startswith(b"solid") and len(head) >= 84:
        return struct.unpack("<I", head[80:84])[0]
    if suffix == ".ply" and head.startswith(b"ply"):
        for line in head.split(b"\n"):
            parts = line.split()
            if len(parts) == 3 and parts[0] == b"element" and parts[1] == b"face":
                try:
                    return int(parts[2])
                except ValueError:
                    return None
            if line.strip() == b"end_header":
                break
    return None


def _declared_textures(path: Path) -> int:
    """How many texture images a GLB/GLTF declares, or an OBJ's material library names (0 if none)."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".glb":
            data = path.read_bytes()
            if len(data) >= 20 and data[:4] == b"glTF":
                length = struct.unpack("<I", data[12:16])[0]
                return len(json.loads(data[20:20 + length]).get("images", []))
        elif suffix == ".gltf":
            return len(json.loads(path.read_text()).get("images", []))
        elif suffix == ".obj":
            names = re.findall(rb"^\s*mtllib\s+(.+?)\s*$", path.read_bytes(), flags=re.M)
            count = 0
            for name in names:
                mtl = path.parent / name.decode(errors="replace")
                if mtl.is_file():
                    count += len(re.findall(rb"^\s*map_Kd\s+", mtl.read_bytes(), flags=re.M))
            return count
    except (OSError, ValueError, UnicodeDecodeError):
        return 0
    return 0


def _texture_image(visual):
    material = getattr(visual, "material", None)
    for attr in ("image", "baseColorTexture"):
        img = getattr(material, attr, None)
        if img is not None:
            return img
    return None


def load_mesh_file(path: str | Path, max_faces: int = DEFAULT_MAX_FACES) -> trimesh.Trimesh:
    """Load any supported file as one Trimesh (vertex colours baked from textures). MeshRejected on failure."""
    path = Path(path)
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise MeshRejected(f"{path}: unsupported file type {path.suffix!r} (supported: {', '.join(SUPPORTED_SUFFIXES)})")
    if not path.is_file():
        raise MeshRejected(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise MeshRejected(f"{path}: empty file")
    declared = _declared_faces(path)
    if declared is not None and declared > max_faces:
        raise MeshRejected(f"{path}: {declared:,} faces, more than the limit of {max_faces:,}")
    try:
        loaded = trimesh.load(path, force="scene", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable input
        raise MeshRejected(f"{path}: not a readable mesh ({type(exc).__name__}: {str(exc)[:120]})") from exc
    geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)] if isinstance(loaded, trimesh.Scene) else []
    if not geoms:
        raise MeshRejected(f"{path}: no triangles in the file")
    declared = _declared_textures(path)
    for g in geoms:
        if g.visual.kind != "texture":
            continue
        if declared and _texture_image(g.visual) is None:
            raise MeshRejected(f"{path}: texture cannot be read (the file names {declared} image(s); none decoded)")
        try:
            g.visual = g.visual.to_color()  # sample the texture at the vertices' UVs
        except Exception as exc:
            raise MeshRejected(f"{path}: texture cannot be read ({type(exc).__name__}: {str(exc)[:120]})") from exc
    mesh = trimesh.util.concatenate(geoms) if len(geoms) > 1 else geoms[0]
    if len(mesh.faces) > max_faces:
        raise MeshRejected(f"{path}: {len(mesh.faces):,} faces, more than the limit of {max_faces:,}")
    return mesh


def _vertex_rgb(mesh: trimesh.Trimesh) -> np.ndarray | None:
    if mesh.visual.kind == "vertex":
        return np.asarray(mesh.visual.vertex_colors)[:, :3].astype(np.uint8)
    if mesh.visual.kind == "face":
        face_rgb = np.asarray(mesh.visual.face_colors)[:, :3].astype(np.float64)
        out = np.zeros((len(mesh.vertices), 3))
        count = np.zeros(len(mesh.vertices))
        for k in range(3):
            np.add.at(out, mesh.faces[:, k], face_rgb)
            np.add.at(count, mesh.faces[:, k], 1)
        return np.rint(out / np.maximum(count, 1)[:, None]).astype(np.uint8)
    return None


def repair(mesh: trimesh.Trimesh, fill_holes: bool = True) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """A cleaned copy of `mesh` and the names of the repairs that changed something."""
    done = []
    m = mesh.copy()
    n_v, n_f = len(m.vertices), len(m.faces)
    m.merge_vertices()
    if len(m.vertices) < n_v:
        done.append(f"merged {n_v - len(m.vertices)} duplicate vertices")
    keep = m.nondegenerate_faces(height=1e-12)
    if not keep.all():
        m.update_faces(keep)
        done.append(f"dropped {int((~keep).sum())} degenerate faces")
    unique = m.unique_faces()
    if not unique.all():
        m.update_faces(unique)
        done.append(f"dropped {int((~unique).sum())} duplicate faces")
    m.remove_unreferenced_vertices()
    was_consistent = m.is_winding_consistent
    trimesh.repair.fix_normals(m)
    if not was_consistent and m.is_winding_consistent:
        done.append("fixed winding")
    if fill_holes and not m.is_watertight:
        trimesh.repair.fill_holes(m)
        if m.is_watertight:
            done.append("filled holes")
    if len(m.faces) != n_f and not done:
        done.append("cleaned faces")
    return m, tuple(done)


def _scale_for_prior(extents: np.ndarray, prior: tuple[float, float, float]) -> float:
    """Uniform scale that best matches sorted extents (horizontal sorted, then height) to the prior, in log space."""
    got = np.array([max(extents[0], extents[1]), min(extents[0], extents[1]), extents[2]])
    want = np.array([max(prior[0], prior[1]), min(prior[0], prior[1]), prior[2]])
    return float(np.exp(np.mean(np.log(want / np.maximum(got, 1e-12)))))


def normalise(mesh: trimesh.Trimesh, settings: ImportSettings, prior: tuple[float, float, float] | None) -> tuple[trimesh.Trimesh, float]:
    """Up axis to z, units to metres (or auto), optional rescale, canonical frame. Returns (mesh, scale)."""
    m = mesh.copy()
    if settings.up == "y":
        m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # (x, y, z) -> (x, -z, y)
    if settings.units == "auto":
        if prior is None:
            raise ToolkitError("units='auto' needs a class size prior")
        candidates = np.array(list(UNIT_SCALES.values()))
        errors = [abs(np.log(_scale_for_prior(m.extents * s, prior))) for s in candidates]
        scale = float(candidates[int(np.argmin(errors))])
    else:
        scale = UNIT_SCALES[settings.units]
    if settings.rescale_to_prior and prior is not None:
        scale *= _scale_for_prior(m.extents * scale, prior)
    m.apply_scale(scale)
    lo, hi = m.bounds
    m.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return m, scale


def import_mesh(
    path: str | Path,
    class_id: int,
    name: str,
    settings: ImportSettings = ImportSettings(),
    prior: tuple[float, float, float] | None = None,
    default_rgb: tuple[int, int, int] = (160, 160, 160),
) -> tuple[MeshAsset, ImportReport]:
    """One file -> a canonical MeshAsset (metres, z up, resting on z = 0, centred), or MeshRejected."""
    path = Path(path)
    mesh = load_mesh_file(path, settings.max_faces)
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if not np.all(np.isfinite(v)):
        raise MeshRejected(f"{path}: vertices contain NaN or inf")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise MeshRejected(f"{path}: faces refer to vertices that do not exist (index {int(f.max())} of {len(v)})")
    try:
        mesh, repairs = repair(mesh, settings.fill_holes)
    except Exception as exc:  # a mesh too broken for trimesh's repair routines
        raise MeshRejected(f"{path}: cannot be repaired ({type(exc).__name__}: {str(exc)[:120]})") from exc
    if len(mesh.faces) == 0:
        raise MeshRejected(f"{path}: no faces left after removing degenerate ones")
    if np.min(mesh.extents) <= 0 and np.count_nonzero(mesh.extents) < 2:
        raise MeshRejected(f"{path}: the mesh collapses to a line or a point")
    mesh, scale = normalise(mesh, settings, prior)
    rgb = _vertex_rgb(mesh)
    if rgb is None:
        rgb = np.broadcast_to(np.asarray(default_rgb, np.uint8), (len(mesh.vertices), 3))
    asset = MeshAsset(name=name, class_id=class_id, vertices=mesh.vertices, faces=mesh.faces, vertex_colors=rgb,
                      source=f"file:{path}")
    return asset, ImportReport(scale=scale, repaired=repairs, watertight=bool(mesh.is_watertight), faces=len(mesh.faces))
