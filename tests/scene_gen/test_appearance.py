"""Materials, palettes and procedural textures of assets (materials.py, textures.py, appearance.py)."""

from __future__ import annotations

import numpy as np
import pytest

from scene_gen.assets import textures
from scene_gen.assets.appearance import TEXTURED, sample_appearance
from scene_gen.assets.library import procedural_asset, sample_color
from scene_gen.assets.materials import MATERIALS, PALETTES, palette
from scene_gen.assets.procedural import generate_mesh, generator_names
from toolkit.contracts import MeshAsset
from toolkit.taxonomy import tabletop_class


def _asset(name: str, seed: int = 0) -> MeshAsset:
    return procedural_asset(name, np.random.default_rng(seed), collision=False)


def _texel(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Nearest texel of glTF UVs (v up, row 0 at the top)."""
    h, w = image.shape[:2]
    x = np.clip(np.floor(uv[:, 0] * w).astype(int), 0, w - 1)
    y = np.clip(np.floor((1.0 - uv[:, 1]) * h).astype(int), 0, h - 1)
    return image[y, x]


def _near_palette(color: np.ndarray, slot_colors, jitter: int = 10) -> bool:
    return any(np.all(np.abs(color.astype(int) - np.array(c)) <= jitter) for c in slot_colors)


def test_every_class_has_a_palette_of_known_materials():
    assert set(generator_names()) <= set(PALETTES)
    for slots in PALETTES.values():
        for s in slots:
            assert s.materials and s.colors and all(m in MATERIALS for m in s.materials)


@pytest.mark.parametrize("name", generator_names())
def test_appearance_keeps_the_geometry_and_gives_each_part_a_palette_material(name):
    mesh = generate_mesh(name, np.random.default_rng(0), tabletop_class(name).mean_size)
    a = _asset(name)
    # the same triangles, corner for corner (vertices may be duplicated along part and tile seams)
    assert np.array_equal(a.vertices[a.faces], np.asarray(mesh.vertices)[np.asarray(mesh.faces)])
    ranks = a.face_materials()
    assert set(np.unique(ranks).tolist()) == set(range(len(a.materials)))
    for k, m in enumerate(a.materials):
        allowed = palette(name)[min(k, len(palette(name)) - 1)].materials
        assert m.name in allowed or m.name == "screen", (name, k, m.name)
    if len(a.materials) == 1 and name not in TEXTURED:
        assert np.all(a.vertex_colors == a.vertex_colors[0])


@pytest.mark.parametrize("name", sorted(TEXTURED))
def test_textured_classes_read_every_untextured_face_colour_from_their_atlas_block(name):
    a = None
    for seed in range(6):  # a variant with the textured part (a phone may come without a lit screen part)
        a = _asset(name, seed)
        if a.texture is not None:
            break
    assert a is not None and a.texture is not None, name
    t = a.texture
    assert t.image.shape[0] <= 256 and t.image.shape[1] <= 256
    assert t.uv.min() >= 0.0 and t.uv.max() <= 1.0
    corners = t.uv[a.faces]  # (F, 3, 2)
    in_strip = corners[:, :, 0] > (textures.ATLAS - textures.STRIP) / textures.ATLAS
    # a face is wholly in the colour strip or wholly in one tile: none interpolates across the atlas
    assert np.all(in_strip.all(axis=1) | ~in_strip.any(axis=1))
    flat = in_strip.all(axis=1)
    assert (~flat).any(), f"{name}: no textured face"
    for k in range(3):  # the strip texel under each corner is that corner's part colour
        assert np.array_equal(_texel(t.image, corners[flat, k]), a.vertex_colors[a.faces[flat, k]])
    # textured faces: all three corners in one tile, the tile of the face normal's dominant axis
    tri = a.vertices[a.faces[~flat]]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.argmax(np.abs(n), axis=1)
    sign = np.sign(n[np.arange(len(n)), axis]).astype(int)
    col = np.floor(corners[~flat, :, 0] * textures.ATLAS / textures.TILE_W).astype(int)
    row = np.floor((1.0 - corners[~flat, :, 1]) * textures.ATLAS / textures.TILE_H).astype(int)
    tile = row * 3 + col
    assert np.all(tile == tile[:, :1])
    expect = np.array([textures.TILE_ORDER.index((int(x), int(s))) for x, s in zip(axis, sign, strict=True)])
    assert np.array_equal(tile[:, 0], expect)


def test_a_book_cover_is_printed_not_flat():
    a = _asset("book", 1)
    top = np.flatnonzero(a.vertices[a.faces][:, :, 2].min(axis=1) > a.vertices[:, 2].max() - 1e-6)
    assert len(top)
    front = a.texture.image[textures.TILE_H:, textures.TILE_W:2 * textures.TILE_W]
    assert len(np.unique(front.reshape(-1, 3), axis=0)) >= 3  # cover colour, band, print


def test_one_colour_assets_take_palette_colours_and_scenes_recolour_them():
    a = _asset("mug", 0)
    slot_colors = palette("mug")[0].colors
    assert _near_palette(a.vertex_colors[0], slot_colors)
    b = sample_appearance(np.random.default_rng(5), a)
    c = sample_appearance(np.random.default_rng(5), a)
    assert np.array_equal(b.vertex_colors, c.vertex_colors) and b.materials == c.materials
    assert _near_palette(b.vertex_colors[0], slot_colors) and np.all(b.vertex_colors == b.vertex_colors[0])
    assert np.array_equal(b.vertices, a.vertices) and b.collision == a.collision
    colours = {tuple(sample_appearance(np.random.default_rng(s), a).vertex_colors[0]) for s in range(12)}
    assert len(colours) > 3
    assert _near_palette(sample_color(np.random.default_rng(0), "plate"), palette("plate")[0].colors)


def test_scene_appearance_of_a_textured_asset_reprints_it_on_the_same_uvs():
    a = _asset("can", 2)
    b = sample_appearance(np.random.default_rng(9), a)
    assert np.array_equal(a.texture.uv, b.texture.uv)
    assert not np.array_equal(a.texture.image, b.texture.image)
    strip = b.texture.image[textures.STRIP // 2, textures.ATLAS - textures.STRIP // 2]
    assert np.array_equal(strip, b.vertex_colors[0])  # the strip block follows the new colour


def test_imported_grey_meshes_get_a_palette_colour_and_material():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * 0.05
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    grey = MeshAsset("ycb:025_mug", tabletop_class("mug").id, v, f, np.full((4, 3), 128), source="ycb:025_mug")
    out = sample_appearance(np.random.default_rng(0), grey)
    assert _near_palette(out.vertex_colors[0], palette("mug")[0].colors)
    assert out.materials[0].name in palette("mug")[0].materials


def test_box_uv_projects_along_the_dominant_axis_in_metres():
    import trimesh

    box = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    v, f, uv, index = textures.box_uv(box.vertices, box.faces, scale_m=0.5)
    assert np.array_equal(v, np.asarray(box.vertices)[index]) and len(f) == len(box.faces)
    assert np.array_equal(v[f], np.asarray(box.vertices)[np.asarray(box.faces)])
    tri = v[f]
    axis = np.argmax(np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])), axis=1)
    for face, ax in zip(f, axis, strict=True):
        keep = [i for i in range(3) if i != ax]
        assert np.allclose(uv[face], v[face][:, keep] / 0.5)


def test_scene_textures_are_deterministic_images():
    for make in (lambda r: textures.wood_texture(r, 128), textures.wall_texture,
                 *(lambda r, k=k: textures.floor_texture(r, k) for k in ("wood", "tiles", "carpet", "concrete"))):
        a, b = make(np.random.default_rng(3)), make(np.random.default_rng(3))
        assert a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] == 3 and np.array_equal(a, b)
        assert a.std() > 1.0  # a pattern, not a flat colour
    with pytest.raises(ValueError, match="kind"):
        textures.floor_texture(np.random.default_rng(0), "marble")


@pytest.mark.parametrize("name", ["file_box", "bottle", "book"])
def test_texture_seams_leave_mass_and_inertia_unchanged(name):
    """Duplicated seam vertices keep the surface closed: the mass is the solid's, not its hull's."""
    from scene_gen.assets.physics import physical_properties, physical_properties_or_hull

    mesh = generate_mesh(name, np.random.default_rng(0), tabletop_class(name).mean_size)
    a = _asset(name)
    assert len(a.vertices) > len(mesh.vertices)  # the seams were split
    want = physical_properties(mesh.vertices, mesh.faces, 700.0, 0.5)
    got, used_hull = physical_properties_or_hull(a.vertices, a.faces, 700.0, 0.5)
    assert not used_hull
    assert got.mass == pytest.approx(want.mass, rel=1e-9)
    assert np.allclose(got.inertia, want.inertia, rtol=1e-7, atol=1e-15)
