"""The OpenGL renderer: pyrender offscreen (EGL or OSMesa), extra `gl`.

Two passes per camera:
* colour: vertex-coloured or textured meshes (pyrender's base-colour texture, nearest texel when
  magnified, repeat wrapping, UVs v up) with pyrender's physically based shading, under an ambient
  term and a headlight (a directional light at the camera) when the scene has no lights; with
  `Scene.lights`, under those lights (ambient `Scene.ambient`, one metallic-roughness material per
  face material). A light that casts shadows becomes a spot light pointing straight down with a
  `SPOT_CONE` half-angle (pyrender has shadow maps for spot lights, not point lights): inside the cone
  it is the point light, outside dark. Intensities are scaled by pi / 0.92 so a Lambert surface gets the
  ray caster's I cos / r^2 (pyrender's diffuse term is (1 - F) c_diff / pi, c_diff = 0.96 base).
  Vertex colours are decoded from sRGB (pyrender multiplies them in linear light and encodes the
  result with gamma 2.2, as it does with texels), so both show their colour up to a shading factor.
  (Earlier versions passed trimesh meshes with a material, which made pyrender drop the vertex colours,
  and an integer base-colour factor, which pyrender reads as 1/255: their colour images were grey.) Its depth buffer gives the z-depth.
* ids: an unlit pass in which every face carries its global face index + 1 as a 24-bit colour; the face
  index gives the instance id, the semantic id and the exact world-frame face normal of each pixel.
  pyrender's 4x multisampling is switched off (`_single_sample`): every pixel is sampled at its centre,
  so depth and ids are those of the surface through the pixel centre, as in the ray caster.

Pixel conventions: pyrender's window coordinate of a camera point is fx * x / z + cx with pixel
centres at half-integers, ours (OpenCV) at integers, so the GL camera gets cx + 0.5, cy + 0.5. The GL
camera looks down -z with +y up: T_world_from_gl = T_world_from_camera @ diag(1, -1, -1, 1).

Platform: PYOPENGL_PLATFORM (or else MUJOCO_GL) picks egl/osmesa; default egl. Under EGL, deleting a
pyrender renderer tears down the process's EGL display (and MuJoCo renderers with it), so offscreen
renderers are kept per image size for the life of the process.
"""

from __future__ import annotations

import os

import numpy as np

from scene_gen.geometry import SceneGeometry
from toolkit.contracts import Camera, RenderedView, Scene
from toolkit.conventions import IGNORE_LABEL
from toolkit.extras import require

GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
ZNEAR, ZFAR = 0.02, 50.0
AMBIENT = 0.35
SPOT_CONE = np.deg2rad(70.0)  # half-angle of the spot lights that stand in for shadow-casting point lights
PYRENDER_DIFFUSE = np.pi / 0.92  # pyrender intensity per unit of Light.intensity (see the module docstring)
_OFFSCREEN: dict[tuple[int, int], object] = {}


def _import_pyrender():
    platform = os.environ.get("PYOPENGL_PLATFORM") or os.environ.get("MUJOCO_GL") or "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", platform)
    os.environ.setdefault("PYGLET_HEADLESS", "1")
    if not hasattr(np, "infty"):  # pyrender 0.1.45 still uses np.infty, removed in numpy 2
        np.infty = np.inf
    pyrender = require("pyrender", "the OpenGL renderer")
    _single_sample(pyrender)
    return pyrender


def _single_sample(pyrender) -> None:
    """Make pyrender's main framebuffer single-sampled (it hard-codes 4x MSAA).

    With MSAA the depth it reads back is one sub-sample's (GL_NEAREST resolve), i.e. depth a fraction of a
    pixel away from the pixel centre, and ids blend at silhouettes. One sample per pixel, at its centre,
    is what a depth camera model and the ray caster need.
    """
    module = pyrender.renderer
    original = module.glRenderbufferStorageMultisample
    if getattr(original, "_tabletop_single_sample", False):
        return

    def storage(target, samples, internalformat, width, height):
        return original(target, 0, internalformat, width, height)

    storage._tabletop_single_sample = True
    module.glRenderbufferStorageMultisample = storage


