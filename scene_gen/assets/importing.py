"""Importing a mesh file as a MeshAsset: load, check, repair, normalise units and up axis, canonicalise.

Supported: OBJ, GLB/GLTF (UV textures are kept: `MeshAsset.texture`, with the texture also baked
into the vertex colours as the fallback), STL, PLY, OFF. A file that cannot
become a usable asset raises `MeshRejected` with one line saying why. Callers that import many files
catch it, record the reason and go on.

Steps, in order:
1. Cheap header checks before loading (empty file; declared face count over `max_faces` for binary
   STL and PLY).
2. Load (scenes are flattened into one mesh in the file's frame). Textures: one textured sub-mesh
   keeps its image as is (UVs outside 0..1 still repeat). Several sub-meshes with a texture among
   them share one atlas: the images stacked top to bottom (UVs remapped, so a sub-mesh whose UVs leave
   0..1 cannot repeat and is baked instead), and every untextured (or baked) sub-mesh a 4x4 swatch of
   its mean colour. Vertex colours are always baked from the texture (the fallback for renderers).
3. Reject NaN/inf vertices, zero faces, meshes that collapse to nothing.
4. Repair: merge duplicate vertices, drop degenerate and duplicate faces, fix winding and normals,
   fill small holes. Textured meshes: vertices merge only where position AND UV agree (UV seams
   stay split), winding is fixed on a position-merged copy and carried back face by face, holes are
   not filled (new faces would have no UVs), watertightness is judged on the position-merged copy.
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

from toolkit.contracts import MeshAsset, Texture
from toolkit.errors import ToolkitError

SUPPORTED_SUFFIXES = (".obj", ".glb", ".gltf", ".stl", ".ply", ".off")
TEXTURE_SUFFIXES = (".obj", ".glb", ".gltf")  # the formats whose UV textures import keeps
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
DEFAULT_MAX_FACES = 1_000_000
#: Coordinates beyond this (in the file's units) are not a real object (and overflow area and volume sums).
MAX_COORDINATE = 1e9
#: A mesh thinner than this share of its largest extent is flat: a surface, not an object.
FLAT_RATIO = 1e-6
#: An object more than this many times larger or smaller than its class prior gets a units warning.
UNIT_WARNING_FACTOR = 10.0
#: The MTL statements that name a file (texture maps); the file name is the statement's last word.
_MTL_FILE_STATEMENTS = (b"map_", b"bump", b"disp", b"decal", b"refl", b"norm")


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
    warnings: tuple[str, ...] = ()  # one line each, e.g. a size far off the class prior (units?)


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


def reference_root(path: Path) -> Path:
    """The folder a mesh's material libraries and textures must stay under: the mesh's own folder, or for
    ShapeNet's `<model>/models/model_normalized.obj` (textures in `<model>/images/`) the model folder."""
    parent = path.parent
    return parent.parent if parent.name == "models" else parent


def _check_reference(path: Path, kind: str, name: str) -> Path:
    """The file `name` (relative to the mesh's folder) names; MeshRejected if it lies outside `reference_root`."""
    root = reference_root(path).resolve()
    target = (path.parent / name).resolve()
    if Path(name).is_absolute() or not target.is_relative_to(root):
        raise MeshRejected(f"{path}: {kind} {name!r} is outside the mesh's folder (refused)")
    return target


def _named_files(line: bytes) -> list[str]:
    """Every way a reader may take the file names of a `mtllib` / texture statement: the whole rest of
    the line and each word of it (option values like `-s 1 1 1` resolve inside the folder, harmlessly)."""
    words = line.split()[1:]
    rest = b" ".join(words)
    names = [rest, *words] if rest else []
    return [n.decode("utf-8", errors="surrogateescape") for n in names]


