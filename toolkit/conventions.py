"""The project's conventions, stated once. `docs/conventions.md` explains each in prose.

Units and frames
    * Lengths in metres, angles in radians, masses in kilograms, time in seconds.
    * World frame: right-handed, z up (gravity is -z), the table top's centre is at x = y = 0 and
      the floor at z = 0.
    * Poses are 4x4 float64 homogeneous matrices named `T_<to>_from_<from>`: `T_world_from_camera`
      maps a point given in camera coordinates to world coordinates (p_w = T @ p_c).

Cameras (OpenCV)
    * Camera axes: +x right, +y down, +z forward (the optical axis).
    * Pixel (u, v) has its centre at integer coordinates: column u, row v; the principal point
      (cx, cy) is in the same pixel units. A camera point (x, y, z) projects to
      u = fx * x / z + cx, v = fy * y / z + cy.
    * Depth images are float32 z-depth in metres (distance along the optical axis, not along the
      ray); 0.0 means "no measurement" (there is no NaN in a depth image).
    * Colour images are uint8 RGB, shape (H, W, 3).

Labels
    * In memory, a semantic label is a raw TO-Scene id (tabletop 41-93 without 91, NYU40 ids for
      background) or IGNORE_LABEL (-1). Training indices (0-51 etc.) come only from label maps.
    * Instance id 0 is background (table, floor, anything not an object); objects are 1..K.
    * In TO-Scene files, a point far from every surface is written with semantic id 0
      ("unannotated") and instance 0.

Grasps
    * A grasp is a (4, 4) pose `T_world_from_grasp` (or `T_mesh_from_grasp`) of the grasp frame: origin at
      the tool centre point midway between the pads' contact surfaces, +z the approach direction (palm to
      fingertips), +x the closing axis (the pads face each other along x), +y = z x x. Turning it by pi
      about z swaps the fingers. Other conventions convert by a fixed right-multiplied rotation
      (`scene_gen.grasping.frames.T_theirs_from_ours`).

Seeds
    * Every random choice is drawn from a `numpy.random.Generator` derived from an explicit seed
      with `toolkit.seeding`; nothing reads global random state.
"""

from __future__ import annotations

from typing import Final

#: Semantic / training label that means "ignore this point" in memory.
IGNORE_LABEL: Final[int] = -1
#: Instance id of everything that is not an object instance.
BACKGROUND_INSTANCE: Final[int] = 0
#: Raw semantic id written for points that match no surface ("unannotated" in ScanNet/NYU40).
UNANNOTATED_ID: Final[int] = 0
#: Value that marks an invalid depth pixel.
INVALID_DEPTH: Final[float] = 0.0
#: Gravity direction in the world frame.
WORLD_UP: Final[tuple[float, float, float]] = (0.0, 0.0, 1.0)
#: The TO-Scene training-label value for "ignore" used by the dataset's own loaders.
TOSCENE_IGNORE_INDEX: Final[int] = 255