def _offscreen(pyrender, width: int, height: int):
    key = (width, height)
    if key not in _OFFSCREEN:
        _OFFSCREEN[key] = pyrender.OffscreenRenderer(width, height)
    return _OFFSCREEN[key]


def _face_id_colors(n_faces: int, first: int) -> np.ndarray:
    """(n, 4) uint8 RGBA encoding ids first+1 .. first+n in 24 bits."""
    ids = np.arange(first + 1, first + n_faces + 1, dtype=np.uint32)
    rgba = np.empty((n_faces, 4), np.uint8)
    rgba[:, 0] = ids >> 16
    rgba[:, 1] = (ids >> 8) & 0xFF
    rgba[:, 2] = ids & 0xFF
    rgba[:, 3] = 255
    return rgba


class PyrenderRenderer:
    """Renders colour, z-depth, instance/semantic ids and normals of one scene with OpenGL."""

    name = "pyrender"

    def __init__(self, scene: Scene) -> None:
        self._pr = pr = _import_pyrender()
        self.geometry = g = SceneGeometry.from_scene(scene)
        n_total = int(g.face_offset[-1])
        if n_total >= (1 << 24) - 1:
            raise ValueError(f"scene has {n_total} faces; the id pass encodes at most {(1 << 24) - 2}")
        self._lights = tuple(scene.lights)
        ambient = float(scene.ambient) if self._lights else AMBIENT
        self._color_scene = pr.Scene(bg_color=[0, 0, 0, 0], ambient_light=[ambient] * 3)
        self._id_scene = pr.Scene(bg_color=[0, 0, 0, 0], ambient_light=[1.0, 1.0, 1.0])
        normals, instance_of_face, semantic_of_face = [], [], []
        textures = g._textures()
        for e, (v, f, c) in enumerate(zip(g.vertices, g.faces, g.vertex_colors, strict=True)):
            tri = v[f.astype(np.int64)]  # (F, 3, 3) unindexed corners: one colour per face
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
            self._color_scene.add(self._shaded_mesh(e, tri, n, f, c, textures[e]))
            normals.append(n.astype(np.float32))
            ids = np.repeat(_face_id_colors(len(f), int(g.face_offset[e])), 3, axis=0)
            prim = pr.Primitive(positions=tri.reshape(-1, 3), color_0=ids, mode=pr.constants.GLTF.TRIANGLES)
            self._id_scene.add(pr.Mesh([prim]))
            instance_of_face.append(np.full(len(f), g.instance_ids[e], np.int32))
            semantic_of_face.append(np.full(len(f), g.semantic_ids[e], np.int32))
        # lookup tables indexed by decoded id (0 = background colour = nothing hit)
        self._normal_lut = np.concatenate([np.zeros((1, 3), np.float32), *normals])
        self._instance_lut = np.concatenate([[IGNORE_LABEL], *instance_of_face]).astype(np.int32)
        self._semantic_lut = np.concatenate([[IGNORE_LABEL], *semantic_of_face]).astype(np.int32)
        self._light = pr.DirectionalLight(color=np.ones(3), intensity=3.0)
        self._n_ids = n_total
        self._flags = pr.RenderFlags.NONE
        for lt in self._lights:
            pose = np.eye(4)
            pose[:3, 3] = lt.position
            intensity = lt.intensity * PYRENDER_DIFFUSE
            if lt.shadows:
                light = pr.SpotLight(color=np.asarray(lt.color), intensity=intensity, innerConeAngle=SPOT_CONE - 1e-3,
                                     outerConeAngle=SPOT_CONE)
                self._flags |= pr.RenderFlags.SHADOWS_SPOT
            else:
                light = pr.PointLight(color=np.asarray(lt.color), intensity=intensity)
            self._color_scene.add(light, pose=pose)

    def _shaded_mesh(self, e: int, tri: np.ndarray, n: np.ndarray, f: np.ndarray, rgb: np.ndarray, texture):
        """pyrender mesh of element e: one primitive per face material, textured or vertex-coloured (flat normals)."""
        pr = self._pr
        from scene_gen.sensor.lighting import srgb_tables

        g = self.geometry
        mats, fm = g._materials()[e], g._face_materials()[e]
        tex = None
        if texture is not None:
            sampler = pr.Sampler(magFilter=pr.constants.GLTF.NEAREST, minFilter=pr.constants.GLTF.LINEAR_MIPMAP_LINEAR)
            tex = pr.Texture(source=np.ascontiguousarray(texture.image), source_channels="RGB", sampler=sampler)
            uv = texture.uv[f.astype(np.int64)]  # (F, 3, 2)
        else:
            col = srgb_tables()[0][rgb[f.astype(np.int64)]]  # (F, 3, 3) linear, as pyrender decodes texels
        prims = []
        for m in np.unique(fm):
            sel = fm == m
            mat = mats[int(m)]
            rough, metal = (mat.roughness, mat.metallic) if self._lights else (0.9, 0.0)
            material = pr.MetallicRoughnessMaterial(metallicFactor=metal, roughnessFactor=rough,
                                                    baseColorFactor=[1.0, 1.0, 1.0, 1.0], baseColorTexture=tex)
            kw = {"texcoord_0": uv[sel].reshape(-1, 2)} if tex is not None else {
                "color_0": np.concatenate([col[sel].reshape(-1, 3), np.ones((3 * int(sel.sum()), 1), np.float32)], 1)}
            prims.append(pr.Primitive(positions=tri[sel].reshape(-1, 3), normals=np.repeat(n[sel], 3, axis=0),
                                      material=material, mode=pr.constants.GLTF.TRIANGLES, **kw))
        return pr.Mesh(prims)

    def _camera_nodes(self, scene, camera: Camera, light: bool):
        pr, k = self._pr, camera.intrinsics
        cam = pr.IntrinsicsCamera(k.fx, k.fy, k.cx + 0.5, k.cy + 0.5, znear=ZNEAR, zfar=ZFAR)
        pose = camera.T_world_from_camera @ GL_FROM_CV
        nodes = [scene.add(cam, pose=pose)]
        if light and not self._lights:
            nodes.append(scene.add(self._light, pose=pose))
        return nodes

    def render(self, camera: Camera) -> RenderedView:
        pr, k = self._pr, camera.intrinsics
        r = _offscreen(pr, k.width, k.height)
        nodes = self._camera_nodes(self._color_scene, camera, light=True)
        try:
            color, depth = r.render(self._color_scene, flags=self._flags)
        finally:
            for n in nodes:
                self._color_scene.remove_node(n)
        nodes = self._camera_nodes(self._id_scene, camera, light=False)
        try:
            ids_rgb, _ = r.render(self._id_scene, flags=pr.RenderFlags.FLAT | pr.RenderFlags.SKIP_CULL_FACES)
        finally:
            for n in nodes:
                self._id_scene.remove_node(n)
        rgb = ids_rgb.astype(np.uint32)
        ids = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
        ids[ids > self._n_ids] = 0  # cannot happen single-sampled; guards the lookup tables
        depth = np.asarray(depth, np.float32)
        hit = (ids > 0) & (depth > 0)
        ids[~hit] = 0
        depth = np.where(hit, depth, np.float32(0.0))
        color = np.where(hit[..., None], color[..., :3], 0).astype(np.uint8)
        return RenderedView(
            camera=camera,
            color=color,
            depth=depth,
            instance=self._instance_lut[ids],
            semantic=self._semantic_lut[ids],
            normal=self._normal_lut[ids],
        )