def check_references(path: Path, data: bytes | None = None) -> None:
    """Refuse a mesh whose material libraries, textures or buffers lie outside its folder (before any is read).

    OBJ: every `mtllib` and, inside each MTL, every texture map. GLTF: every image and buffer `uri` that is
    not embedded (`data:`). GLB keeps its images inside the file. `data`: the file's bytes, if already read."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".obj":
            data = path.read_bytes() if data is None else data
            for line in re.findall(rb"^[ \t]*mtllib[^\r\n]*", data, flags=re.M):  # not a Python loop over every line
                for name in _named_files(line):
                    mtl = _check_reference(path, "material library", name)
                    if not mtl.is_file():
                        continue
                    for mline in mtl.read_bytes().splitlines():
                        words = mline.split()
                        if words and words[0].lower().startswith(_MTL_FILE_STATEMENTS):
                            for texture in _named_files(mline):
                                _check_reference(path, "texture", texture)
        elif suffix == ".gltf":
            data = json.loads(path.read_text(encoding="utf-8", errors="replace"))
            for key in ("images", "buffers"):
                for item in data.get(key, []) if isinstance(data, dict) else []:
                    uri = item.get("uri") if isinstance(item, dict) else None
                    if isinstance(uri, str) and not uri.startswith("data:"):
                        from urllib.parse import unquote

                        _check_reference(path, "texture" if key == "images" else "buffer", unquote(uri))
    except (OSError, ValueError):
        return  # unreadable here: the loader reports it


def check_obj_indices(path: Path, data: bytes | None = None) -> None:
    """Refuse an OBJ whose faces use index 0, an index past the last vertex, a negative index that reaches
    before the first vertex, or a word that is not an index; the message names the line and the index.
    `data`: the file's bytes, if already read."""
    if data is None:
        try:
            data = path.read_bytes()
        except OSError:
            return
    head = b"\n" + data
    total = head.count(b"\nv ") + head.count(b"\nv\t")
    if re.search(rb"^[ \t]+v[ \t]", data, flags=re.M):  # indented vertex lines: count them exactly
        total = len(re.findall(rb"^[ \t]*v[ \t]", data, flags=re.M))
    faces = re.findall(rb"^[ \t]*f[ \t]+([^\r\n]*)", data, flags=re.M)
    if not faces:
        return
    joined = b" ".join(faces)
    heads = (re.sub(rb"/\S*", b"", joined) if b"/" in joined else joined).split()  # each corner's vertex index
    try:
        index = np.array(heads).astype(np.int64)
        if index.size == 0 or (index.min() >= 1 and index.max() <= total):
            return  # the common case, checked at numpy speed; otherwise find the line below
    except (ValueError, OverflowError):
        pass
    vertices = 0
    for lineno, line in enumerate(data.splitlines(), 1):
        words = line.split()
        if not words:
            continue
        if words[0] == b"v":
            vertices += 1
            continue
        if words[0] != b"f":
            continue
        for word in words[1:]:
            head = word.split(b"/")[0]
            try:
                k = int(head)
            except ValueError:
                raise MeshRejected(f"{path}: line {lineno}: face index {head.decode(errors='replace')!r} is not an "
                                   "integer") from None
            if k == 0:
                raise MeshRejected(f"{path}: line {lineno}: face index 0 (OBJ vertex indices start at 1)")
            if k > total:
                raise MeshRejected(f"{path}: line {lineno}: face index {k} refers to a vertex that does not exist "
                                   f"(the file has {total})")
            if k < 0 and -k > vertices:
                raise MeshRejected(f"{path}: line {lineno}: face index {k} reaches before the first vertex "
                                   f"(only {vertices} defined above it)")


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


@dataclass(frozen=True, eq=False)
class TexturedMesh:
    """A loaded mesh with its UV texture: mesh (geometry only), uv (V, 2) float v up, image (H, W, 3)
    uint8 row 0 at the top, rgb (V, 3) uint8 the texture baked at the vertices."""

    mesh: trimesh.Trimesh
    uv: np.ndarray
    image: np.ndarray
    rgb: np.ndarray


