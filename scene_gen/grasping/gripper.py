"""Grippers as the grasp stages see them, and a parametric parallel-jaw gripper built with MjSpec.

`GripperModel` is the one description every gripper ends up as (this parametric one and any MJCF
gripper through `scene_gen.grasping.mjcf_gripper`): the gripper's MJCF text (plus mesh assets), which
actuator opens and closes it and with which control values, which geoms are its pads, and where
our grasp frame (`scene_gen.grasping.frames`) sits on its root body. It is plain, picklable data, so
worker processes rebuild the same MuJoCo model from it.

`measure_gripper` runs the gripper alone in MuJoCo (open, then closed) and returns its
`GripperGeometry`: axis-aligned boxes of every collision geom in the grasp frame with the gripper
fully open, the pad region and the measured opening. The planner checks candidates against those
boxes, so both kinds of gripper are planned for from their real geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scene_gen.grasping.frames import invert
from toolkit.errors import ContractError


@dataclass(frozen=True, eq=False)
class GripperModel:
    """A gripper ready to be put into a MuJoCo world.

    Attributes:
        name: human-readable name.
        xml: MJCF text of the gripper alone; `root_body` is a child of its worldbody (no joint of its
            own: the validator mounts it on a floating base).
        assets: (file name, bytes) pairs the XML refers to (meshes); empty when it refers to none.
        root_body: the gripper's base body.
        actuator: the actuator that opens and closes the fingers.
        ctrl_open / ctrl_close: its control values for fully open and fully closed.
        pad_geoms: the geoms that touch a grasped object (at least one on each side of the closing axis).
        T_root_from_grasp: (4, 4) pose of our grasp frame in the root body's frame (metres).
        force_limit: if set, the actuator's force range becomes [-force_limit, force_limit] (N, in the
            actuator's own units: a tendon or gear scales it at the pads).
        pad_friction: if set, the pads' sliding friction coefficient (else the XML's).
        servo_kp: if set and the actuator is a position servo (affine bias -kp * length), its stiffness
            becomes this (gain scaled alike, so each control value keeps its target); a weak servo then
            saturates at `force_limit` instead of squeezing with kp x (remaining error).
        squeeze_force: the pad force (N per side) `force_limit` and `servo_kp` were chosen for, if any
            (the spec file's `squeeze_force`; `measure_gripper` reports what it measures).

    Geoms without a name get "geom<k>" (k: their index in the file) in every spec made from the
    XML (`parse_gripper_xml`), so unnamed geoms (Menagerie's) can be pads.
    """

    name: str
    xml: str
    root_body: str
    actuator: str
    ctrl_open: float
    ctrl_close: float
    pad_geoms: tuple[str, ...]
    T_root_from_grasp: np.ndarray
    assets: tuple[tuple[str, bytes], ...] = ()
    force_limit: float | None = None
    pad_friction: float | None = None
    servo_kp: float | None = None
    squeeze_force: float | None = None

    def __post_init__(self) -> None:
        T = np.asarray(self.T_root_from_grasp, np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ContractError(f"GripperModel({self.name!r}).T_root_from_grasp must be a finite 4x4 pose")
        R = T[:3, :3]
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise ContractError(f"GripperModel({self.name!r}).T_root_from_grasp has no proper rotation")
        object.__setattr__(self, "T_root_from_grasp", T)
        if len(self.pad_geoms) < 2:
            raise ContractError(f"GripperModel({self.name!r}).pad_geoms must name at least two geoms")
        if self.force_limit is not None and not self.force_limit > 0:
            raise ContractError(f"GripperModel({self.name!r}).force_limit must be > 0 N")
        object.__setattr__(self, "pad_geoms", tuple(self.pad_geoms))
        object.__setattr__(self, "assets", tuple((str(k), bytes(v)) for k, v in self.assets))

    def spec(self):
        """A fresh `mujoco.MjSpec` of the gripper alone (force limit and pad friction applied; the pads get
        priority >= 1 and condim >= 4, so their friction and torsional friction govern their contacts)."""
        spec = parse_gripper_xml(self.xml, dict(self.assets), self.name)
        if spec.body(self.root_body) is None:
            raise ContractError(f"gripper {self.name!r}: no body named {self.root_body!r}")
        act = spec.actuator(self.actuator)
        if act is None:
            raise ContractError(f"gripper {self.name!r}: no actuator named {self.actuator!r}")
        if self.force_limit is not None:
            act.forcelimited = 1
            act.forcerange = [-self.force_limit, self.force_limit]
        if self.servo_kp is not None:
            kp_old = -float(act.biasprm[1])
            if not kp_old > 0:
                raise ContractError(f"gripper {self.name!r}: actuator {self.actuator!r} is not a position servo "
                                    "(bias -kp x length), so its stiffness cannot be set")
            act.gainprm[0] = float(act.gainprm[0]) * self.servo_kp / kp_old
            act.biasprm[1] = -self.servo_kp
        for g in self.pad_geoms:
            geom = spec.geom(g)
            if geom is None:
                raise ContractError(f"gripper {self.name!r}: no pad geom named {g!r}")
            # the pads' contact parameters win over the object's, with at least torsional friction
            geom.priority = max(int(geom.priority), 1)
            geom.condim = max(int(geom.condim), 4)
            if self.pad_friction is not None:
                fr = list(geom.friction)
                geom.friction = [self.pad_friction, fr[1], fr[2]]
        return spec


def _log_mujoco_warning(msg: str) -> None:
    import logging

    logging.getLogger("mujoco").warning("MuJoCo: %s", msg)


def keep_mujoco_log_out_of_cwd() -> None:
    """Route MuJoCo's warnings to the Python logger "mujoco" instead of its default handler, which
    prints them and appends them to MUJOCO_LOG.TXT in the working directory. Installed only where no
    handler is set (a user's own handler is kept); idempotent."""
    import mujoco

    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log_mujoco_warning)


def parse_gripper_xml(xml: str, assets: dict[str, bytes] | None = None, name: str = "gripper"):
    """A `mujoco.MjSpec` of gripper MJCF text (mesh/texture bytes from `assets`), unnamed geoms named.

    Every geom without a name gets "geom<k>" (k: its index among the spec's geoms, i.e. file order),
    unless that name is taken; the same XML always gives the same names.
    """
    import mujoco

    keep_mujoco_log_out_of_cwd()
    try:
        spec = mujoco.MjSpec.from_string(xml, assets=dict(assets)) if assets else mujoco.MjSpec.from_string(xml)
    except Exception as exc:  # MuJoCo raises ValueError with its parser's message
        raise ContractError(f"gripper {name!r}: MuJoCo cannot read its MJCF: {exc}") from exc
    taken = {g.name for g in spec.geoms if g.name}
    for k, g in enumerate(spec.geoms):
        if not g.name and f"geom{k}" not in taken:
            g.name = f"geom{k}"
    return spec


@dataclass(frozen=True)
class ParallelJawGripper:
    """A parametric parallel-jaw gripper (defaults: the Franka Emika hand). Lengths in metres.

    Defaults and their sources (docs/grasping.md): 80 mm stroke and 70 N continuous grasp force
    (Franka's hand datasheet: 140 N peak, 70 N continuous); 0.73 kg; pads 17 x 17 mm, the contact face of
    the fingertip pad box `fingertip_pad_collision_1` (half size 0.0085 x 0.004 x 0.0085 m) of MuJoCo
    Menagerie's franka_emika_panda model, made from Franka's CAD (the earlier default was 20 x 20 mm).

    Geometry in the grasp frame (origin at the TCP between the pads' centres, +z approach, +x closing):
    each pad is a box `pad_thickness` x `pad_width` x `pad_length` (x, y, z) whose inner face is at
    x = +-gap/2, centred at y = z = 0; behind it the finger, a box `finger_thickness` x `finger_width`
    running from the palm (at z = -(finger_length - pad_length / 2 - tip_length)) to the fingertip
    (z = pad_length / 2 + tip_length); the palm is a box `palm_size` (x, y, z) above the fingers.

    The fingers move symmetrically (a joint equality) on slides driven through one position actuator on
    the gap (a fixed tendon q_left + q_right): control 0 closes, `max_opening` opens. The actuator's
    force is limited to `force_limit` (N), so each pad squeezes a grasped object with that force; the
    finger joints' damping caps the closing speed at `closing_speed` (m/s of gap).

    Attributes:
        max_opening: largest gap between the pads (m).  force_limit: squeeze force (N).
        mass: the whole gripper's mass (kg), of which `finger_mass` per finger.
        pad_friction: sliding friction of the pads; pad_torsional: their torsional friction (m).
        pad_solref: contact (timeconst s, dampratio) of the pads (MuJoCo raises a timeconst below two
            timesteps to two timesteps).
        finger_armature: reflected inertia of each finger's drive (kg); it keeps the light fingers from
            sinking into what they squeeze.
    """

    name: str = "parallel_jaw"
    max_opening: float = 0.08
    finger_length: float = 0.054
    finger_width: float = 0.02
    finger_thickness: float = 0.008
    pad_length: float = 0.017
    pad_width: float = 0.017
    pad_thickness: float = 0.004
    tip_length: float = 0.004
    palm_size: tuple[float, float, float] = (0.2, 0.06, 0.06)
    mass: float = 0.73
    finger_mass: float = 0.02
    force_limit: float = 70.0
    closing_speed: float = 0.2
    pad_friction: float = 1.0
    pad_torsional: float = 0.01
    pad_solref: tuple[float, float] = (0.004, 1.0)
    palm_friction: float = 0.5
    finger_armature: float = 0.2

    def __post_init__(self) -> None:
        positive = ("max_opening", "finger_length", "finger_width", "finger_thickness", "pad_length", "pad_width",
                    "pad_thickness", "mass", "finger_mass", "force_limit", "closing_speed")
        for key in positive:
            if not float(getattr(self, key)) > 0:
                raise ContractError(f"ParallelJawGripper.{key} must be > 0, got {getattr(self, key)!r}")
        if min(self.tip_length, self.pad_friction, self.pad_torsional, self.finger_armature) < 0:
            raise ContractError("ParallelJawGripper: tip_length, pad_friction, pad_torsional, finger_armature must be >= 0")
        if self.finger_length <= self.pad_length + self.tip_length:
            raise ContractError("ParallelJawGripper.finger_length must exceed pad_length + tip_length")
        if self.pad_width > self.finger_width + 1e-12:
            raise ContractError("ParallelJawGripper.pad_width must not exceed finger_width")
        if len(self.palm_size) != 3 or min(self.palm_size) <= 0:
            raise ContractError("ParallelJawGripper.palm_size must be three sizes > 0")
        if self.palm_size[0] < self.max_opening + 2 * (self.pad_thickness + self.finger_thickness):
            raise ContractError("ParallelJawGripper.palm_size[0] must span the open fingers")
        if 2 * self.finger_mass >= self.mass:
            raise ContractError("ParallelJawGripper.mass must exceed twice finger_mass")

    @property
    def palm_z(self) -> float:
        """z of the palm's lower face in the grasp frame (negative: behind the TCP)."""
        return -(self.finger_length - self.pad_length / 2 - self.tip_length)

    def spec(self):
        """The gripper alone as a `mujoco.MjSpec` (root body "hand", its frame = the grasp frame)."""
        import mujoco

        spec = mujoco.MjSpec()
        spec.modelname = self.name
        box = mujoco.mjtGeom.mjGEOM_BOX
        hand = spec.worldbody.add_body(name="hand")
        px, py, pz = self.palm_size
        palm_mass = self.mass - 2 * self.finger_mass
        hand.add_geom(name="palm", type=box, size=[px / 2, py / 2, pz / 2], pos=[0, 0, self.palm_z - pz / 2],
                      mass=palm_mass, friction=[self.palm_friction, 0.005, 0.0001], rgba=[0.3, 0.3, 0.35, 1])
        z_tip = self.pad_length / 2 + self.tip_length
        f_len = z_tip - self.palm_z
        damping = 2.0 * self.force_limit / self.closing_speed
        for side, sign in (("left", 1.0), ("right", -1.0)):
            finger = hand.add_body(name=f"{side}_finger")
            finger.add_joint(name=f"{side}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[sign, 0, 0],
                             range=[0.0, self.max_opening / 2], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                             damping=damping, armature=self.finger_armature)
            finger.add_geom(name=f"{side}_pad", type=box,
                            size=[self.pad_thickness / 2, self.pad_width / 2, self.pad_length / 2],
                            pos=[sign * self.pad_thickness / 2, 0, 0], mass=0.1 * self.finger_mass,
                            priority=1, condim=4, friction=[self.pad_friction, self.pad_torsional, 0.0001],
                            solref=list(self.pad_solref), rgba=[0.15, 0.15, 0.15, 1])
            finger.add_geom(name=f"{side}_finger", type=box,
                            size=[self.finger_thickness / 2, self.finger_width / 2, f_len / 2],
                            pos=[sign * (self.pad_thickness + self.finger_thickness / 2), 0, (z_tip + self.palm_z) / 2],
                            mass=0.9 * self.finger_mass, friction=[self.palm_friction, 0.005, 0.0001],
                            rgba=[0.8, 0.8, 0.82, 1])
        spec.add_exclude(bodyname1="left_finger", bodyname2="right_finger")
        eq = spec.add_equality(name="symmetric", type=mujoco.mjtEq.mjEQ_JOINT, name1="left_slide", name2="right_slide")
        eq.data[:5] = [0, 1, 0, 0, 0]
        tendon = spec.add_tendon(name="gap")
        tendon.wrap_joint("left_slide", 1.0)
        tendon.wrap_joint("right_slide", 1.0)
        act = spec.add_actuator(name="grip", target="gap", trntype=mujoco.mjtTrn.mjTRN_TENDON)
        kp = self.force_limit / 0.002  # saturates at the force limit 2 mm before reaching the target gap
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = kp
        act.biasprm[:3] = [0, -kp, 0]
        act.ctrllimited = 1
        act.ctrlrange = [0.0, self.max_opening]
        act.forcelimited = 1
        act.forcerange = [-self.force_limit, self.force_limit]
        return spec

    def model(self) -> GripperModel:
        """This gripper as a `GripperModel` (its MJCF text, control values and pad names)."""
        return GripperModel(name=self.name, xml=self.spec().to_xml(), root_body="hand", actuator="grip",
                            ctrl_open=self.max_opening, ctrl_close=0.0, pad_geoms=("left_pad", "right_pad"),
                            T_root_from_grasp=np.eye(4))


@dataclass(frozen=True, eq=False)
class GripperGeometry:
    """The gripper's collision geometry in the grasp frame, fully open (as measured in MuJoCo).

    Attributes:
        boxes: (K, 2, 3) float64 axis-aligned boxes (min corner, max corner) in the grasp frame, metres,
            one per collision geom.
        kinds: (K,) "pad", "finger" (moves with the fingers) or "palm".
        opening: gap between the pads' inner faces when fully open (m).
        closed_gap: gap when closed on nothing (m).
        pad_y, pad_z: (min, max) of the pads' common contact area in the grasp frame (m).
        pad_x: (right pad inner face x, left pad inner face x) when open.
        mass: total mass (kg).
        open_joints: (joint name, value) of the gripper's joints when fully open.
        centre_gap_open / centre_gap_closed: distance along x between the mean centres of the left and the
            right pads, open and closed on nothing (m); a trial measures its gap the same way.
        names: geom names of `boxes`.
        squeeze: measured pad force (N): the mean over the two fingers of the summed contact normal
            forces on a fixed probe block half as wide as the opening, closed on with `ctrl_close`.
        actuator_length: the grip actuator's length (its transmission's units), open and closed on nothing.
    """

    boxes: np.ndarray
    kinds: tuple[str, ...]
    opening: float
    closed_gap: float
    pad_y: tuple[float, float]
    pad_z: tuple[float, float]
    pad_x: tuple[float, float]
    mass: float
    open_joints: tuple[tuple[str, float], ...] = ()
    centre_gap_open: float = 0.0
    centre_gap_closed: float = 0.0
    names: tuple[str, ...] = field(default=())
    squeeze: float = float("nan")
    actuator_length: tuple[float, float] = (float("nan"), float("nan"))

    @property
    def radius(self) -> float:
        """Radius (m) of a ball about the TCP that holds every box."""
        corners = np.abs(self.boxes).max(axis=1)
        return float(np.linalg.norm(corners, axis=1).max())


def _geom_boxes_in(model, data, frame: np.ndarray, geom_ids) -> np.ndarray:
    """(K, 2, 3) axis-aligned boxes in `frame` (world pose of that frame) of the geoms' local AABBs."""
    Tinv = invert(frame)
    out = np.empty((len(geom_ids), 2, 3))
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], np.float64)
    for k, g in enumerate(geom_ids):
        c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = c + signs * h
        R = data.geom_xmat[g].reshape(3, 3)
        world = local @ R.T + data.geom_xpos[g]
        pts = world @ Tinv[:3, :3].T + Tinv[:3, 3]
        out[k, 0], out[k, 1] = pts.min(axis=0), pts.max(axis=0)
    return out


