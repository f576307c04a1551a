"""Small worlds, meshes and point clouds shared by the grasp tests (built here, no files needed)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import trimesh

from scene_gen.grasping.frames import grasp_pose
from scene_gen.grasping.gripper import ParallelJawGripper, measure_gripper
from scene_gen.grasping.world import GraspWorld, RigidObject, StaticBody

DOWN = (0.0, 0.0, -1.0)


def box_mesh(size=(0.05, 0.07, 0.1)) -> trimesh.Trimesh:
    """A box standing on z = 0, centred at x = y = 0."""
    m = trimesh.creation.box(size)
    m.apply_translation([0, 0, size[2] / 2])
    return m


def cylinder_mesh(radius=0.03, height=0.12, sections=32) -> trimesh.Trimesh:
    m = trimesh.creation.cylinder(radius=radius, height=height, sections=sections)
    m.apply_translation([0, 0, height / 2])
    return m


def rigid(mesh: trimesh.Trimesh, name="obj", mass=0.3, friction=0.6, at=(0.0, 0.0, 0.0), label="") -> RigidObject:
    T = np.eye(4)
    T[:3, 3] = at
    return RigidObject(name, ((mesh.vertices, mesh.faces),), T, mass=mass, friction=friction, label=label)


def single_world(mesh=None, ground=True, **kw) -> GraspWorld:
    return GraspWorld((rigid(mesh if mesh is not None else box_mesh(), **kw),), ground_height=0.0 if ground else None,
                      name="single")


def table_world(objects, top=0.75, half=(0.4, 0.3)) -> GraspWorld:
    """Objects on a table slab whose top is at z = `top` (the slab is a static convex hull)."""
    slab = trimesh.creation.box([2 * half[0], 2 * half[1], 0.04])
    slab.apply_translation([0, 0, top - 0.02])
    return GraspWorld(tuple(objects), statics=(StaticBody("table", ((slab.vertices, slab.faces),)),), ground_height=0.0,
                      name="table")


@lru_cache(maxsize=1)
def franka_like():
    """(GripperModel, GripperGeometry) of the default parametric gripper (measured once per process)."""
    model = ParallelJawGripper().model()
    return model, measure_gripper(model)


def top_down(x=0.0, y=0.0, z=0.08, closing=(1.0, 0.0, 0.0)) -> np.ndarray:
    return grasp_pose((x, y, z), DOWN, closing)


def surface_points(mesh: trimesh.Trimesh, n: int, seed: int = 0, T: np.ndarray | None = None,
                   skip_bottom: bool = True) -> np.ndarray:
    """Evenly spread surface samples (like a fused cloud; the face on the support left out)."""
    pts, faces = trimesh.sample.sample_surface_even(mesh, n, seed=seed)
    if skip_bottom:
        keep = mesh.face_normals[faces][:, 2] > -0.9
        pts = pts[keep]
    pts = np.asarray(pts, np.float64)
    if T is not None:
        pts = pts @ T[:3, :3].T + T[:3, 3]
    return pts


def plane_points(z: float, half: float = 0.25, step: float = 0.004, hole=None) -> np.ndarray:
    """A grid of points on z = const (a table top), without those inside the xy box `hole` ((x0, y0), (x1, y1))."""
    g = np.arange(-half, half + 1e-9, step)
    X, Y = np.meshgrid(g, g)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    if hole is not None:
        (x0, y0), (x1, y1) = hole
        inside = (pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)
        pts = pts[~inside]
    return pts
