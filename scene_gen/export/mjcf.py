"""Scene -> MuJoCo MJCF: static background, free-floating objects with CoACD collision hulls.

Layout: `PATH` is the XML file; every mesh is an OBJ file in `PATH.parent/<stem>_assets/`, which the
XML names through `<compiler meshdir="<stem>_assets">`. MuJoCo resolves `meshdir` against the XML's
own folder, so the model loads from any working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from loaders.names import show, unsafe_reason
from scene_gen.export._common import check_output_file, is_object, rigid_properties, safe_class_name
from toolkit.contracts import Scene, SceneElement
from toolkit.errors import ConfigError, ContractError
from toolkit.io import ensure_writable_dir, write_text_atomic
from toolkit.taxonomy import class_name

#: Geom groups: MuJoCo's viewer shows groups 0-2 by default, so collision hulls (3) are hidden.
VISUAL_GROUP = 1
COLLISION_GROUP = 3
#: Torsional and rolling friction of every geom (MuJoCo's defaults); sliding friction is per class.
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION = 0.0001
#: Hull parts with less volume than this (m^3) are dropped: MuJoCo refuses degenerate meshes.
MIN_HULL_VOLUME = 1e-10


def body_name(index: int, element: SceneElement) -> str:
    """`obj<instance>_<class name>` for objects, `bg<index>_<class name>` for background elements."""
    cls = safe_class_name(element.class_id)
    return f"obj{element.instance_id}_{cls}" if is_object(element) else f"bg{index}_{cls}"


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """A Wavefront OBJ (vertices at full double precision, 1-based triangle faces); deterministic."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(vertices, np.float64).tolist()]
    lines += [f"f {a} {b} {c}" for a, b, c in (np.asarray(faces, np.int64) + 1).tolist()]
    return "\n".join(lines) + "\n"


def rotation_to_quat(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) unit quaternion of a rotation matrix, with w >= 0."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, np.float64).reshape(9))
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def _hull_volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return abs(float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0)


