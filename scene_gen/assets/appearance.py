"""Materials, base colours and procedural textures of assets (see materials.py and textures.py).

Parts: a generator paints its parts with vertex colours; a face belongs to the part whose colour two
of its corners share (else its first corner's). Parts are ranked by surface area (0 = the body) and
get materials from the class palette by rank (`materials.slot`); a part painted in the devices'
screen colour gets the "screen" material. `MeshAsset.materials[k]` is the material of part rank k
and `face_material` holds each face's part rank.

Textures (`TEXTURED`): classes whose real objects carry prints get a 256 x 256 atlas (see
textures.py): the textured part's faces map into six tiles by their normal's dominant axis (the
part's box normalised into each tile), every other face maps to its part's constant-colour block
of the atlas' colour strip. Vertices are duplicated where faces of different parts or tiles meet, so
no triangle interpolates across the atlas; the duplicates carry their part's colour as vertex colour
(what renderers without texture support show). Meshes keep their geometry exactly otherwise.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scene_gen.assets import textures
from scene_gen.assets.materials import MATERIALS, draw_color, draw_material
from toolkit.contracts import Material, MeshAsset, Texture
from toolkit.contracts.types import DEFAULT_MATERIAL
from toolkit.taxonomy import NYU40_NAMES, class_name, is_tabletop_id

#: The devices' screen colour (scene_gen.assets.generators._device_helpers.SCREEN).
SCREEN = (18, 22, 30)

#: class -> (painter in textures.PAINTERS, the textured part: a rank or a part colour).
TEXTURED: dict[str, tuple[str, int | tuple[int, int, int]]] = {
    "book": ("cover", 0),
    "notebook": ("cover", 0),
    "can": ("label", 0),
    "bottle": ("bottle_label", 0),
    "cutting_board": ("wood", 0),
    "file_box": ("print", 0),
    "phone": ("screen", SCREEN),
    "display": ("screen", SCREEN),
    "laptop": ("screen", SCREEN),
}


def _class(asset_class_id: int) -> str:
    if is_tabletop_id(asset_class_id):
        return class_name(asset_class_id)
    return NYU40_NAMES.get(asset_class_id, "otherprop")


def face_parts(colors: np.ndarray, faces: np.ndarray, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(part rank of each face (F,) int64, part colours (P, 3) uint8 by rank), ranked by surface area."""
    fc = colors[faces]  # (F, 3, 3)
    same12 = np.all(fc[:, 1] == fc[:, 2], axis=1)
    face_color = np.where(same12[:, None], fc[:, 1], fc[:, 0])
    uniq, part = np.unique(face_color, axis=0, return_inverse=True)
    part = part.reshape(-1)
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = np.bincount(part, weights=area, minlength=len(uniq))
    order = np.lexsort((np.arange(len(uniq)), -total))  # by area, ties by colour order
    rank = np.empty(len(uniq), np.int64)
    rank[order] = np.arange(len(uniq))
    return rank[part], uniq[order].astype(np.uint8)


def _part_materials(rng: np.random.Generator, cls: str, part_colors: np.ndarray) -> tuple[Material, ...]:
    out = []
    for k, c in enumerate(part_colors):
        m = draw_material(rng, cls, k)
        out.append(MATERIALS["screen"] if tuple(int(x) for x in c) == SCREEN else m)
    return tuple(out)


def _textured_rank(cls: str, part_colors: np.ndarray) -> int | None:
    if cls not in TEXTURED:
        return None
    sel = TEXTURED[cls][1]
    if isinstance(sel, int):
        return sel if sel < len(part_colors) else None
    hits = np.flatnonzero(np.all(part_colors == np.asarray(sel, np.uint8), axis=1))
    return int(hits[0]) if len(hits) else None


