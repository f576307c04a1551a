"""Writing an asset library: one imported mesh at a time, then the manifest (version 2).

Each asset file is a MeshAsset contract that carries everything a scene needs: the canonical mesh
(and texture), its collision parts (shipped pieces brought into the asset frame, else CoACD at import
time, else none), mass and friction (a shipped MJCF/URDF, else class density x volume), its licence
and the import scale. `scene.sources=LIB` reads them back unchanged (`scene_gen.assets.sources`).
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from scene_gen.assets.class_match import DISTRACTOR_NAME, ClassMatch
from scene_gen.assets.collision import DecompositionCache, preset
from scene_gen.assets.importing import (
    SUPPORTED_SUFFIXES,
    ImportSettings,
    MeshRejected,
    import_mesh,
    load_mesh_file,
)
from scene_gen.assets.physics import class_physics, physical_properties_or_hull
from scene_gen.assets.shipped import ObjectExtras, is_collision_piece, license_text
from scene_gen.assets.sources import LIBRARY_FORMAT, LIBRARY_VERSION, UNKNOWN_LICENSE
from toolkit.contracts import ConvexPart, MeshAsset, save
from toolkit.io import ensure_writable_dir, write_json_atomic
from toolkit.taxonomy import OTHERPROP_ID, tabletop_class

#: Y-up files are turned z-up by this rotation (as `scene_gen.assets.importing.normalise` does).
_Y_UP_TO_Z_UP = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])[:3, :3]


def file_to_asset_transform(raw_vertices: np.ndarray, asset: MeshAsset, scale: float, up: str) -> np.ndarray:
    """(4, 4) transform from the source file's frame to the asset's canonical frame.

    Import rotates (y-up files), scales and translates (box centred, lowest point at z = 0); rotation and
    scale are known from the settings and the report, so the translation is what maps the rotated,
    scaled box of the file's referenced vertices onto the asset's box.
    """
    R = _Y_UP_TO_Z_UP if up == "y" else np.eye(3)
    moved = (raw_vertices @ R.T) * scale
    T = np.eye(4)
    T[:3, :3] = R * scale
    T[:3, 3] = asset.vertices.min(axis=0) - moved.min(axis=0)
    return T


def shipped_parts(pieces: tuple[Path, ...], T: np.ndarray, rel) -> tuple[ConvexPart, ...]:
    """The collision pieces as convex parts in the asset frame (each piece's convex hull)."""
    parts = []
    for piece in pieces:
        mesh = load_mesh_file(piece)
        v = np.asarray(mesh.vertices) @ T[:3, :3].T + T[:3, 3]
        try:
            hull = trimesh.Trimesh(v, process=False).convex_hull
        except Exception as exc:  # qhull on a flat or degenerate piece
            raise MeshRejected(f"{rel(piece)}: collision piece has no volume ({type(exc).__name__})") from exc
        if len(hull.vertices) < 4 or not hull.volume > 0:
            raise MeshRejected(f"{rel(piece)}: collision piece has no volume")
        parts.append(ConvexPart(hull.vertices, hull.faces))
    return tuple(parts)


class LibraryWriter:
    """Imports meshes of SRC into the library folder OUT and writes its manifest at the end."""

    def __init__(self, out: Path, src: Path, layout: str, collision: str | None) -> None:
        self.out, self.src, self.layout, self.collision = Path(out), Path(src), layout, collision
        ensure_writable_dir(self.out)
        self.cache = DecompositionCache(self.out / "collision") if collision else None
        self.decomposition = preset(collision) if collision else None
        self.records: list[dict[str, Any]] = []

    def rel(self, path: Path) -> str:
        return str(path.relative_to(self.src)) if path.is_relative_to(self.src) else str(path)

    def _pieces_in_folder(self, folder: Path) -> list[Path]:
        return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in SUPPORTED_SUFFIXES
                      and is_collision_piece(p))

    def add(self, path: Path, cls_name: str, match: ClassMatch, settings: ImportSettings,
            license: str | None = None, asset: MeshAsset | None = None, scale: float | None = None) -> dict[str, Any]:
        """Import `path` as class `cls_name` (or store the given `asset`); returns its manifest record.
        MeshRejected / ToolkitError for a file that cannot become an asset."""
        rel = self.rel(path)
        if cls_name == DISTRACTOR_NAME:
            class_id, prior = OTHERPROP_ID, None
        else:
            cls = tabletop_class(cls_name)
            class_id, prior = cls.id, cls.mean_size
        stem = hashlib.sha256(rel.encode()).hexdigest()[:10]
        asset_name = f"{cls_name}/{path.stem}-{stem}"
        report = None
        if asset is None:
            asset, report = import_mesh(path, class_id, asset_name, settings, prior=prior)
            scale = report.scale
        extras = ObjectExtras.find(path, self._pieces_in_folder(path.parent)) if self.layout not in ("shapenet", "modelnet") else None
        density, friction = class_physics(cls_name)
        if extras is not None:
            folder = path.parent.resolve()
            for piece in extras.pieces:  # an MJCF/URDF may name any path: only the object's folder is read
                if not piece.resolve().is_relative_to(folder):
                    named_by = extras.physics.path.name if extras.physics is not None else "the folder"
                    raise MeshRejected(f"{rel}: collision mesh {str(piece)!r} named by {named_by} is outside the "
                                       "object's folder (refused)")
        if extras is not None and extras.pieces:
            raw = load_mesh_file(path, settings.max_faces)
            referenced = np.asarray(raw.vertices)[np.unique(np.asarray(raw.faces))]
            T = file_to_asset_transform(referenced, asset, float(scale or 1.0), settings.up)
            parts, collision_from = shipped_parts(extras.pieces, T, self.rel), "shipped"
        elif self.cache is not None and self.decomposition is not None:
            hulls = self.cache.decompose(asset.vertices, asset.faces, self.decomposition).hulls
            parts, collision_from = tuple(ConvexPart(v, f) for v, f in hulls), f"coacd {self.collision}"
        else:
            parts, collision_from = (), "none"
        physics = extras.physics if extras is not None else None
        mass = physics.mass if physics is not None and physics.mass else None
        if mass is None:
            mass = physical_properties_or_hull(asset.vertices, asset.faces, density, friction)[0].mass
        friction = physics.friction if physics is not None and physics.friction else friction
        licence = license or license_text(path.parent, self.src) or asset.license or UNKNOWN_LICENSE
        asset = replace(asset, name=asset_name, collision=parts, mass=mass, friction=friction, license=licence,
                        scale=float(scale or asset.scale), source=asset.source or f"file:{rel}")
        file = f"assets/{cls_name}/{path.stem}-{stem}.npz"
        target = self.out / file
        target.parent.mkdir(parents=True, exist_ok=True)
        save(asset, target)
        record = {
            "name": asset_name, "class_id": class_id, "class_name": cls_name, "source": rel, "file": file,
            "match": {"name": match.name, "rule": match.rule}, "license": licence,
            "extents": [float(x) for x in asset.extents], "faces": int(len(asset.faces)), "scale": asset.scale,
            "textured": asset.texture is not None,
            "watertight": bool(report.watertight) if report is not None else None,
            "repairs": list(report.repaired) if report is not None else [],
            "warnings": [w.replace(str(path), rel) for w in report.warnings] if report is not None else [],
            "mass": float(mass), "mass_from": physics.path.name if physics is not None and physics.mass else "density x volume",
            "friction": float(friction), "collision": collision_from.split(" ")[0], "collision_parts": len(parts),
            "collision_pieces": [self.rel(p) for p in extras.pieces] if extras is not None else [],
        }
        self.records.append(record)
        return record

    def finish(self, skipped: list[dict[str, str]]) -> None:
        """Write manifest.json (atomically) with every record and skip."""
        write_json_atomic(self.out / "manifest.json", {
            "format": LIBRARY_FORMAT, "version": LIBRARY_VERSION, "layout": self.layout,
            "collision_preset": self.collision, "assets": self.records, "skipped": skipped,
        })
