"""Texture-true colour: a texture finer than its triangles survives rendering (both renderers), fusion,
import and export.

The scene: a 12-triangle box (4 corners per side, each side mapping the whole 16x16 two-colour
checkerboard) on an untextured floor. The texel each pixel should show is computed from the pixel's
back-projected depth and the box's geometry (which side, where on it), not from the renderer's
triangle ids or barycentrics.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from scene_gen.fusion.labelling import label_exact
from scene_gen.fusion.tsdf import TsdfSettings, fuse_views
from scene_gen.sensor.renderer import make_renderer
from scene_gen.sensor.trajectory import look_at
from toolkit.contracts import Camera, CameraIntrinsics, Material, MeshAsset, Scene, SceneElement, Texture

A = np.array([220, 40, 40], np.uint8)
B = np.array([40, 60, 220], np.uint8)
N_TEX = 16
HALF = 0.15  # box half size, m
CENTRE = np.array([0.0, 0.0, HALF])
# sides: (normal axis, sign, tangent axis for u, tangent axis for v)
SIDES = [(0, 1, 1, 2), (0, -1, 1, 2), (1, 1, 0, 2), (1, -1, 0, 2), (2, 1, 0, 1), (2, -1, 0, 1)]


def checker() -> np.ndarray:
    r, c = np.mgrid[:N_TEX, :N_TEX]
    return np.where(((r + c) % 2 == 0)[..., None], A, B).astype(np.uint8)


def side_uv(q: np.ndarray, ua: int, va: int) -> np.ndarray:
    """UV of box-frame points q (N, 3) on a side whose u runs along axis ua and v along va."""
    return np.stack([(q[:, ua] / HALF + 1) / 2, (q[:, va] / HALF + 1) / 2], 1)


def checker_box() -> MeshAsset:
    verts, faces, uvs = [], [], []
    for axis, sign, ua, va in SIDES:
        corners = []
        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = np.zeros(3)
            p[axis], p[ua], p[va] = sign * HALF, a * HALF, b * HALF
            corners.append(p)
        corners = np.array(corners)
        base = len(verts) * 4
        quad = [[0, 1, 2], [0, 2, 3]]
        normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
        if normal[axis] * sign < 0:  # counter-clockwise seen from outside
            quad = [[0, 2, 1], [0, 3, 2]]
        verts.append(corners)
        faces += [[base + i for i in tri] for tri in quad]
        uvs.append(side_uv(corners, ua, va))
    v = np.concatenate(verts) + CENTRE
    uv = np.concatenate(uvs)
    tex = Texture(uv, checker())
    baked = np.tile(((A.astype(int) + B) // 2).astype(np.uint8), (len(v), 1))
    return MeshAsset("checker-box", 41, v, np.array(faces), baked, source="test", texture=tex)


def checker_scene() -> Scene:
    floor = trimesh.creation.box((1.2, 1.2, 0.02), transform=trimesh.transformations.translation_matrix((0, 0, -0.01)))
    bg = SceneElement(0, MeshAsset("floor", 2, floor.vertices, floor.faces, np.tile([120, 120, 120], (8, 1))), np.eye(4))
    box = checker_box()
    return Scene("tex", 0, (SceneElement(1, box, np.eye(4)),), (bg,), 0.3, (0.6, 0.6))


def cameras(n: int = 6) -> list[Camera]:
    k = CameraIntrinsics.from_fov(640, 480, 60.0)
    cams = []
    for i in range(n):
        a = 2 * np.pi * i / n + 0.3
        eye = np.array([0.8 * np.cos(a), 0.8 * np.sin(a), 0.75])
        cams.append(Camera(f"v{i}", k, look_at(eye, CENTRE)))
    return cams


def expected_texels(view) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pixel mask of the box away from checker edges, expected RGB (N, 3), all box-pixel mask)."""
    k, T = view.camera.intrinsics, view.camera.T_world_from_camera
    box = (view.instance == 1) & (view.depth > 0)
    vv, uu = np.nonzero(box)
    z = view.depth[vv, uu].astype(np.float64)
    pc = np.stack([(uu - k.cx) / k.fx * z, (vv - k.cy) / k.fy * z, z], 1)
    q = pc @ T[:3, :3].T + T[:3, 3] - CENTRE
    ratio = np.abs(q) / HALF
    axis = np.argmax(ratio, axis=1)
    uv = np.zeros((len(q), 2))
    for ax, sign, ua, va in SIDES:
        sel = (axis == ax) & (np.sign(q[:, ax]) == sign)
        uv[sel] = side_uv(q[sel], ua, va)
    s = uv * N_TEX
    col, row = np.floor(s[:, 0]).astype(int), np.floor((1 - uv[:, 1]) * N_TEX).astype(int)
    frac = np.minimum(s - np.floor(s), np.ceil(s) - s)
    # away from checker edges (0.2 texel ~ 4 mm) and from the box's own edges (two coordinates near the side)
    sorted_ratio = np.sort(ratio, axis=1)
    away = (frac.min(axis=1) > 0.2) & (sorted_ratio[:, 1] < 0.97)
    rgb = checker()[np.clip(row, 0, N_TEX - 1), np.clip(col, 0, N_TEX - 1)]
    mask = np.zeros_like(box)
    mask[vv[away], uu[away]] = True
    return mask, rgb[away], box


