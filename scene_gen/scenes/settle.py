"""Settling a composed scene with MuJoCo physics.

The model is built in memory with `mujoco.MjSpec`:
    floor       a plane at z = 0 (when the scene has a floor) or nothing
    background  static bodies; each collides through its convex hull (for a table that is the
                block under its top, which collides like the table for everything on the top)
    objects     free bodies at their composed poses, colliding through their collision hulls
                (`collision_hulls`), with mass and inertia from the class density
Then it simulates until every object has been at rest for `rest_time` seconds, or until
`max_time`. Objects that fell off the table are removed. The final poses are written back
into a new Scene, and the state is checked: penetration depth, speeds, support and NaN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from scene_gen.assets.collision import DecompositionCache, convex_hull_parts, preset
from scene_gen.assets.physics import asset_physical_properties
from toolkit.contracts import MeshAsset, Scene
from toolkit.taxonomy import FLOOR_ID, class_name


@dataclass(frozen=True)
class SettleSettings:
    """Attributes:
    timestep: physics step (s).  max_time: simulated-time cap (s).  rest_speed: an object is at rest
    below this linear speed (m/s) and `rest_spin` angular speed (rad/s), both averaged over a window
    of `rest_time` seconds.  collision: "auto" (the asset's shipped convex parts; without them one convex
    hull when the mesh is nearly convex, CoACD otherwise), "convex", or a CoACD preset name ("fast", "default", "fine").
    convex_ratio: "auto" uses one hull when volume / hull volume is at least this.
    solref_timeconst: contact stiffness time constant (s); smaller = stiffer, less penetration.
    fell_margin: an object whose lowest point ends lower than the table top minus this (m) has fallen.
    """

    timestep: float = 0.002
    max_time: float = 5.0
    rest_speed: float = 1e-3
    rest_spin: float = 0.02
    rest_time: float = 0.2
    collision: str = "auto"
    convex_ratio: float = 0.9
    solref_timeconst: float = 0.004
    fell_margin: float = 0.02


@dataclass(frozen=True, eq=False)
class SettleReport:
    """Outcome of settling.

    Attributes:
        scene: the settled scene (fallen objects removed, poses updated).
        removed: asset names of objects that fell off the table.
        at_rest: whether every object came to rest before max_time.
        sim_time: simulated seconds.  wall_time: seconds it took.  steps: physics steps.
        max_penetration: deepest contact penetration at the end (m, >= 0).
        max_speed: highest object speed at the end (m/s): centre-of-mass displacement over the last
            `rest_time` window divided by its length.
        unsupported: asset names of objects touching nothing at the end.
        finite: no NaN/inf anywhere in the final state.
    """

    scene: Scene
    removed: tuple[str, ...]
    at_rest: bool
    sim_time: float
    wall_time: float
    steps: int
    max_penetration: float
    max_speed: float
    unsupported: tuple[str, ...]
    finite: bool

    def problems(self, max_penetration: float = 0.002, max_speed: float = 1e-3) -> list[str]:
        """Why this scene is not valid (empty when it is)."""
        out = []
        if not self.finite:
            out.append("non-finite state")
        if not self.at_rest:
            out.append(f"not at rest after {self.sim_time:.2f} s")
        if self.max_penetration > max_penetration:
            out.append(f"penetration {self.max_penetration * 1e3:.2f} mm > {max_penetration * 1e3:.1f} mm")
        if self.max_speed >= max_speed:
            out.append(f"speed {self.max_speed * 1e3:.2f} mm/s >= {max_speed * 1e3:.1f} mm/s")
        if self.unsupported:
            out.append(f"unsupported objects: {', '.join(self.unsupported)}")
        return out


#: Torsional and rolling friction coefficients (m) of object contacts (condim 6). Without rolling
#: friction a round pencil or a fruit lying on the table rolls for ever on an ideal plane.
TORSIONAL = 0.005
ROLLING = 0.001

#: An object whose centre is this far below the table top has fallen off (for the rest check).
FALLEN_DEPTH = 0.05


def collision_hulls(asset: MeshAsset, settings: SettleSettings, cache: DecompositionCache | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex parts (vertices, faces) in the asset frame used for the asset's collisions.

    "auto": the asset's own convex parts when it ships them (`asset.collision`: procedural generators,
    libraries imported with hulls), else one hull for a nearly convex mesh, else CoACD ("fast").
    "convex": one hull. A preset name: CoACD with that preset, whatever the asset ships.
    """
    mode = settings.collision
    if mode == "convex":
        return convex_hull_parts(asset.vertices, asset.faces)
    if mode == "auto" and asset.collision:
        return [_part_hull(p.vertices, p.faces) for p in asset.collision]
    if mode == "auto":
        mesh = trimesh.Trimesh(asset.vertices, asset.faces, process=False)
        if mesh.is_watertight and mesh.volume > 0 and mesh.volume >= settings.convex_ratio * mesh.convex_hull.volume:
            return convex_hull_parts(asset.vertices, asset.faces)
        mode = "fast"
    cache = cache or DecompositionCache()
    return list(cache.decompose(asset.vertices, asset.faces, preset(mode)).hulls)


