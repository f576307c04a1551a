"""The OpenGL renderer: pyrender offscreen (EGL or OSMesa), extra `gl`.

Two passes per camera:
* colour: vertex-coloured meshes under an ambient term and a headlight (a directional light at the
  camera) with pyrender's physically based shading; its depth buffer gives the z-depth.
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
        trimesh = require("trimesh", "the OpenGL renderer")
        self.geometry = g = SceneGeometry.from_scene(scene)
        n_total = int(g.face_offset[-1])
        if n_total >= (1 << 24) - 1:
            raise ValueError(f"scene has {n_total} faces; the id pass encodes at most {(1 << 24) - 2}")
        self._color_scene = pr.Scene(bg_color=[0, 0, 0, 0], ambient_light=[AMBIENT] * 3)
        self._id_scene = pr.Scene(bg_color=[0, 0, 0, 0], ambient_light=[1.0, 1.0, 1.0])
        material = pr.MetallicRoughnessMaterial(metallicFactor=0.0, roughnessFactor=0.9, baseColorFactor=[1, 1, 1, 1])
        normals, instance_of_face, semantic_of_face = [], [], []
        for e, (v, f, c) in enumerate(zip(g.vertices, g.faces, g.vertex_colors, strict=True)):
            tm = trimesh.Trimesh(v.astype(np.float64), f.astype(np.int64), vertex_colors=c, process=False)
            self._color_scene.add(pr.Mesh.from_trimesh(tm, material=material, smooth=False))
            tri = v[f.astype(np.int64)]  # (F, 3, 3) unindexed corners: one colour per face
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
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

    def _camera_nodes(self, scene, camera: Camera, light: bool):
        pr, k = self._pr, camera.intrinsics
        cam = pr.IntrinsicsCamera(k.fx, k.fy, k.cx + 0.5, k.cy + 0.5, znear=ZNEAR, zfar=ZFAR)
        pose = camera.T_world_from_camera @ GL_FROM_CV
        nodes = [scene.add(cam, pose=pose)]
        if light:
            nodes.append(scene.add(self._light, pose=pose))
        return nodes

    def render(self, camera: Camera) -> RenderedView:
        pr, k = self._pr, camera.intrinsics
        r = _offscreen(pr, k.width, k.height)
        nodes = self._camera_nodes(self._color_scene, camera, light=True)
        try:
            color, depth = r.render(self._color_scene)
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