def _run_to_rest(model, data, ctrl_index: int, ctrl: float, max_time: float = 3.0) -> None:
    import mujoco

    data.ctrl[ctrl_index] = ctrl
    steps = int(max_time / model.opt.timestep)
    for _ in range(0, steps, 20):
        mujoco.mj_step(model, data, nstep=20)
        if model.nv == 0 or np.abs(data.qvel).max() < 1e-5:
            break
    mujoco.mj_forward(model, data)


def measure_gripper(gripper: GripperModel) -> GripperGeometry:
    """Simulate `gripper` alone (fixed base, no gravity, no contacts): open, then closed; its `GripperGeometry`."""
    import mujoco

    spec = gripper.spec()
    spec.option.gravity = [0, 0, 0]
    # alone, the fixed root counts as the world, so MuJoCo would not filter its contacts with its own fingers
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        model = spec.compile()
    except Exception as exc:
        raise ContractError(f"gripper {gripper.name!r}: MuJoCo cannot compile it: {exc}") from exc
    data = mujoco.MjData(model)
    root = model.body(gripper.root_body).id
    act = model.actuator(gripper.actuator).id
    mujoco.mj_forward(model, data)
    T_world_root = np.eye(4)
    T_world_root[:3, :3] = data.xmat[root].reshape(3, 3)
    T_world_root[:3, 3] = data.xpos[root]
    frame = T_world_root @ gripper.T_root_from_grasp
    geoms = [g for g in range(model.ngeom)
             if (model.geom_contype[g] or model.geom_conaffinity[g]) and _in_subtree(model, model.geom_bodyid[g], root)]
    pad_ids = []
    for name in gripper.pad_geoms:
        pad_ids.append(model.geom(name).id)
    moving = {b for b in range(model.nbody) if _has_joint_between(model, b, root)}

    _run_to_rest(model, data, act, gripper.ctrl_open)
    open_joints = tuple((model.joint(j).name, float(data.qpos[model.jnt_qposadr[j]]))
                        for j in range(model.njnt) if model.jnt_type[j] in (2, 3))  # slide and hinge joints
    centre_open = _centre_gap(data, frame, pad_ids)
    boxes = _geom_boxes_in(model, data, frame, geoms)
    kinds = tuple("pad" if g in pad_ids else ("finger" if model.geom_bodyid[g] in moving else "palm") for g in geoms)
    names = tuple(model.geom(g).name or f"geom{g}" for g in geoms)
    pad_boxes = _geom_boxes_in(model, data, frame, pad_ids)
    opening, pad_x = _gap(pad_boxes, gripper.name, "open")
    (ylo, yhi), (zlo, zhi) = pad_region(pad_boxes, gripper.name)
    len_open = float(data.actuator_length[act])
    _run_to_rest(model, data, act, gripper.ctrl_close)
    len_closed = float(data.actuator_length[act])
    closed, _ = _gap(_geom_boxes_in(model, data, frame, pad_ids), gripper.name, "closed", allow_overlap=True)
    centre_closed = _centre_gap(data, frame, pad_ids)
    if closed >= opening - 1e-4:
        raise ContractError(f"gripper {gripper.name!r}: the pads do not move closer when actuator {gripper.actuator!r} "
                            f"goes from {gripper.ctrl_open} to {gripper.ctrl_close} (gap {opening:.4f} -> {closed:.4f} m)")
    mass = float(model.body_subtreemass[root])
    return GripperGeometry(boxes=boxes, kinds=kinds, opening=opening, closed_gap=max(closed, 0.0),
                           pad_y=(ylo, yhi), pad_z=(zlo, zhi), pad_x=pad_x, mass=mass, open_joints=open_joints,
                           centre_gap_open=centre_open, centre_gap_closed=centre_closed, names=names,
                           squeeze=measure_squeeze(gripper, opening, (ylo, yhi), (zlo, zhi)),
                           actuator_length=(len_open, len_closed))


