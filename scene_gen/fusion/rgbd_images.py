"""Moved to `loaders.rgbd.images` (training reads single RGB-D frames too, and may import only toolkit and
loaders); this module re-exports every name it had, so `scene_gen.fusion.rgbd_images.X` keeps working."""

from loaders.rgbd import images as _moved
from loaders.rgbd.images import *  # noqa: F403

globals().update({k: v for k, v in vars(_moved).items() if not k.startswith("__")})
