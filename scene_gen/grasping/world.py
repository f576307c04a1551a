"""The MuJoCo world a grasp trial runs in, built from plain data with `mujoco.MjSpec`.

Input (`GraspWorld`): rigid objects (convex collision hulls in their own frame, pose, mass, friction,
optional centre of mass and inertia), static bodies (convex hulls in the world frame: a table, ...) and
an optional ground plane. Output (`GraspSim`): a compiled model and its data with a floating gripper:

    grasp_base   a body whose frame is the grasp frame (`scene_gen.grasping.frames`); its pose in the world is
                 set per trial (model.body_pos / body_quat, no recompilation), and three slide joints
                 along its own x, y, z carry the gripper, each driven by a position actuator (a stiff
                 "arm"). Orientation is held exactly. Every gripper body is gravity-compensated.
    gripper      the `GripperModel`'s root body, attached below grasp_base at inv(T_root_from_grasp).
    objects      free bodies, colliding through their hulls with `condim` contacts (torsional and
                 rolling friction when 6).
    statics      fixed hull geoms; ground: a plane.

Contact settings that hold grasps: elliptic friction cones, impratio > 1, pads with priority and
condim 4 (so their friction and condim win over the object's), Newton solver, implicitfast integration.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from scene_gen.grasping.frames import invert, quat_wxyz
from scene_gen.grasping.gripper import GripperGeometry, GripperModel, keep_mujoco_log_out_of_cwd
from toolkit.errors import ContractError

Hull = tuple[np.ndarray, np.ndarray]

#: Height (m) the gripper waits at between trials, far from everything (so settled objects can sleep).
_PARKED = 1000.0


@contextmanager
def quiet_mujoco():
    """Silence MuJoCo's warnings (printed and Python ones) inside the block; restores the handler after.

    Used where MuJoCo warns about an expected, harmless state (an object touching the gripper cannot
    start asleep, so it stays awake)."""
    import mujoco

    old = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: None)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        mujoco.set_mju_user_warning(old)


def _hulls(owner: str, hulls) -> tuple[Hull, ...]:
    out = []
    for k, (v, f) in enumerate(hulls):
        v = np.ascontiguousarray(v, np.float64)
        f = np.ascontiguousarray(f, np.int32)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.all(np.isfinite(v)):
            raise ContractError(f"{owner}.hulls[{k}]: vertices must be (V >= 4, 3) finite floats, got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4 or f.min() < 0 or f.max() >= len(v):
            raise ContractError(f"{owner}.hulls[{k}]: faces must be (F >= 4, 3) indices into its vertices")
        v.setflags(write=False)
        f.setflags(write=False)
        out.append((v, f))
    if not out:
        raise ContractError(f"{owner}: needs at least one collision hull")
    return tuple(out)


@dataclass(frozen=True, eq=False)
class RigidObject:
    """A free object of the world.

    Attributes:
        name: unique name ("obj3").
        hulls: convex parts (vertices (V, 3) float64 metres, faces (F, 3) int32) in the object frame.
        T_world_from_object: (4, 4) float64 pose.
        mass: kg (> 0).  friction: sliding friction coefficient (>= 0).
        center_of_mass: (3,) metres in the object frame, or None (then MuJoCo derives it and the inertia
            from the hulls at uniform density).
        inertia: (3, 3) kg m^2 about the centre of mass, object axes, or None (derived from the hulls).
        label: class name for reports.  instance_id: instance id in the scene (0 if none).
    """

    name: str
    hulls: tuple[Hull, ...]
    T_world_from_object: np.ndarray
    mass: float
    friction: float = 0.6
    center_of_mass: np.ndarray | None = None
    inertia: np.ndarray | None = None
    label: str = ""
    instance_id: int = 0

    def __post_init__(self) -> None:
        owner = f"RigidObject({self.name!r})"
        object.__setattr__(self, "hulls", _hulls(owner, self.hulls))
        T = np.asarray(self.T_world_from_object, np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or np.abs(T[:3, :3].T @ T[:3, :3] - np.eye(3)).max() > 1e-6:
            raise ContractError(f"{owner}.T_world_from_object must be a finite rigid 4x4 pose")
        object.__setattr__(self, "T_world_from_object", T)
        if not self.mass > 0:
            raise ContractError(f"{owner}.mass must be > 0 kg, got {self.mass}")
        if not self.friction >= 0:
            raise ContractError(f"{owner}.friction must be >= 0, got {self.friction}")
        if (self.center_of_mass is None) != (self.inertia is None):
            raise ContractError(f"{owner}: give both center_of_mass and inertia, or neither")
        if self.inertia is not None:
            inertia = np.asarray(self.inertia, np.float64).reshape(3, 3)
            if np.linalg.eigvalsh(0.5 * (inertia + inertia.T)).min() <= 0:
                raise ContractError(f"{owner}.inertia must be symmetric positive definite")
            object.__setattr__(self, "inertia", inertia)
            object.__setattr__(self, "center_of_mass", np.asarray(self.center_of_mass, np.float64).reshape(3))
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "friction", float(self.friction))

    def world_vertices(self) -> np.ndarray:
        """(V, 3) all hull vertices in the world frame."""
        v = np.concatenate([h[0] for h in self.hulls])
        return v @ self.T_world_from_object[:3, :3].T + self.T_world_from_object[:3, 3]


@dataclass(frozen=True, eq=False)
class StaticBody:
    """A fixed body: convex hulls (V, 3) / (F, 3) given in the world frame, with a friction coefficient."""

    name: str
    hulls: tuple[Hull, ...]
    friction: float = 0.6

    def __post_init__(self) -> None:
        object.__setattr__(self, "hulls", _hulls(f"StaticBody({self.name!r})", self.hulls))


@dataclass(frozen=True, eq=False)
class GraspWorld:
    """Everything a trial needs besides the gripper.

    Attributes:
        objects: the free objects (at least one).  statics: fixed bodies (a table's hull, ...).
        ground_height: z (m) of an infinite ground plane, or None for no plane.
        name: for reports (a scene id).
        settled: the objects are at rest in their poses (a settled scene): they may then start asleep
            (`SimSettings.sleep`) and stay still until something touches them.
    """

    objects: tuple[RigidObject, ...]
    statics: tuple[StaticBody, ...] = ()
    ground_height: float | None = None
    name: str = ""
    settled: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", tuple(self.objects))
        object.__setattr__(self, "statics", tuple(self.statics))
        names = [o.name for o in self.objects] + [s.name for s in self.statics]
        if not self.objects:
            raise ContractError(f"GraspWorld({self.name!r}): needs at least one object")
        if len(set(names)) != len(names):
            raise ContractError(f"GraspWorld({self.name!r}): object and static names must be unique, got {names}")

    def index_of(self, name_or_instance: str | int) -> int:
        """Index in `objects` of an object given by name or by instance id; ContractError if absent."""
        for k, o in enumerate(self.objects):
            if (isinstance(name_or_instance, str) and o.name == name_or_instance) or \
                    (not isinstance(name_or_instance, str) and o.instance_id == int(name_or_instance)):
                return k
        raise ContractError(f"GraspWorld({self.name!r}) has no object {name_or_instance!r}")


@dataclass(frozen=True)
class SimSettings:
    """Physics of the trial world.

    Attributes:
        timestep: s.  iterations / ls_iterations: Newton solver iterations.  impratio: friction-to-normal
        impedance ratio (> 1 resists slip).  solref_timeconst: contact stiffness time constant (s) of
        objects and statics (>= 2 timesteps).  object_condim: 3, 4 or 6 for object contacts.
        torsional / rolling: object torsional and rolling friction (m).  multiccd: several contact points
        per convex pair (steadier grasps on flat faces, slower).  arm_frequency (Hz), arm_damping_ratio,
        arm_force_limit (N): the floating base's position servo.  sleep: the objects of a settled world
        start asleep and wake when something awake touches them.  max_hull_vertices: MuJoCo keeps at most this
        many vertices of each hull (-1: all); narrow-phase cost grows with the vertex count.
    """

    timestep: float = 0.002
    iterations: int = 100
    ls_iterations: int = 50
    impratio: float = 3.0
    solref_timeconst: float = 0.006
    object_condim: int = 4
    torsional: float = 0.005
    rolling: float = 0.0005
    multiccd: bool = True
    arm_frequency: float = 12.0
    arm_damping_ratio: float = 1.0
    arm_force_limit: float = 400.0
    sleep: bool = True
    max_hull_vertices: int = 64

    def __post_init__(self) -> None:
        if not 1e-4 <= self.timestep <= 0.01:
            raise ContractError(f"SimSettings.timestep must be in [1e-4, 0.01] s, got {self.timestep}")
        if self.solref_timeconst < 2 * self.timestep - 1e-12:
            raise ContractError("SimSettings.solref_timeconst must be at least two timesteps")
        if self.object_condim not in (3, 4, 6):
            raise ContractError(f"SimSettings.object_condim must be 3, 4 or 6, got {self.object_condim}")
        if self.impratio < 1 or self.iterations < 1 or self.ls_iterations < 1:
            raise ContractError("SimSettings: impratio >= 1 and iterations >= 1 are required")
        if self.max_hull_vertices != -1 and self.max_hull_vertices < 4:
            raise ContractError("SimSettings.max_hull_vertices must be -1 (all) or >= 4")


@dataclass
class GraspSim:
    """A compiled trial world (not picklable: each process builds its own from the plain inputs).

    Index attributes refer to the compiled model: base (grasp_base body), slide_qpos / slide_dof (3
    each), arm_act (3 actuators), grip_act, pads_left / pads_right (pad geom ids by side, sides as
    measured), gripper_geom (bool mask over geoms), geom_object (object index per geom, -1 if none),
    obj_body, obj_qpos (7 qpos addresses' start per object), open_qpos ((qpos address, value) of the
    gripper's joints when open), pad_friction (the pads' own friction rows), and the measured geometry.
    A reset (mj_resetData) puts every object at its pose in the world (the model's qpos0).
    option_notes: what became of each `<option>` setting the gripper's MJCF makes (`merge_options`).
    dof_lever: (nv,) metres per unit of each dof's velocity at the fastest point of its body: 1 for a
    sliding dof, the body's radius about its joint for a rotating one (so |qvel| x dof_lever bounds
    the speed of the body's surface, in m/s).
    """

    world: GraspWorld
    gripper: GripperModel
    geometry: GripperGeometry
    settings: SimSettings
    model: object
    data: object
    base: int
    slide_qpos: np.ndarray
    slide_dof: np.ndarray
    arm_act: np.ndarray
    grip_act: int
    pads_left: np.ndarray
    pads_right: np.ndarray
    gripper_geom: np.ndarray
    geom_object: np.ndarray
    obj_body: np.ndarray
    obj_qpos: np.ndarray
    open_qpos: tuple[tuple[int, float], ...]
    pad_friction: np.ndarray
    obj_vertices: tuple[np.ndarray, ...] = field(default=())
    option_notes: tuple[str, ...] = ()
    dof_lever: np.ndarray | None = None


def _add_hull_geoms(spec, body, prefix: str, hulls, friction: float, condim: int, solref, torsional: float,
                    rolling: float, masses=None, max_hull_vertices: int = -1) -> None:
    import mujoco

    for h, (v, f) in enumerate(hulls):
        mesh = f"{prefix}_hull{h}"
        m = spec.add_mesh(name=mesh, uservert=v.reshape(-1).tolist(), userface=f.reshape(-1).tolist())
        m.maxhullvert = max_hull_vertices
        kw = {}
        if masses is not None:
            kw["mass"] = float(masses[h])
        body.add_geom(name=mesh, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh, condim=condim,
                      friction=[friction, torsional, rolling], solref=list(solref), **kw)


def _hull_volume(v: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    try:
        return float(ConvexHull(v).volume)
    except Exception:  # flat or degenerate part: give it a sliver of the mass
        return 1e-9


def build_sim(world: GraspWorld, gripper: GripperModel, geometry: GripperGeometry,
              settings: SimSettings = SimSettings()) -> GraspSim:
    """Compile `world` with `gripper` mounted on the floating grasp base (see the module docstring)."""
    import mujoco

    keep_mujoco_log_out_of_cwd()
    spec = mujoco.MjSpec()
    spec.modelname = world.name or "grasp_world"
    opt = spec.option
    opt.timestep = settings.timestep
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = settings.impratio
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = settings.iterations
    opt.ls_iterations = settings.ls_iterations
    if not settings.multiccd:  # MuJoCo 4 finds several contacts per convex pair unless told not to
        opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MULTICCD)
    if settings.sleep:
        opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    solref = (settings.solref_timeconst, 1.0)
    wb = spec.worldbody
    if world.ground_height is not None:
        wb.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], pos=[0, 0, world.ground_height],
                    condim=settings.object_condim, friction=[0.6, settings.torsional, settings.rolling], solref=list(solref))
    for s in world.statics:
        _add_hull_geoms(spec, wb, f"static_{s.name}", s.hulls, s.friction, settings.object_condim, solref,
                        settings.torsional, settings.rolling, max_hull_vertices=settings.max_hull_vertices)
    for o in world.objects:
        T = o.T_world_from_object
        body = wb.add_body(name=f"object_{o.name}", pos=T[:3, 3], quat=quat_wxyz(T[:3, :3]))
        body.add_freejoint(name=f"object_{o.name}_free")
        if settings.sleep and world.settled:  # settled objects start asleep; a touch by an awake body wakes them
            body.sleep = mujoco.mjtSleepPolicy.mjSLEEP_INIT
        masses = None
        if o.inertia is not None:
            body.explicitinertial = True
            body.mass = o.mass
            body.ipos = o.center_of_mass
            J = o.inertia
            body.fullinertia = [J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]
            masses = np.zeros(len(o.hulls))
        else:
            vols = np.array([_hull_volume(v) for v, _ in o.hulls])
            masses = o.mass * vols / vols.sum()
        _add_hull_geoms(spec, body, f"object_{o.name}", o.hulls, o.friction, settings.object_condim, solref,
                        settings.torsional, settings.rolling, masses, settings.max_hull_vertices)

    base = wb.add_body(name="grasp_base", pos=[0.0, 0.0, _PARKED])
    base.explicitinertial = True
    base.mass = 1e-3
    base.inertia = [1e-6, 1e-6, 1e-6]
    base.gravcomp = 1.0
    if settings.sleep:
        base.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
    for k, axis in enumerate(("x", "y", "z")):
        ax = [0.0, 0.0, 0.0]
        ax[k] = 1.0
        base.add_joint(name=f"base_slide_{axis}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=ax, armature=0.0)
    child = gripper.spec()
    notes = merge_options(spec, child, gripper)
    if gripper.assets:  # the gripper's mesh / texture bytes: attaching keeps the file names, not the files
        spec.assets = {**dict(spec.assets), **dict(gripper.assets)}
    T_base_from_root = invert(gripper.T_root_from_grasp)
    frame = base.add_frame(pos=T_base_from_root[:3, 3], quat=quat_wxyz(T_base_from_root[:3, :3]))
    root = child.body(gripper.root_body)
    try:
        mounted = frame.attach_body(root, "gripper/", "")
    except Exception as exc:
        raise ContractError(f"gripper {gripper.name!r}: cannot mount its body {gripper.root_body!r}: {exc}") from exc
    # the frame alone places the root body (its own pose in the gripper's file is already in T_root_from_grasp)
    mounted.pos = [0.0, 0.0, 0.0]
    mounted.quat = [1.0, 0.0, 0.0, 0.0]
    mounted.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    for b in spec.bodies:
        if b.name.startswith("gripper/"):
            b.gravcomp = 1.0
    mass = geometry.mass + 1e-3
    w = 2 * np.pi * settings.arm_frequency
    kp, kv = mass * w * w, 2 * settings.arm_damping_ratio * mass * w
    for axis in ("x", "y", "z"):
        act = spec.add_actuator(name=f"base_servo_{axis}", target=f"base_slide_{axis}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = kp
        act.biasprm[:3] = [0, -kp, -kv]
        act.forcelimited = 1
        act.forcerange = [-settings.arm_force_limit, settings.arm_force_limit]
    try:
        with quiet_mujoco():
            model = spec.compile()
            data = mujoco.MjData(model)
    except Exception as exc:
        raise ContractError(f"cannot compile the grasp world {world.name!r}: {exc}") from exc
    return _index(world, gripper, geometry, settings, model, data, notes)


#: `<option>` attributes the trial world owns: the gripper's value is reported and not used.
_WORLD_OWNS = ("gravity", "wind", "magnetic", "density", "viscosity", "cone", "o_margin", "o_solref", "o_solimp",
               "o_friction", "flag")
#: attributes taken from the gripper's MJCF when it sets them (they tune its own contacts and drive).
_GRIPPER_KEEPS = ("impratio", "integrator", "solver", "iterations", "ls_iterations", "noslip_iterations",
                  "tolerance", "ls_tolerance", "noslip_tolerance", "ccd_iterations", "ccd_tolerance", "jacobian")


def merge_options(world_spec, gripper_spec, gripper: GripperModel) -> tuple[str, ...]:
    """Carry the gripper MJCF's own `<option>` settings into the trial world; one note per setting.

    Attached grippers lose their options (MuJoCo keeps the parent's), so: `timestep` -> the smaller of
    the two; `impratio`, solver, iterations, integrator and tolerances -> the gripper's; gravity,
    cone (elliptic: needed to hold grasps), overrides and flags -> the world's, reported as a conflict.
    Both specs end with the same options, so attaching raises no conflict.
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(gripper.xml)
    except ET.ParseError:
        return ()
    given: dict[str, str] = {}
    for el in root.iter("option"):
        given.update(el.attrib)
        if el.find("flag") is not None:
            given["flag"] = " ".join(f"{k}={v}" for k, v in el.find("flag").attrib.items())
    notes = []
    wo, go = world_spec.option, gripper_spec.option
    for key, text in sorted(given.items()):
        if key == "timestep":
            t = min(float(wo.timestep), float(go.timestep))
            notes.append(f"timestep: gripper {float(go.timestep):g}, world {float(wo.timestep):g}; kept {t:g} (the smaller)")
            wo.timestep = t
        elif key in _GRIPPER_KEEPS:
            old = getattr(wo, key)
            setattr(wo, key, getattr(go, key))
            notes.append(f"{key}: kept the gripper's {text} (world default {old})")
        elif key in _WORLD_OWNS:
            notes.append(f"{key}: the gripper asks for {text}; conflict, the trial world keeps its own")
        else:
            notes.append(f"{key}: the gripper's {text} is not used by the trial world")
    for key in [a for a in dir(wo) if not a.startswith("_") and not callable(getattr(wo, a))]:
        try:
            setattr(go, key, getattr(wo, key))
        except Exception:  # read-only attribute
            pass
    return tuple(notes)


def _index(world, gripper, geometry, settings, model, data, notes=()) -> GraspSim:
    import mujoco

    base = model.body("grasp_base").id
    slide_j = [model.joint(f"base_slide_{a}").id for a in "xyz"]
    slide_qpos = np.array([model.jnt_qposadr[j] for j in slide_j])
    slide_dof = np.array([model.jnt_dofadr[j] for j in slide_j])
    arm_act = np.array([model.actuator(f"base_servo_{a}").id for a in "xyz"])
    grip_act = model.actuator(f"gripper/{gripper.actuator}").id
    pad_ids = np.array([model.geom(f"gripper/{g}").id for g in gripper.pad_geoms])
    gripper_root = model.body(f"gripper/{gripper.root_body}").id
    gripper_geom = np.zeros(model.ngeom, bool)
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        while b > 0 and b != gripper_root:
            b = model.body_parentid[b]
        gripper_geom[g] = b == gripper_root
    geom_object = np.full(model.ngeom, -1, np.int64)
    obj_body = np.empty(len(world.objects), np.int64)
    obj_qpos = np.empty(len(world.objects), np.int64)
    for k, o in enumerate(world.objects):
        b = model.body(f"object_{o.name}").id
        obj_body[k] = b
        obj_qpos[k] = model.jnt_qposadr[model.body_jntadr[b]]
        geom_object[model.geom_bodyid == b] = k
    # which side each pad is on: its centre's x in the grasp frame (with the base at the origin, open)
    mujoco.mj_resetData(model, data)
    open_qpos = tuple((int(model.jnt_qposadr[model.joint(f"gripper/{n}").id]), float(v)) for n, v in geometry.open_joints)
    for adr, v in open_qpos:
        data.qpos[adr] = v
    mujoco.mj_kinematics(model, data)
    R = data.xmat[base].reshape(3, 3)
    x_local = (data.geom_xpos[pad_ids] - data.xpos[base]) @ R
    left = pad_ids[x_local[:, 0] > 0]
    right = pad_ids[x_local[:, 0] <= 0]
    if not len(left) or not len(right):
        raise ContractError(f"gripper {gripper.name!r}: its pads must lie on both sides of the grasp frame's x axis")
    mujoco.mj_resetData(model, data)
    verts = tuple(np.concatenate([h[0] for h in o.hulls]) for o in world.objects)
    lever = np.ones(model.nv)
    for j in range(model.njnt):
        jt, adr, b = int(model.jnt_type[j]), int(model.jnt_dofadr[j]), int(model.jnt_bodyid[j])
        geoms = np.flatnonzero(model.geom_bodyid == b)
        anchor = model.jnt_pos[j] if jt != mujoco.mjtJoint.mjJNT_FREE else model.body_ipos[b]
        r = max((float(np.linalg.norm(model.geom_pos[g] - anchor) + model.geom_rbound[g]) for g in geoms), default=0.1)
        if jt == mujoco.mjtJoint.mjJNT_FREE:
            lever[adr + 3:adr + 6] = r
        elif jt == mujoco.mjtJoint.mjJNT_BALL:
            lever[adr:adr + 3] = r
        elif jt == mujoco.mjtJoint.mjJNT_HINGE:
            lever[adr] = r
    return GraspSim(world=world, gripper=gripper, geometry=geometry, settings=settings, model=model, data=data,
                    base=base, slide_qpos=slide_qpos, slide_dof=slide_dof, arm_act=arm_act, grip_act=grip_act,
                    pads_left=left, pads_right=right, gripper_geom=gripper_geom, geom_object=geom_object,
                    obj_body=obj_body, obj_qpos=obj_qpos, open_qpos=open_qpos,
                    pad_friction=model.geom_friction[pad_ids].copy(), obj_vertices=verts, option_notes=tuple(notes),
                    dof_lever=lever)