def pad_region(pad_boxes: np.ndarray, name: str = "gripper") -> tuple[tuple[float, float], tuple[float, float]]:
    """((y_min, y_max), (z_min, z_max)) of the pads' common contact area, grasp frame, metres.

    `pad_boxes` (K, 2, 3): the pads' boxes with the gripper open. Per finger (side of the closing axis)
    the region is the union (bounding range) of its pads, so pads stacked along the approach axis or
    side by side make one pad; the two fingers' regions are then intersected.
    """
    left = pad_boxes[pad_boxes.mean(axis=1)[:, 0] > 0]
    right = pad_boxes[pad_boxes.mean(axis=1)[:, 0] <= 0]
    if not len(left) or not len(right):
        raise ContractError(f"gripper {name!r}: its pads must lie on both sides of the grasp frame's x axis")
    lo = np.maximum(left[:, 0].min(axis=0), right[:, 0].min(axis=0))
    hi = np.minimum(left[:, 1].max(axis=0), right[:, 1].max(axis=0))
    if lo[1] >= hi[1] or lo[2] >= hi[2]:
        raise ContractError(f"gripper {name!r}: its fingers' pads do not face each other across the grasp frame's x "
                            f"axis (y overlap {hi[1] - lo[1]:.4f} m, z overlap {hi[2] - lo[2]:.4f} m)")
    return (float(lo[1]), float(hi[1])), (float(lo[2]), float(hi[2]))


