"""One interface over the renderers: `make_renderer(name, scene).render(camera) -> RenderedView`.

* `raycast`: Open3D ray casting (Embree), no OpenGL; always available.
* `pyrender`: OpenGL through EGL or OSMesa (extra `gl`); lit colour, the same depth, ids and normals.

Both give colour (uint8 RGB), z-depth (float32 m, 0 = nothing), instance and semantic ids and world
normals per pixel, for the same OpenCV pinhole camera (see toolkit.conventions).
"""

from __future__ import annotations

from typing import Protocol

from toolkit.contracts import Camera, RenderedView, Scene
from toolkit.errors import ConfigError

RENDERER_NAMES = ("raycast", "pyrender")


class Renderer(Protocol):
    name: str

    def render(self, camera: Camera) -> RenderedView: ...


def make_renderer(name: str, scene: Scene) -> Renderer:
    """The renderer called `name` for `scene` (MissingExtraError if its extra is not installed)."""
    if name == "raycast":
        from scene_gen.sensor.raycast import RaycastRenderer

        return RaycastRenderer(scene)
    if name == "pyrender":
        from scene_gen.sensor.gl import PyrenderRenderer

        return PyrenderRenderer(scene)
    raise ConfigError(f"config: unknown renderer {name!r}; available: {', '.join(RENDERER_NAMES)}")