def cosine(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = a.astype(np.float64), b.astype(np.float64)
    return np.sum(a * b, 1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-9)


def _gl_available() -> bool:
    try:
        from scene_gen.sensor.gl import _import_pyrender, _offscreen

        _offscreen(_import_pyrender(), 8, 8)
        return True
    except Exception:
        return False


def _check_texture_true(renderer_name: str, scene: Scene) -> list:
    rend = make_renderer(renderer_name, scene)
    views = []
    for cam in cameras():
        view = rend.render(cam)
        mask, rgb, box = expected_texels(view)
        assert box.sum() > 5000 and mask.sum() > 0.25 * box.sum()
        got = view.color[mask]
        # the texel's colour up to the shading factor: same direction in RGB (A and B are 68 degrees apart)
        ok = cosine(got, rgb) > 0.99
        assert ok.mean() >= 0.95, f"{renderer_name} {cam.name}: only {ok.mean():.3f} of box pixels show their texel"
        views.append(view)
    return views


def test_raycast_shows_every_texel_of_a_texture_finer_than_its_triangles():
    _check_texture_true("raycast", checker_scene())


@pytest.mark.skipif(not _gl_available(), reason="no OpenGL (EGL/OSMesa) or pyrender: install the `gl` extra")
def test_pyrender_shows_every_texel_of_a_texture_finer_than_its_triangles():
    _check_texture_true("pyrender", checker_scene())


def test_lit_raycast_keeps_texel_colours():
    from scene_gen.sensor.lighting import sample_lights
    from toolkit.seeding import make_rng

    scene = checker_scene()
    lights, ambient = sample_lights(make_rng(3, "lights"), scene.table_top_height, scene.table_top_size, (2, 2))
    white = tuple((1.0, 1.0, 1.0) for _ in lights)  # white lights: the texel's hue is kept exactly
    from dataclasses import replace

    matte = replace(scene.objects[0].asset, materials=(Material("matte", 0.9, 0.0, 0.0),))  # no white highlight
    scene = replace(scene, objects=(SceneElement(1, matte, np.eye(4)),))
    lit = replace(scene, lights=tuple(replace(lt, color=c) for lt, c in zip(lights, white, strict=True)), ambient=ambient)
    rend = make_renderer("raycast", lit)
    for cam in cameras(3):
        view = rend.render(cam)
        mask, rgb, _ = expected_texels(view)
        got = view.color[mask]
        bright = got.max(axis=1) > 20  # shadowed pixels are dark; their hue is still the texel's but coarser
        assert (cosine(got[bright], rgb[bright]) > 0.98).mean() >= 0.95


def test_fused_cloud_keeps_the_two_colours_apart():
    scene = checker_scene()
    views = _check_texture_true("raycast", scene)
    pts = fuse_views(views, TsdfSettings(voxel_size=0.002, depth_filter="none"))
    cloud = label_exact(scene, pts)
    box = cloud.instance == 1
    assert box.sum() > 20000
    c = cloud.color[box]
    near_a, near_b = cosine(c, np.tile(A, (len(c), 1))) > 0.98, cosine(c, np.tile(B, (len(c), 1))) > 0.98
    third = ~(near_a | near_b)
    assert third.mean() <= 0.10, f"{third.mean():.3f} of the box's points have a blended colour"
    # both colours are there in about equal shares (the checker's)
    assert 0.35 < near_a.mean() < 0.65 and 0.35 < near_b.mean() < 0.65


def _write_textured_obj(folder) -> None:
    """The checker box as an OBJ with its own UVs (vt), a .mtl naming a PNG, and the PNG."""
    from PIL import Image

    box = checker_box()
    lines = ["mtllib box.mtl", "usemtl checker"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in box.vertices]
    lines += [f"vt {u:.6f} {v:.6f}" for u, v in box.texture.uv]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in face) for face in box.faces]
    (folder / "box.obj").write_text("\n".join(lines) + "\n")
    (folder / "box.mtl").write_text("newmtl checker\nKd 1 1 1\nmap_Kd checker.png\n")
    Image.fromarray(checker()).save(folder / "checker.png")