def measure_squeeze(gripper: GripperModel, opening: float, pad_y: tuple[float, float],
                    pad_z: tuple[float, float], hold_time: float = 0.5, ramp_time: float = 0.3) -> float:
    """Pad force (N): the gripper (fixed, no gravity) closes with `ctrl_close` on a fixed block of width
    opening / 2 at its TCP (the control ramped from open to closed over `ramp_time` s, as a trial
    closes); the mean over both fingers of the summed contact normal forces on the block,
    after `hold_time` seconds at rest. Only the pads touch the block."""
    import mujoco

    spec = gripper.spec()
    spec.option.gravity = [0, 0, 0]
    for g in spec.geoms:  # nothing collides ...
        g.contype, g.conaffinity = 0, 0
    for name in gripper.pad_geoms:  # ... but the pads with the block
        spec.geom(name).contype = 2
    root = spec.body(gripper.root_body)
    T = gripper.T_root_from_grasp
    from scene_gen.grasping.frames import quat_wxyz

    half = [opening / 4, max((pad_y[1] - pad_y[0]), 0.002), max((pad_z[1] - pad_z[0]), 0.002)]
    centre = T[:3, :3] @ [0.0, (pad_y[0] + pad_y[1]) / 2, (pad_z[0] + pad_z[1]) / 2] + T[:3, 3]
    # on a body of its own (welded to the root): a file's <exclude> of root and fingers must not hide it
    root.add_body(name="_squeeze_probe_body").add_geom(name="_squeeze_probe", type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=centre,
                  quat=quat_wxyz(T[:3, :3]), contype=0, conaffinity=2, condim=1)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # as in the trial world
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    model = spec.compile()
    data = mujoco.MjData(model)
    act = model.actuator(gripper.actuator).id
    probe = model.geom("_squeeze_probe").id
    contact_off = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model.opt.disableflags |= contact_off  # open through the block (the fingers start closed, inside it) ...
    _run_to_rest(model, data, act, gripper.ctrl_open, max_time=2.0)
    model.opt.disableflags &= ~contact_off  # ... then close on it, the control ramped over `ramp_time` s
    n = max(1, int(ramp_time / model.opt.timestep))
    for i in range(1, n + 1):
        data.ctrl[act] = gripper.ctrl_open + (gripper.ctrl_close - gripper.ctrl_open) * i / n
        mujoco.mj_step(model, data)
    mujoco.mj_step(model, data, nstep=max(1, int(hold_time / model.opt.timestep)))
    xg = data.xmat[model.body(gripper.root_body).id].reshape(3, 3) @ T[:3, 0]
    f6 = np.zeros(6)
    total = np.zeros(2)
    steps = max(1, int(0.25 / model.opt.timestep))  # the mean over 0.25 s (a pad may still ring)
    for _ in range(steps):
        mujoco.mj_step(model, data)
        for i in range(data.ncon):
            c = data.contact[i]
            if probe not in (c.geom1, c.geom2):
                continue
            pad = c.geom2 if c.geom1 == probe else c.geom1
            mujoco.mj_contactForce(model, data, i, f6)
            total[0 if (data.geom_xpos[pad] - data.geom_xpos[probe]) @ xg > 0 else 1] += float(f6[0])
    return float(total.mean() / steps)