def build_spec(scene: Scene, assets_dirname: str, cache=None, preset: str = "fast"):
    """(MjSpec, {file name: OBJ text}) of `scene`; mesh files are named relative to `assets_dirname`."""
    import mujoco

    from scene_gen.assets.collision import DecompositionCache, convex_hull_parts
    from scene_gen.assets.collision import preset as decomposition_preset

    settings = decomposition_preset(preset)
    cache = cache if isinstance(cache, DecompositionCache) else DecompositionCache(cache)
    spec = mujoco.MjSpec()
    spec.modelname = f"tabletop_{scene.scene_id}"
    spec.compiler.meshdir = assets_dirname
    spec.compiler.degree = False
    spec.option.timestep = 0.002
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.nuser_body = 2  # body_user = (instance_id, class_id)
    spec.add_text(name="tabletop:scene", data=f"scene_id={scene.scene_id};seed={int(scene.seed)}")
    files: dict[str, str] = {}

    for index, element in enumerate(scene.elements):
        name = body_name(index, element)
        T = element.T_world_from_object
        body = spec.worldbody.add_body(name=name, pos=T[:3, 3].tolist(), quat=rotation_to_quat(T[:3, :3]).tolist())
        body.userdata = [float(element.instance_id), float(element.class_id)]
        spec.add_numeric(name=f"{name}:ids", data=[float(element.instance_id), float(element.class_id)])
        spec.add_text(name=f"{name}:class_name", data=class_name(element.class_id))
        props = rigid_properties(element)
        friction = [props.friction, TORSIONAL_FRICTION, ROLLING_FRICTION]

        if is_object(element):
            body.add_freejoint(name=f"{name}:free")
            body.explicitinertial = True
            body.mass = props.mass
            body.ipos = props.com.tolist()
            inertia = props.inertia
            body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]

        if is_object(element):
            hulls = ([(p.vertices, p.faces) for p in element.asset.collision] if element.asset.collision
                     else cache.decompose(element.asset.vertices, element.asset.faces, settings).hulls)
        else:  # background parts (table top, legs, floor, chair parts) are convex: their hull is exact
            hulls = convex_hull_parts(element.asset.vertices, element.asset.faces)
        k = 0
        for hv, hf in hulls:
            if len(hv) < 4 or _hull_volume(hv, hf) < MIN_HULL_VOLUME:
                continue
            mesh_name = f"{name}:hull{k:02d}"
            files[f"{name}_hull{k:02d}.obj"] = obj_text(hv, hf)
            spec.add_mesh(name=mesh_name, file=f"{name}_hull{k:02d}.obj")
            body.add_geom(name=f"{name}:col{k:02d}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name,
                          group=COLLISION_GROUP, contype=1, conaffinity=1, friction=friction,
                          rgba=[0.5, 0.5, 0.5, 1.0])
            k += 1

        rgba = np.append(element.asset.vertex_colors.astype(np.float64).mean(axis=0) / 255.0, 1.0)
        vis_mesh = f"{name}:visual"
        files[f"{name}_visual.obj"] = obj_text(element.asset.vertices, element.asset.faces)
        spec.add_mesh(name=vis_mesh, file=f"{name}_visual.obj", inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
        body.add_geom(name=f"{name}:visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=vis_mesh,
                      group=VISUAL_GROUP, contype=0, conaffinity=0, density=0.0,
                      rgba=[round(float(x), 6) for x in rgba])
    # Compile from memory: `to_xml` needs the meshes, and nothing may be written before it succeeds.
    spec.assets = {name: text.encode() for name, text in files.items()}
    return spec, files


def check_mjcf_name(path: str | os.PathLike[str]) -> None:
    """ConfigError (before anything is written) when the file's stem cannot name its `<stem>_assets` mesh
    folder: MuJoCo writes that name into the XML as UTF-8 text, so it must be printable UTF-8 without
    separators or control characters."""
    stem = Path(path).stem
    why = unsafe_reason(f"{stem}_assets")
    if why is not None:
        raise ConfigError(f"--out {show(path)}: an MJCF file's mesh folder is named after its stem, and that {why}")


def export_mjcf(scene: Scene, path: str | os.PathLike[str], cache=None, preset: str = "fast") -> Path:
    """Write `scene` as an MJCF model at `path` plus its meshes in `<stem>_assets/` beside it.

    - Background elements (table, floor) are static bodies (no joint) at their poses.
    - Each object is a body named `obj<instance>_<class name>` with a free joint, placed at
      `T_world_from_object` (MuJoCo quaternions are w, x, y, z).
    - Collision: the element's CoACD convex parts (`DecompositionCache`, preset `preset`; `cache` is a
      DecompositionCache or a cache root folder, default `$TABLETOP_CACHE/coacd`), as mesh geoms in
      group 3 with contype = conaffinity = 1 and the class's sliding friction (`class_physics`).
    - Visual: one mesh geom (group 1, contype = conaffinity = 0), rgba = the mean vertex colour.
    - Mass and inertia are explicit (`<inertial>`: mass, centre of mass, full inertia) from
      `physical_properties` with the class density, so MuJoCo computes nothing from the geoms.
    - Labels: `body_user` = (instance_id, class_id) on every body, and in `<custom>` a numeric
      `<body>:ids` = (instance_id, class_id) and a text `<body>:class_name`.

    Files are written atomically (meshes first, the XML last); stale `.obj` files left in the assets
    folder by an earlier export are removed. Returns `path`.
    """
    check_mjcf_name(path)
    path = check_output_file(path)
    assets_dirname = f"{path.stem}_assets"
    spec, files = build_spec(scene, assets_dirname, cache=cache, preset=preset)
    try:
        xml = spec.to_xml()
    except ValueError as exc:  # a compile error (e.g. a degenerate mesh) is a bug or a bad asset
        raise ContractError(f"{path}: MuJoCo cannot compile the exported model: {exc}") from exc
    assets = ensure_writable_dir(path.parent / assets_dirname)
    for name, text in files.items():
        write_text_atomic(assets / name, text)
    for old in sorted(assets.glob("*.obj")):
        if old.name not in files:
            old.unlink()
    write_text_atomic(path, xml)
    return path