def _part_hull(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A shipped convex part as (vertices, faces); faces recomputed as its hull when it has none."""
    if len(faces) == 0:
        return convex_hull_parts(vertices, np.zeros((0, 3), np.int64))[0]
    return np.asarray(vertices, np.float64), np.asarray(faces, np.int32)


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    import mujoco

    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, np.float64).reshape(-1))
    return q


def _pose_from(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    import mujoco

    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = pos
    return T


def build_spec(scene: Scene, settings: SettleSettings, cache: DecompositionCache | None = None):
    """(MjSpec, object body names in scene.objects order)."""
    import mujoco

    spec = mujoco.MjSpec()
    spec.option.timestep = settings.timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    solref = [settings.solref_timeconst, 1.0]
    world = spec.worldbody
    for k, element in enumerate(scene.background):
        if element.class_id == FLOOR_ID:
            world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], solref=solref)
            continue
        ((verts, faces),) = convex_hull_parts(element.asset.vertices, element.asset.faces)
        mesh_name = f"bg{k}_hull"
        spec.add_mesh(name=mesh_name, uservert=verts.reshape(-1).tolist(), userface=faces.reshape(-1).tolist())
        T = element.T_world_from_object
        world.add_geom(name=f"bg{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, pos=T[:3, 3],
                       quat=_quat_wxyz(T[:3, :3]), solref=solref)
    names = []
    for obj in scene.objects:
        cls = class_name(obj.class_id)
        props, _ = asset_physical_properties(obj.asset, cls)
        T = obj.T_world_from_object
        name = f"obj{obj.instance_id}"
        body = world.add_body(name=name, pos=T[:3, 3], quat=_quat_wxyz(T[:3, :3]))
        body.add_freejoint()
        inertia = np.asarray(props.inertia)
        body.explicitinertial = True
        body.mass = props.mass
        body.ipos = props.center_of_mass
        body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        for h, (verts, faces) in enumerate(collision_hulls(obj.asset, settings, cache)):
            mesh_name = f"{name}_hull{h}"
            spec.add_mesh(name=mesh_name, uservert=verts.reshape(-1).tolist(), userface=np.asarray(faces).reshape(-1).tolist())
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, friction=[props.friction, TORSIONAL, ROLLING],
                          solref=solref, mass=0, density=0, condim=6)
        names.append(name)
    return spec, names


def settle(scene: Scene, settings: SettleSettings = SettleSettings(), cache: DecompositionCache | None = None) -> SettleReport:
    """Simulate `scene` until at rest (or the time cap); drop fallen objects; check the final state."""
    import mujoco

    t_wall = time.perf_counter()
    spec, names = build_spec(scene, settings, cache)
    model = spec.compile()
    data = mujoco.MjData(model)
    body_ids = [model.body(n).id for n in names]
    max_steps = int(np.ceil(settings.max_time / settings.timestep))
    check_every = 5
    window = max(1, int(np.ceil(settings.rest_time / (settings.timestep * check_every))))  # checks per window
    history: list[tuple[np.ndarray, np.ndarray]] = []  # (centre of mass (n, 3), orientation (n, 4)) per check
    at_rest = False
    steps = 0
    window_speed = np.zeros(len(body_ids))
    while steps < max_steps:
        mujoco.mj_step(model, data, nstep=check_every)
        steps += check_every
        if not body_ids:
            at_rest = True
            break
        com = data.xipos[body_ids].copy()
        quat = data.xquat[body_ids].copy()
        if not np.all(np.isfinite(com)):
            break
        history.append((com, quat))
        if len(history) <= window:
            continue
        old_com, old_quat = history[-1 - window]
        del history[: -window - 1]
        seconds = window * check_every * settings.timestep
        # Speeds are averaged over the window: resting contacts chatter (velocities flicker at a few mm/s
        # while nothing moves), so instantaneous velocities would call a still scene moving.
        window_speed = np.linalg.norm(com - old_com, axis=1) / seconds
        window_spin = 2.0 * np.arccos(np.clip(np.abs(np.sum(quat * old_quat, axis=1)), 0.0, 1.0)) / seconds
        # objects whose centre is well below the top have fallen off: they are removed, so they may roll on
        on_table = data.xpos[body_ids, 2] > scene.table_top_height - FALLEN_DEPTH
        if not np.any(on_table) or (window_speed[on_table].max() < settings.rest_speed
                                    and window_spin[on_table].max() < settings.rest_spin):
            at_rest = True
            break
    mujoco.mj_forward(model, data)
    finite = bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)))

    kept, removed, speeds = [], [], []
    supported_bodies = set()
    penetration = 0.0
    for i in range(data.ncon):
        c = data.contact[i]
        penetration = max(penetration, -float(c.dist))
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        supported_bodies.update((int(b1), int(b2)))
    unsupported = []
    for obj, b, v in zip(scene.objects, body_ids, window_speed, strict=True):
        T = _pose_from(data.xpos[b].copy(), data.xquat[b].copy())
        lowest = float((obj.asset.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min())
        if not finite or lowest < scene.table_top_height - settings.fell_margin:
            removed.append(obj.asset.name)
            continue
        if b not in supported_bodies:
            unsupported.append(obj.asset.name)
        speeds.append(float(v))
        kept.append(replace(obj, T_world_from_object=_orthonormal(T)))
    settled = replace(scene, objects=tuple(kept))
    return SettleReport(
        scene=settled, removed=tuple(removed), at_rest=at_rest, sim_time=steps * settings.timestep,
        wall_time=time.perf_counter() - t_wall, steps=steps, max_penetration=penetration,
        max_speed=max(speeds, default=0.0), unsupported=tuple(unsupported), finite=finite,
    )


def _orthonormal(T: np.ndarray) -> np.ndarray:
    """Re-orthonormalise the rotation (MuJoCo's quaternions are unit to ~1e-9; the contract checks 1e-6)."""
    U, _, Vt = np.linalg.svd(T[:3, :3])
    out = T.copy()
    out[:3, :3] = U @ Vt
    return out