def _centre_gap(data, frame: np.ndarray, pad_ids) -> float:
    x = (data.geom_xpos[pad_ids] - frame[:3, 3]) @ frame[:3, 0]
    return float(x[x > 0].mean() - x[x <= 0].mean()) if np.any(x > 0) and np.any(x <= 0) else 0.0


def _gap(pad_boxes: np.ndarray, name: str, state: str, allow_overlap: bool = False) -> tuple[float, tuple[float, float]]:
    centre_x = pad_boxes.mean(axis=1)[:, 0]
    left, right = pad_boxes[centre_x > 0], pad_boxes[centre_x <= 0]
    if not len(left) or not len(right):
        if allow_overlap:
            return 0.0, (0.0, 0.0)
        raise ContractError(f"gripper {name!r}: with the gripper {state}, its pads must lie on both sides of the "
                            "grasp frame's x axis (check T_root_from_grasp / the spec's grasp frame)")
    lo, hi = float(right[:, 1, 0].max()), float(left[:, 0, 0].min())
    return hi - lo, (lo, hi)


def _in_subtree(model, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return body == root


def _has_joint_between(model, body: int, root: int) -> bool:
    """Whether some body on the path from `body` up to (not including) `root` has a joint."""
    while body > 0 and body != root:
        if model.body_jntnum[body] > 0:
            return True
        body = model.body_parentid[body]
    return False