def test_textured_obj_round_trip_import_render_export(tmp_path):
    from PIL import Image
    from pxr import Usd, UsdShade

    from scene_gen.assets.importing import ImportSettings, import_mesh
    from scene_gen.export.glb import export_glb
    from scene_gen.export.usd import export_usd

    _write_textured_obj(tmp_path)
    asset, report = import_mesh(tmp_path / "box.obj", 41, "imported", ImportSettings(units="m"))
    assert asset.texture is not None and len(asset.faces) == 12
    np.testing.assert_array_equal(asset.texture.image, checker())
    assert report.watertight  # judged with the UV seams merged
    # uv still belongs to its vertex: every vertex's uv is the one its position implies
    q = asset.vertices - [0, 0, HALF]
    # each of the 24 vertices lies on three sides geometrically; its uv is that of one of them
    uv_from_pos = [side_uv(q, ua, va) for _, _, ua, va in SIDES]
    match = np.any([np.all(np.isclose(asset.texture.uv, u, atol=1e-5), axis=1) for u in uv_from_pos], axis=0)
    assert match.all()
    # baked fallback colours are texels of the image
    assert np.all(np.any(np.all(asset.vertex_colors[:, None] == np.stack([A, B])[None], axis=2), axis=1))
    # it renders texture-true once placed in a scene
    scene = checker_scene()
    scene = Scene("rt", 0, (SceneElement(1, asset, np.eye(4)),), scene.background, 0.3, (0.6, 0.6))
    _check_texture_true("raycast", scene)
    # GLB carries the image and the UVs
    glb = export_glb(scene, tmp_path / "scene.glb")
    loaded = trimesh.load(glb, force="scene", process=False)
    textured = [g for g in loaded.geometry.values() if g.visual.kind == "texture"]
    assert len(textured) == 1
    img = np.asarray(textured[0].visual.material.baseColorTexture.convert("RGB"))
    np.testing.assert_array_equal(img, checker())
    pairs = {tuple(np.round(np.r_[p, t], 5)) for p, t in zip(asset.vertices, asset.texture.uv, strict=True)}
    g = textured[0]
    assert all(tuple(np.round(np.r_[p, t], 5)) in pairs for p, t in zip(g.vertices, g.visual.uv, strict=True))
    # USD: st primvar + UsdUVTexture reading the PNG written beside the stage
    usd = export_usd(scene, tmp_path / "scene.usda")
    stage = Usd.Stage.Open(str(usd))
    files = []
    for prim in stage.Traverse():
        shader = UsdShade.Shader(prim)
        if shader and shader.GetIdAttr().Get() == "UsdUVTexture":
            files.append(shader.GetInput("file").Get().resolvedPath)
    assert len(files) == 1
    np.testing.assert_array_equal(np.asarray(Image.open(files[0]).convert("RGB")), checker())
    from scene_gen.export import node_name

    mesh_prim = stage.GetPrimAtPath(f"/World/{node_name(1, scene.elements[1])}")
    st = np.asarray(mesh_prim.GetAttribute("primvars:st").Get())
    np.testing.assert_allclose(st, asset.texture.uv, atol=1e-6)
    assert UsdShade.MaterialBindingAPI(mesh_prim).ComputeBoundMaterial()[0].GetPath().name.startswith("e001")