def _load_geoms(path: Path, max_faces: int) -> list[trimesh.Trimesh]:
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise MeshRejected(f"{path}: unsupported file type {path.suffix!r} (supported: {', '.join(SUPPORTED_SUFFIXES)})")
    if not path.is_file():
        raise MeshRejected(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise MeshRejected(f"{path}: empty file")
    declared = _declared_faces(path)
    if declared is not None and declared > max_faces:
        raise MeshRejected(f"{path}: {declared:,} faces, more than the limit of {max_faces:,}")
    obj_bytes = None
    if path.suffix.lower() == ".obj":
        try:
            obj_bytes = path.read_bytes()  # read once for both checks
        except OSError as exc:
            raise MeshRejected(f"{path}: cannot read ({exc.strerror or exc})") from None
    check_references(path, obj_bytes)  # before trimesh reads any material library or texture it names
    if obj_bytes is not None:
        check_obj_indices(path, obj_bytes)
    try:
        loaded = trimesh.load(path, force="scene", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable input
        raise MeshRejected(f"{path}: not a readable mesh ({type(exc).__name__}: {str(exc)[:120]})") from exc
    geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)] if isinstance(loaded, trimesh.Scene) else []
    if not geoms:
        raise MeshRejected(f"{path}: no triangles in the file")
    if sum(len(g.faces) for g in geoms) > max_faces:
        raise MeshRejected(f"{path}: {sum(len(g.faces) for g in geoms):,} faces, more than the limit of {max_faces:,}")
    return geoms


def _baked(path: Path, g: trimesh.Trimesh) -> np.ndarray:
    try:
        return np.asarray(g.visual.to_color().vertex_colors)[:, :3].astype(np.uint8)  # the texture at the vertices' UVs
    except Exception as exc:
        raise MeshRejected(f"{path}: texture cannot be read ({type(exc).__name__}: {str(exc)[:120]})") from exc