def dress(rng: np.random.Generator, cls: str, vertices: np.ndarray, faces: np.ndarray,
          colors: np.ndarray | None) -> dict:
    """Appearance of a new procedural mesh: MeshAsset fields vertices, faces, vertex_colors, texture,
    materials, face_material. `colors` (V, 3) uint8 painted part colours, or None for a one-colour
    mesh (its colour comes from the class palette)."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    if colors is None:
        colors = np.broadcast_to(draw_color(rng, cls, 0), (len(v), 3))
    part, part_colors = face_parts(np.asarray(colors, np.uint8), f, v)
    materials = _part_materials(rng, cls, part_colors)
    out = {"vertices": v, "faces": f, "vertex_colors": np.asarray(colors, np.uint8), "texture": None,
           "materials": materials, "face_material": part.astype(np.uint8) if len(materials) > 1 else None}
    tex_rank = _textured_rank(cls, part_colors)
    if tex_rank is None:
        return out
    if TEXTURED[cls][0] == "wood":  # grain needs a wood colour, whatever the generator painted
        part_colors = part_colors.copy()
        part_colors[tex_rank] = draw_color(rng, cls, 0)
    # split vertices by (vertex, part, tile): no face interpolates across parts or tiles of the atlas
    tri = v[f]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.argmax(np.abs(normal), axis=1)
    sign = np.sign(normal[np.arange(len(f)), axis]).astype(np.int64)
    textured = part == tex_rank
    tile = np.where(textured, axis * 2 + (sign < 0), 6)  # 0..5 tiles, 6 = colour strip
    code = part * 7 + tile
    key = f * (7 * (len(part_colors) + 1)) + code[:, None]
    uniq, inverse = np.unique(key.reshape(-1), return_inverse=True)
    src = uniq // (7 * (len(part_colors) + 1))
    vcode = uniq % (7 * (len(part_colors) + 1))
    vpart, vtile = vcode // 7, vcode % 7
    new_v = v[src]
    uv = np.empty((len(src), 2), np.float32)
    flat = vtile == 6
    blocks = np.minimum(vpart[flat], textures.ATLAS // textures.STRIP - 1)
    uv[flat] = np.array([textures.strip_uv(int(k)) for k in blocks], np.float32).reshape(-1, 2)
    if np.any(~flat):
        sel = ~flat
        lo = v[np.unique(f[textured])].min(axis=0)
        hi = v[np.unique(f[textured])].max(axis=0)
        t = vtile[sel]
        uv[sel] = textures.tile_uv(new_v[sel], t // 2, np.where(t % 2 == 1, -1, 1), lo, hi)
    painter = textures.PAINTERS[TEXTURED[cls][0]]
    image = textures.atlas(painter(rng, part_colors[tex_rank]), part_colors)
    out.update(vertices=new_v, faces=inverse.reshape(-1, 3), vertex_colors=part_colors[vpart],
               texture=Texture(uv=uv, image=image))
    return out


def _strip_colors(image: np.ndarray, count: int) -> np.ndarray:
    rows = np.arange(count) * textures.STRIP + textures.STRIP // 2
    return image[rows, textures.ATLAS - textures.STRIP // 2]


def sample_appearance(rng: np.random.Generator, asset: MeshAsset) -> MeshAsset:
    """`asset` with this scene's appearance: for procedural assets, a new palette colour for one-part
    meshes (texture strip included), new print/label/screen content on textured ones and new materials
    from the class palette; imported one-colour untextured meshes (YCB's grey STL meshes) get a
    palette colour and material; other assets keep their colours and get a palette material only
    where they have none. Geometry, UVs and collision are unchanged."""
    cls = _class(asset.class_id)
    one_part = asset.face_material is None and len(asset.materials) == 1
    if asset.source.startswith("procedural:"):
        materials = tuple(draw_material(rng, cls, k) if m.name != "screen" else m for k, m in enumerate(asset.materials))
        colors = asset.vertex_colors
        if one_part:
            colors = np.broadcast_to(draw_color(rng, cls, 0), colors.shape)
        texture = asset.texture
        if texture is not None and cls in TEXTURED:
            strip = _strip_colors(texture.image, len(asset.materials))
            if one_part:
                strip = colors[:1].copy()
            rank = _textured_rank(cls, strip)
            if rank is not None:
                painter = textures.PAINTERS[TEXTURED[cls][0]]
                texture = Texture(uv=texture.uv, image=textures.atlas(painter(rng, strip[rank]), strip))
        return replace(asset, vertex_colors=colors, materials=materials, texture=texture)
    plain = asset.texture is None and len(asset.vertex_colors) and bool(np.all(asset.vertex_colors == asset.vertex_colors[0]))
    if plain:
        return replace(asset, vertex_colors=np.broadcast_to(draw_color(rng, cls, 0), asset.vertex_colors.shape),
                       materials=(draw_material(rng, cls, 0),), face_material=None)
    if asset.materials == (DEFAULT_MATERIAL,):
        return replace(asset, materials=(draw_material(rng, cls, 0),))
    return asset
