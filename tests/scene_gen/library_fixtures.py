"""A mesh library laid out as real ones ship (YCB converted for MuJoCo, scanned-object folders).

    SRC/LICENSE
    SRC/<id>_<name>/textured.obj + textured.mtl + texture_map.png     the visual mesh, UV-textured
    SRC/<id>_<name>/textured_coacd_<k>.stl                            convex collision pieces
    SRC/<id>_<name>/model.xml                                         MJCF: inertial mass, friction
    SRC/<id>_<name>/google_16k/textured.obj                           a second, finer scan of the same object
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

#: (folder, visual mesh maker, MJCF mass in kg); sizes like the real objects.
OBJECTS = (
    ("003_cracker_box", lambda: trimesh.creation.box((0.06, 0.158, 0.21)), 0.411),
    ("025_mug", lambda: trimesh.creation.cylinder(0.04, 0.09, sections=32), 0.118),
    ("011_banana", lambda: trimesh.creation.capsule(0.12, 0.018), 0.066),
)
LICENSE = "CC BY 4.0 (test library, tabletop-toolkit tests)"


def checker_image(n: int = 16, colors=((220, 40, 40), (40, 40, 220))) -> Image.Image:
    """An n x n two-colour checkerboard, one texel per square."""
    ij = np.indices((n, n)).sum(0) % 2
    return Image.fromarray(np.where(ij[..., None] == 0, np.array(colors[0], np.uint8), np.array(colors[1], np.uint8)))


def pieces_of(mesh: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    """Two boxes splitting the mesh's bounding box along y: convex pieces that cover it."""
    lo, hi = mesh.bounds
    mid = (lo[1] + hi[1]) / 2
    return [trimesh.creation.box(bounds=[lo, [hi[0], mid, hi[2]]]), trimesh.creation.box(bounds=[[lo[0], mid, lo[2]], hi])]


def write_real_library(src: Path, offset=(0.3, -0.2, 0.05)) -> dict[str, dict]:
    """Write the library; every mesh is placed off-origin by `offset` (as scans are), so import must move
    the shipped pieces with the visual mesh. Returns per object: mass and the pieces' bounds in file frame."""
    src.mkdir(parents=True, exist_ok=True)
    (src / "LICENSE").write_text(LICENSE + "\n")
    truth = {}
    for k, (name, make, mass) in enumerate(OBJECTS):
        folder = src / name
        folder.mkdir()
        mesh = make()
        mesh.apply_translation(offset)
        rng = np.random.default_rng(k)
        textured = mesh.copy()
        textured.visual = trimesh.visual.TextureVisuals(uv=rng.uniform(0, 1, (len(mesh.vertices), 2)), image=checker_image())
        textured.export(folder / "textured.obj")
        (folder / "google_16k").mkdir()
        textured.export(folder / "google_16k" / "textured.obj")
        pieces = pieces_of(mesh)
        for i, piece in enumerate(pieces):
            piece.export(folder / f"textured_coacd_{i}.stl")
        meshes = "".join(f'<mesh file="textured_coacd_{i}.stl"/>' for i in range(len(pieces)))
        geoms = "".join(f'<geom mesh="textured_coacd_{i}" friction="0.7 0.005 0.0001"/>' for i in range(len(pieces)))
        (folder / "model.xml").write_text(
            f'<mujoco model="{name}"><asset><mesh file="textured.obj"/>{meshes}</asset><worldbody>'
            f'<body name="{name}"><inertial pos="0 0 0" mass="{mass}" diaginertia="1e-4 1e-4 1e-4"/>'
            f'<geom mesh="textured" class="visual" contype="0" conaffinity="0"/>{geoms}</body></worldbody></mujoco>')
        truth[name] = {"mass": mass, "bounds": np.array([p.bounds for p in pieces]), "mesh_bounds": mesh.bounds}
    return truth