def _atlas(parts: list[tuple]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Pack sub-mesh images into one atlas. parts: (uv | None, image | None, rgb); returns (atlas, uv per part)."""
    swatch = 4
    images = [(i, img) for i, (uv, img, _) in enumerate(parts) if img is not None]
    plain = [i for i, (uv, img, _) in enumerate(parts) if img is None]
    width = max([img.shape[1] for _, img in images] + [swatch * max(len(plain), 1)])
    height = sum(img.shape[0] for _, img in images) + (swatch if plain else 0)
    atlas = np.zeros((height, width, 3), np.uint8)
    out: list[np.ndarray] = [None] * len(parts)  # type: ignore[list-item]
    top = 0
    for i, img in images:
        h, w = img.shape[:2]
        atlas[top:top + h, :w] = img
        uv = parts[i][0]
        col = np.clip(uv[:, 0] * w, 0.0, w - 1e-3)
        row = top + np.clip((1.0 - uv[:, 1]) * h, 0.0, h - 1e-3)
        out[i] = np.stack([col / width, 1.0 - row / height], 1)
        top += h
    for k, i in enumerate(plain):
        rgb = parts[i][2]
        atlas[top:top + swatch, k * swatch:(k + 1) * swatch] = np.rint(rgb.reshape(-1, 3).mean(0)).astype(np.uint8)
        centre = ((k + 0.5) * swatch / width, 1.0 - (top + swatch / 2) / height)
        out[i] = np.tile(np.array(centre), (len(rgb), 1))
    return atlas, out


def load_textured(path: str | Path, max_faces: int = DEFAULT_MAX_FACES,
                  default_rgb: tuple[int, int, int] = (160, 160, 160)) -> TexturedMesh | None:
    """The file as one mesh with its UV texture (module docstring, step 2), or None if it has no
    readable texture image (then `load_mesh_file` applies). MeshRejected on failure."""
    path = Path(path)
    geoms = _load_geoms(path, max_faces)
    declared = _declared_textures(path)
    parts = []
    for g in geoms:
        if g.visual.kind == "texture":
            img = _texture_image(g.visual)
            if declared and img is None:
                raise MeshRejected(f"{path}: texture cannot be read (the file names {declared} image(s); none decoded)")
            rgb = _baked(path, g)
            uv = getattr(g.visual, "uv", None)
            if img is not None and uv is not None and len(uv) == len(g.vertices) and np.all(np.isfinite(uv)):
                parts.append((np.asarray(uv, np.float64), np.asarray(img.convert("RGB"), np.uint8), rgb))
                continue
            parts.append((None, None, rgb))
        else:
            rgb = _vertex_rgb(g)
            parts.append((None, None, rgb if rgb is not None else np.tile(np.asarray(default_rgb, np.uint8), (len(g.vertices), 1))))
    if all(img is None for _, img, _ in parts):
        return None
    if len(parts) == 1:
        uv, image = parts[0][0], parts[0][1]
    else:
        for i, (uv, img, rgb) in enumerate(parts):
            if img is not None and (uv.min() < -1e-6 or uv.max() > 1 + 1e-6):
                parts[i] = (None, None, rgb)  # repeats: cannot live in an atlas; baked
        image, uvs = _atlas(parts)
        uv = np.concatenate(uvs)
    v = np.concatenate([np.asarray(g.vertices, np.float64) for g in geoms])
    offsets = np.cumsum([0] + [len(g.vertices) for g in geoms[:-1]])
    f = np.concatenate([np.asarray(g.faces, np.int64) + o for g, o in zip(geoms, offsets, strict=True)])
    rgb = np.concatenate([p[2] for p in parts])
    return TexturedMesh(trimesh.Trimesh(v, f, process=False), np.asarray(uv, np.float64), image, rgb)


def load_mesh_file(path: str | Path, max_faces: int = DEFAULT_MAX_FACES) -> trimesh.Trimesh:
    """Load any supported file as one Trimesh (vertex colours baked from textures). MeshRejected on failure."""
    path = Path(path)
    geoms = _load_geoms(path, max_faces)
    declared = _declared_textures(path)
    for g in geoms:
        if g.visual.kind != "texture":
            continue
        if declared and _texture_image(g.visual) is None:
            raise MeshRejected(f"{path}: texture cannot be read (the file names {declared} image(s); none decoded)")
        g.visual = trimesh.visual.ColorVisuals(g, vertex_colors=_baked(path, g))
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


def repair_textured(mesh: trimesh.Trimesh, uv: np.ndarray, rgb: np.ndarray) -> tuple[trimesh.Trimesh, np.ndarray, np.ndarray, tuple[str, ...], bool]:
    """Repair a textured mesh keeping uv and rgb aligned with the vertices (module docstring, step 4).

    Returns (mesh, uv, rgb, repairs, watertight)."""
    done = []
    v, f = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)
    n_v, n_f = len(v), len(f)
    key = np.concatenate([np.round(v, 8), np.round(uv, 6)], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # keep the file's vertex order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep_v = first[order]
    v, uv, rgb, f = v[keep_v], uv[keep_v], rgb[keep_v], rank[inverse.reshape(-1)][f]
    if len(v) < n_v:
        done.append(f"merged {n_v - len(v)} duplicate vertices")
    m = trimesh.Trimesh(v, f, process=False)
    keep = m.nondegenerate_faces(height=1e-12)
    if not keep.all():
        f = f[keep]
        done.append(f"dropped {int((~keep).sum())} degenerate faces")
    m = trimesh.Trimesh(v, f, process=False)
    unique = m.unique_faces()
    if not unique.all():
        f = f[unique]
        done.append(f"dropped {int((~unique).sum())} duplicate faces")
    used = np.zeros(len(v), bool)
    used[f.reshape(-1)] = True
    remap = np.cumsum(used) - 1
    v, uv, rgb, f = v[used], uv[used], rgb[used], remap[f]
    # winding on a copy whose seam vertices are merged (a seam-split mesh has no face adjacency across seams)
    _, pos_first, pos_inverse = np.unique(np.round(v, 8), axis=0, return_index=True, return_inverse=True)
    proxy = trimesh.Trimesh(v[pos_first], pos_inverse.reshape(-1)[f], process=False)
    was_consistent = proxy.is_winding_consistent
    before = proxy.face_normals.copy()
    trimesh.repair.fix_normals(proxy)
    flip = np.einsum("ij,ij->i", before, proxy.face_normals) < 0
    if flip.any():
        f = f.copy()
        f[flip] = f[flip][:, ::-1]
    if not was_consistent and proxy.is_winding_consistent:
        done.append("fixed winding")
    if len(f) != n_f and not done:
        done.append("cleaned faces")
    return trimesh.Trimesh(v, f, process=False), uv, rgb, tuple(done), bool(proxy.is_watertight)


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
    textured = load_textured(path, settings.max_faces, default_rgb) if path.suffix.lower() in TEXTURE_SUFFIXES else None
    mesh = load_mesh_file(path, settings.max_faces) if textured is None else textured.mesh
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if not np.all(np.isfinite(v)):
        raise MeshRejected(f"{path}: vertices contain NaN or inf")
    if v.size and np.abs(v).max() > MAX_COORDINATE:
        raise MeshRejected(f"{path}: coordinates reach {np.abs(v).max():.3g}, beyond {MAX_COORDINATE:.0e} in the "
                           "file's units: not a real object")
    if f.size and f.min() < 0:
        raise MeshRejected(f"{path}: a face uses the negative vertex index {int(f.min())}")
    if f.size and f.max() >= len(v):
        raise MeshRejected(f"{path}: a face uses vertex index {int(f.max())}, but the mesh has only {len(v)} "
                           "vertices (0-based)")
    try:
        if textured is None:
            mesh, repairs = repair(mesh, settings.fill_holes)
            watertight = None
        else:
            mesh, uv, baked, repairs, watertight = repair_textured(mesh, textured.uv, textured.rgb)
    except Exception as exc:  # a mesh too broken for trimesh's repair routines
        raise MeshRejected(f"{path}: cannot be repaired ({type(exc).__name__}: {str(exc)[:120]})") from exc
    if len(mesh.faces) == 0:
        raise MeshRejected(f"{path}: no faces left after removing degenerate ones")
    if np.min(mesh.extents) <= 0 and np.count_nonzero(mesh.extents) < 2:
        raise MeshRejected(f"{path}: the mesh collapses to a line or a point")
    degenerate = degenerate_reason(mesh, watertight)
    if degenerate is not None:
        raise MeshRejected(f"{path}: {degenerate}")
    mesh, scale = normalise(mesh, settings, prior)  # moves vertices only: uv and baked colours stay aligned
    warnings = () if settings.rescale_to_prior else unit_warnings(path, mesh.extents, prior, settings.units)
    texture = None
    if textured is None:
        rgb = _vertex_rgb(mesh)
        if rgb is None:
            rgb = np.broadcast_to(np.asarray(default_rgb, np.uint8), (len(mesh.vertices), 3))
        watertight = bool(mesh.is_watertight)
    else:
        rgb, texture = baked, Texture(uv.astype(np.float32), textured.image)
    asset = MeshAsset(name=name, class_id=class_id, vertices=mesh.vertices, faces=mesh.faces, vertex_colors=rgb,
                      source=f"file:{path}", texture=texture)
    return asset, ImportReport(scale=scale, repaired=repairs, watertight=watertight, faces=len(mesh.faces),
                               warnings=warnings)


def degenerate_reason(mesh: trimesh.Trimesh, watertight: bool | None = None) -> str | None:
    """Why a repaired mesh cannot be an object (None if it can): fewer than 4 faces, flat (no thickness
    against its size: FLAT_RATIO), or closed (watertight) but enclosing no volume."""
    if len(mesh.faces) < 4:
        return f"only {len(mesh.faces)} face(s): fewer than 4 cannot enclose an object (degenerate)"
    ext = np.sort(np.asarray(mesh.extents, np.float64))
    if ext[0] <= FLAT_RATIO * ext[2]:
        return f"flat: {ext[0]:.3g} thick against {ext[2]:.3g} across (a surface, not an object; degenerate)"
    closed = bool(mesh.is_watertight) if watertight is None else watertight
    if closed and abs(float(mesh.volume)) <= FLAT_RATIO * float(np.prod(ext)):
        return "closed but encloses no volume (degenerate)"
    return None


def unit_warnings(path: Path, extents: np.ndarray, prior: tuple[float, float, float] | None, units: str) -> tuple[str, ...]:
    """A one-line warning when the imported size is more than UNIT_WARNING_FACTOR off the class prior
    (a mug in millimetres read as metres is 100 m tall); () without a prior or when it is near."""
    if prior is None:
        return ()
    factor = 1.0 / _scale_for_prior(np.asarray(extents, np.float64), prior)  # > 1: larger than the prior
    if 1.0 / UNIT_WARNING_FACTOR <= factor <= UNIT_WARNING_FACTOR:
        return ()
    size = " x ".join(f"{x:.3g}" for x in extents)
    how = "larger" if factor > 1 else "smaller"
    hint = "check the file's units" if units == "auto" else "wrong --units? (--units auto picks m/cm/mm from the class prior)"
    ratio = factor if factor > 1 else 1.0 / factor
    return (f"{path}: {size} m is {ratio:.0f}x {how} than its class prior; {hint}",)
