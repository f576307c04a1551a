"""One grasp trial in MuJoCo: its protocol, its outcome and the reason codes.

Protocol (`TrialSettings`; times in seconds, lengths in metres), for a grasp pose T_world_from_grasp:
    1. check     the open gripper is placed at the pre-grasp pose (`pregrasp_distance` back along the
                 approach axis) and at the grasp pose; any gripper geom penetrating anything deeper than
                 `collision_tolerance` there -> initial_collision.
    2. approach  from pre-grasp to the grasp pose along +z (minimum-jerk profile, `approach_time`).
    3. close     the grip actuator's control is ramped from "open" to "closed" over `close_ramp_time`
                 (velocity-limited closing: a stiff servo's fingers then follow the ramp instead of
                 slamming into the object at metres per second, which made trials blow up with "a body
                 moved faster than 20 m/s"; on a stall it jumps to "closed"); its force limit bounds
                 the squeeze; closing
                 ends when the gap has not changed faster than `stall_speed` for `stall_time` (the
                 fingers stall on the object, or on each other) or after `close_time` (a limit that
                 costs nothing when they stall: a wide, slow gripper needs it long); then
                 `squeeze_time` more.
                 The pads must then touch the target on both sides, else -> missed. Here the
                 analytic check (`scene_gen.grasping.analytic`) is computed from the pads' contacts
                 and recorded beside the simulated outcome.
    4. lift      `lift_height` straight up in the world (minimum-jerk, `lift_time`), with gravity.
    5. hold      `hold_time` at the top. Not touched by pads on both sides -> dropped; touched, but its
                 point that was at the TCP moved relative to the gripper by more than `slip_distance`,
                 or it turned by more than `slip_angle`, since the end of closing -> slipped.
    6. shake     optional (`shake`): `shake_cycles` sinusoidal cycles of `shake_amplitude` along world x
                 then y at `shake_frequency`; losing the object here (dropped or slipped) -> unstable.
    Success: the object stays between the pads and moves with the gripper through the end. Turning about
    the pads up to `slip_angle` (45 degrees) is tolerated: an object held by its rim (a bowl) tilts as it
    is lifted yet stays held; `TrialResult.turn` reports how far it turned.
    A non-finite state or a body's speed above `max_speed` at any time -> unstable (the speed of the
    body's fastest surface point: a spinning object's angular velocity times its radius, so a round
    object squeezed out of the pads and spinning at 30 rad/s is not mistaken for a blow-up).

Gravity: "on" (default), "off" (no gravity at all: single floating meshes), or "after_close" (off
until the fingers have closed, then on: a floating object that must not fall before it is grasped).

Friction between the pads and the target is the geometric mean of the pad's and the object's
coefficients (so an object of friction 0 slips out of any pads), set per trial.

Every trial starts from a full reset of the simulation, so a result depends only on the world, the
gripper, the pose, the settings and the trial's noise seed: never on earlier trials or worker counts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from scene_gen.grasping.analytic import AnalyticResult, check_grasp, patch
from scene_gen.grasping.frames import invert, pose_from, quat_wxyz, rotation_about
from scene_gen.grasping.world import GraspSim, SimSettings, quiet_mujoco
from toolkit.errors import ContractError

SUCCESS = "success"
INITIAL_COLLISION = "initial_collision"
MISSED = "missed"
SLIPPED = "slipped"
DROPPED = "dropped"
UNSTABLE = "unstable"
#: Every reason code a trial can end with, success first.
REASONS: tuple[str, ...] = (SUCCESS, INITIAL_COLLISION, MISSED, SLIPPED, DROPPED, UNSTABLE)


@dataclass(frozen=True)
class TrialSettings:
    """The trial protocol (see the module docstring). Lengths in metres, times in seconds, angles in rad."""

    sim: SimSettings = SimSettings()
    pregrasp_distance: float = 0.06
    approach_time: float = 0.15
    close_time: float = 1.0
    close_ramp_time: float = 0.3
    stall_speed: float = 0.01
    stall_time: float = 0.03
    squeeze_time: float = 0.03
    lift_height: float = 0.15
    lift_time: float = 0.35
    hold_time: float = 0.2
    shake: bool = False
    shake_amplitude: float = 0.02
    shake_frequency: float = 3.0
    shake_cycles: int = 1
    gravity: Literal["on", "off", "after_close"] = "on"
    collision_tolerance: float = 0.001
    slip_distance: float = 0.02
    slip_angle: float = 0.785
    min_gap: float = 0.001
    max_speed: float = 20.0
    control_every: int = 5
    position_noise: float = 0.0
    rotation_noise: float = 0.0

    def __post_init__(self) -> None:
        for key in ("approach_time", "close_time", "stall_time", "lift_time", "slip_distance", "slip_angle", "max_speed"):
            if not float(getattr(self, key)) > 0:
                raise ContractError(f"TrialSettings.{key} must be > 0, got {getattr(self, key)!r}")
        for key in ("pregrasp_distance", "squeeze_time", "close_ramp_time", "lift_height", "hold_time", "collision_tolerance",
                    "min_gap", "position_noise", "rotation_noise", "shake_amplitude"):
            if not float(getattr(self, key)) >= 0:
                raise ContractError(f"TrialSettings.{key} must be >= 0, got {getattr(self, key)!r}")
        if self.gravity not in ("on", "off", "after_close"):
            raise ContractError(f"TrialSettings.gravity must be on, off or after_close, got {self.gravity!r}")
        if self.control_every < 1 or self.shake_cycles < 0 or (self.shake and not self.shake_frequency > 0):
            raise ContractError("TrialSettings: control_every >= 1, shake_cycles >= 0 and shake_frequency > 0 needed")

    @property
    def nominal_time(self) -> float:
        """Simulated seconds of a trial that closes at once (an upper bound minus `close_time`)."""
        shake = 2 * self.shake_cycles / self.shake_frequency if self.shake else 0.0
        return self.approach_time + self.squeeze_time + self.lift_time + self.hold_time + shake


@dataclass(frozen=True)
class TrialResult:
    """The outcome of one trial (plain values, JSON-ready through `as_dict`).

    Attributes:
        index: the grasp's index in its batch.  reason: one of REASONS.  detail: a sentence saying why.
        target: name of the object meant to be grasped ("" when it was inferred and none was found).
        held: name of the object held between the pads after closing ("" if none).
        closed_gap: distance between the pads' centres after closing minus that of the empty closed
            gripper (m, about the object's width along the closing axis).
        lift: how far the target's centre of mass rose during lift + hold (m).  slip: how far the object's
            point that was at the TCP when the fingers closed has moved relative to the gripper since (m).
            turn: the object's rotation relative to the gripper since then (rad).
        sim_time: simulated seconds.  steps: physics steps.
        analytic_holds: the analytic check's verdict (None when the pads did not close on the target on
            both sides); analytic_reason: its reason code ("" holds, "cone", "off_pad", "load");
            cone_angle (rad), centring (patch offset / pad half-size), load: its figures.
    """

    index: int
    reason: str
    detail: str
    target: str = ""
    held: str = ""
    closed_gap: float = float("nan")
    lift: float = float("nan")
    slip: float = float("nan")
    turn: float = float("nan")
    sim_time: float = 0.0
    steps: int = 0
    analytic_holds: bool | None = None
    analytic_reason: str = ""
    cone_angle: float = float("nan")
    centring: float = float("nan")
    load: float = float("nan")

    @property
    def success(self) -> bool:
        return self.reason == SUCCESS

    def as_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = None if not np.isfinite(v) else round(v, 9)
        return d


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


@dataclass
class _Run:
    """Mutable state of one running trial."""

    sim: GraspSim
    settings: TrialSettings
    R: np.ndarray  # base orientation (world from grasp)
    steps: int = 0
    unstable: str = ""
    log: list = field(default_factory=list)

    def base_target(self, local: np.ndarray) -> None:
        self.sim.data.ctrl[self.sim.arm_act] = local

    def step(self, n: int) -> bool:
        """Advance n physics steps; False (and `unstable` set) on a non-finite state or a body faster than
        `max_speed` (m/s at its fastest surface point)."""
        import mujoco

        sim = self.sim
        mujoco.mj_step(sim.model, sim.data, nstep=n)
        self.steps += n
        qv = sim.data.qvel
        speed = np.abs(qv) if sim.dof_lever is None else np.abs(qv) * sim.dof_lever
        fastest = speed.max()
        # fast path (every step of a trial): one reduction each; NaN or inf anywhere fails both tests
        if fastest <= self.settings.max_speed and np.isfinite(sim.data.qpos.sum()):
            return True
        if not (np.all(np.isfinite(qv)) and np.all(np.isfinite(sim.data.qpos))):
            self.unstable = "the simulation produced a non-finite state"
            return False
        if fastest > self.settings.max_speed:
            j = int(np.argmax(speed))
            body = sim.model.body(int(sim.model.dof_bodyid[j])).name or "a body"
            self.unstable = f"{body} moved faster than {self.settings.max_speed:g} m/s (the simulation blew up)"
            return False
        return True

    def world_offset_to_local(self, world: np.ndarray) -> np.ndarray:
        return self.R.T @ world


def _gap(sim: GraspSim) -> float:
    """Distance (m) between the mean centres of the left and the right pads along the gripper's closing axis."""
    d = sim.data
    x = d.xmat[sim.base][0::3]  # the base's x axis: first column of its row-major rotation
    gx = d.geom_xpos
    left, right = gx[sim.pads_left] @ x, gx[sim.pads_right] @ x
    return float(left.sum() / len(left) - right.sum() / len(right))  # = the means (np.mean: sum, then / n)


def _pad_contacts(sim: GraspSim) -> tuple[set[int], set[int]]:
    """(objects touching a left pad, objects touching a right pad) as object indices."""
    d = sim.data
    n = d.ncon
    if n == 0:
        return set(), set()
    g = np.asarray(d.contact.geom[:n])
    left, right = set(), set()
    for a, b in ((0, 1), (1, 0)):
        obj = sim.geom_object[g[:, b]]
        is_left = np.isin(g[:, a], sim.pads_left) & (obj >= 0)
        is_right = np.isin(g[:, a], sim.pads_right) & (obj >= 0)
        left.update(obj[is_left].tolist())
        right.update(obj[is_right].tolist())
    return left, right


def _gripper_penetration(sim: GraspSim) -> tuple[float, str]:
    """Deepest penetration (m) of a gripper geom into a non-gripper geom, and what it touches."""
    d = sim.data
    n = d.ncon
    if n == 0:
        return 0.0, ""
    g = np.asarray(d.contact.geom[:n])
    dist = np.asarray(d.contact.dist[:n])
    mine = sim.gripper_geom[g[:, 0]] ^ sim.gripper_geom[g[:, 1]]
    if not np.any(mine):
        return 0.0, ""
    k = int(np.argmin(np.where(mine, dist, np.inf)))
    other = g[k, 1] if sim.gripper_geom[g[k, 0]] else g[k, 0]
    obj = sim.geom_object[other]
    what = sim.world.objects[obj].name if obj >= 0 else (sim.model.geom(int(other)).name or "static geometry")
    return float(max(-dist[k], 0.0)), what


def analytic_now(sim: GraspSim, target: int, settings: TrialSettings | None = None) -> AnalyticResult | None:
    """The analytic check (`scene_gen.grasping.analytic.check_grasp`) of the current contacts between
    the pads and object `target`, at the configured pad-object friction, the weight taken at gravity
    plus the protocol's peak acceleration (a minimum-jerk lift of h in T peaks at 5.77 h / T^2; a
    shake of amplitude A at f Hz at A (2 pi f)^2); None without contacts on both sides."""
    import mujoco

    d, m = sim.data, sim.model
    sides: dict[str, list] = {"l": [], "r": []}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        for pad, other, sign in ((g1, g2, 1.0), (g2, g1, -1.0)):
            if sim.geom_object[other] != target:
                continue
            side = "l" if pad in sim.pads_left else ("r" if pad in sim.pads_right else "")
            if side:
                mujoco.mj_contactForce(m, d, i, f6)
                # the contact normal points from geom1 to geom2: from the pad into the object when sign > 0
                sides[side].append((c.pos.copy(), sign * c.frame[:3].copy(), float(f6[0]), pad))
    if not sides["l"] or not sides["r"]:
        return None
    pl = patch(*(np.array([x[j] for x in sides["l"]]) for j in range(3)))
    pr = patch(*(np.array([x[j] for x in sides["r"]]) for j in range(3)))
    pad = sides["l"][0][3]
    b = sim.obj_body[target]
    g = 9.81
    if settings is not None:
        g += 10 / np.sqrt(3) * settings.lift_height / settings.lift_time ** 2
        if settings.shake and settings.shake_cycles:
            g = max(g, float(np.hypot(9.81, settings.shake_amplitude * (2 * np.pi * settings.shake_frequency) ** 2)))
    return check_grasp(pl, pr, float(m.geom_friction[pad, 0]), float(m.geom_friction[pad, 1]), float(m.body_subtreemass[b]),
                       d.xipos[b].copy(), np.array([0.0, 0.0, -g]), _base_pose(sim), sim.geometry.pad_y,
                       sim.geometry.pad_z)


def _object_pose(sim: GraspSim, k: int) -> np.ndarray:
    d = sim.data
    b = sim.obj_body[k]
    return pose_from(d.xmat[b].reshape(3, 3), d.xpos[b])


def _base_pose(sim: GraspSim) -> np.ndarray:
    d = sim.data
    return pose_from(d.xmat[sim.base].reshape(3, 3), d.xpos[sim.base])


def infer_target(sim: GraspSim, T_world_from_grasp: np.ndarray) -> int:
    """Index of the object most likely meant by a grasp: most hull vertices in the pads' closing region,
    else the object nearest to the TCP. -1 if no object is within the gripper's reach."""
    geo = sim.geometry
    Tinv = invert(T_world_from_grasp)
    best, best_count, best_dist = -1, 0, np.inf
    for k, o in enumerate(sim.world.objects):
        T = Tinv @ o.T_world_from_object
        v = sim.obj_vertices[k] @ T[:3, :3].T + T[:3, 3]
        inside = ((v[:, 0] > geo.pad_x[0]) & (v[:, 0] < geo.pad_x[1]) & (v[:, 1] > geo.pad_y[0] - 0.01)
                  & (v[:, 1] < geo.pad_y[1] + 0.01) & (v[:, 2] > geo.pad_z[0] - 0.01) & (v[:, 2] < geo.pad_z[1] + 0.01))
        count = int(inside.sum())
        dist = float(np.linalg.norm(v, axis=1).min())
        if count > best_count or (count == best_count == 0 and dist < best_dist):
            best, best_count, best_dist = k, count, dist
    if best_count == 0 and best_dist > geo.radius:
        return -1
    return best


def _noisy(T: np.ndarray, settings: TrialSettings, rng: np.random.Generator | None) -> np.ndarray:
    if rng is None or (settings.position_noise == 0 and settings.rotation_noise == 0):
        return T
    axis = rng.normal(size=3)
    angle = rng.normal() * settings.rotation_noise
    out = T @ rotation_about(axis, angle)
    out[:3, 3] += rng.normal(size=3) * settings.position_noise
    return out


def _mount(sim: GraspSim, T: np.ndarray, pregrasp_distance: float) -> None:
    """Put the grasp base at the pre-grasp pose of T (its slides then run 0 -> d to reach T)."""
    m = sim.model
    m.body_pos[sim.base] = T[:3, 3] - pregrasp_distance * T[:3, 2]
    m.body_quat[sim.base] = quat_wxyz(T[:3, :3])


def _open_fingers(sim: GraspSim) -> None:
    for adr, v in sim.open_qpos:
        sim.data.qpos[adr] = v


def run_trial(sim: GraspSim, T_world_from_grasp: np.ndarray, target: int | None = None,
              settings: TrialSettings = TrialSettings(), index: int = 0,
              rng: np.random.Generator | None = None) -> TrialResult:
    """Run the protocol for one grasp pose (4, 4) in the world frame.

    `target` is the index of the object to grasp in `sim.world.objects`, or None to infer it
    (`infer_target`). `rng` draws the pose noise of `settings` (unused when both noises are 0).
    """
    import mujoco

    if settings.sim is not sim.settings and settings.sim != sim.settings:
        raise ContractError("run_trial: settings.sim differs from the settings the GraspSim was built with")
    T = _noisy(np.asarray(T_world_from_grasp, np.float64), settings, rng)
    model, data = sim.model, sim.data
    if target is None:
        target = infer_target(sim, T)
    elif not 0 <= target < len(sim.world.objects):
        raise ContractError(f"run_trial: target {target} is not an object index (0..{len(sim.world.objects) - 1})")
    tname = sim.world.objects[target].name if target >= 0 else ""

    def result(reason: str, detail: str, **kw) -> TrialResult:
        return TrialResult(index=index, reason=reason, detail=detail, target=tname,
                           sim_time=run.steps * model.opt.timestep, steps=run.steps, **kw)

    # mount the gripper at the pose (open, at the pre-grasp offset) and reset the world to it
    d = settings.pregrasp_distance
    _mount(sim, T, d)
    model.geom_friction[np.concatenate([sim.pads_left, sim.pads_right])] = sim.pad_friction
    if target >= 0:
        mu_obj = sim.world.objects[target].friction
        pads = np.concatenate([sim.pads_left, sim.pads_right])
        scale = np.sqrt(mu_obj / np.maximum(sim.pad_friction[:, 0], 1e-12))
        model.geom_friction[pads, 0] = sim.pad_friction[:, 0] * scale
        model.geom_friction[pads, 1] = sim.pad_friction[:, 1] * scale
    model.opt.gravity[:] = (0.0, 0.0, -9.81) if settings.gravity == "on" else (0.0, 0.0, 0.0)
    run = _Run(sim=sim, settings=settings, R=T[:3, :3].copy())

    # 1. collision check at the pre-grasp and at the grasp pose (every body awake)
    sleep_flag = int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    model.opt.enableflags &= ~sleep_flag
    mujoco.mj_resetData(model, data)
    _open_fingers(sim)
    for where, z in (("pre-grasp", 0.0), ("grasp", d)):
        data.qpos[sim.slide_qpos[2]] = z
        mujoco.mj_forward(model, data)
        depth, what = _gripper_penetration(sim)
        if depth > settings.collision_tolerance:
            return result(INITIAL_COLLISION, f"at the {where} pose the gripper penetrates {what} by {depth * 1e3:.1f} mm")
    if sim.settings.sleep:
        model.opt.enableflags |= sleep_flag
    # the reset puts the settled objects to sleep, with the (closed) gripper at the pre-grasp pose; an object
    # touching it cannot start asleep (MuJoCo warns; it simply stays awake)
    with quiet_mujoco():
        mujoco.mj_resetData(model, data)
    _open_fingers(sim)
    data.ctrl[sim.grip_act] = sim.gripper.ctrl_open
    data.ctrl[sim.arm_act] = 0.0
    mujoco.mj_forward(model, data)
    dt = model.opt.timestep
    k = settings.control_every

    # 2. approach
    n = max(1, int(round(settings.approach_time / (dt * k))))
    for i in range(1, n + 1):
        run.base_target(np.array([0.0, 0.0, d * _min_jerk(i / n)]))
        if not run.step(k):
            return result(UNSTABLE, run.unstable)
    short = d - float(data.qpos[sim.slide_qpos[2]])
    if short > 0.01:
        return result(MISSED, f"the approach was blocked {short * 1e2:.1f} cm before the grasp pose")

    # 3. close (the control ramped) until the fingers stall
    c_open, c_close = sim.gripper.ctrl_open, sim.gripper.ctrl_close
    n_ramp = max(1, int(round(settings.close_ramp_time / (dt * k))))
    n_max = max(1, int(round(settings.close_time / (dt * k))))
    stall_checks = max(1, int(round(settings.stall_time / (dt * k))))
    still, last, stalled = 0, _gap(sim), False
    for i in range(n_max):
        data.ctrl[sim.grip_act] = c_open + (c_close - c_open) * min(1.0, (i + 1) / n_ramp)
        if not run.step(k):
            return result(UNSTABLE, run.unstable)
        gap = _gap(sim)
        still = still + 1 if abs(gap - last) < settings.stall_speed * dt * k else 0
        last = gap
        if still >= stall_checks:
            stalled = True
            break
    data.ctrl[sim.grip_act] = c_close  # the full squeeze (the force limit bounds it)
    n = int(round(settings.squeeze_time / (dt * k)))
    if n and not run.step(n * k):
        return result(UNSTABLE, run.unstable)
    closed_gap = _gap(sim) - sim.geometry.centre_gap_closed
    left, right = _pad_contacts(sim)
    both = left & right
    if target < 0 and both:
        target = min(both)
        tname = sim.world.objects[target].name
    if closed_gap < settings.min_gap:
        return result(MISSED, "the fingers closed on nothing", closed_gap=closed_gap)
    if target < 0 or target not in both:
        if both:
            names = ", ".join(sim.world.objects[i].name for i in sorted(both))
            return result(MISSED, f"the pads closed on {names}, not on the target", closed_gap=closed_gap,
                          held=sim.world.objects[min(both)].name)
        if left or right:
            return result(MISSED, "the pads touch the target on one side only", closed_gap=closed_gap)
        why = "stalled" if stalled else f"were still closing after {settings.close_time:g} s"
        return result(MISSED, f"the fingers {why} without touching the target", closed_gap=closed_gap)
    held = sim.world.objects[target].name
    ana = analytic_now(sim, target, settings)
    if ana is not None:
        akw = dict(analytic_holds=ana.holds, analytic_reason=ana.reason, cone_angle=ana.cone_angle,
                   centring=ana.centring, load=ana.load)
    else:
        akw = {}
    _result = result

    def result(reason: str, detail: str, **kw) -> TrialResult:  # noqa: F811  (now with the analytic figures)
        return _result(reason, detail, **kw, **akw)

    T_g_o0 = invert(_base_pose(sim)) @ _object_pose(sim, target)
    tcp_in_object = invert(T_g_o0)[:3, 3]  # the object's material point at the TCP when the fingers closed
    z0 = float(data.xipos[sim.obj_body[target], 2])
    if settings.gravity == "after_close":
        model.opt.gravity[:] = (0.0, 0.0, -9.81)

    def judge() -> tuple[str, str, float, float, float]:
        le, ri = _pad_contacts(sim)
        T_g_o = invert(_base_pose(sim)) @ _object_pose(sim, target)
        slip = float(np.linalg.norm(T_g_o[:3, :3] @ tcp_in_object + T_g_o[:3, 3]))
        R = T_g_o0[:3, :3].T @ T_g_o[:3, :3]
        turn = float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        lift = float(data.xipos[sim.obj_body[target], 2]) - z0
        if target not in le or target not in ri:
            return DROPPED, "the object fell out of the pads", slip, turn, lift
        if slip > settings.slip_distance or turn > settings.slip_angle:
            return SLIPPED, f"the object moved {slip * 1e2:.1f} cm / turned {np.degrees(turn):.0f} deg in the pads", \
                slip, turn, lift
        return SUCCESS, "the object stayed between the pads and moved with the gripper", slip, turn, lift

    # 4. lift, 5. hold
    at_grasp = np.array([0.0, 0.0, d])
    up = run.world_offset_to_local(np.array([0.0, 0.0, settings.lift_height]))
    n = max(1, int(round(settings.lift_time / (dt * k))))
    for i in range(1, n + 1):
        run.base_target(at_grasp + up * _min_jerk(i / n))
        if not run.step(k):
            return result(UNSTABLE, run.unstable, held=held, closed_gap=closed_gap)
    n = int(round(settings.hold_time / (dt * k)))
    if n and not run.step(n * k):
        return result(UNSTABLE, run.unstable, held=held, closed_gap=closed_gap)
    reason, detail, slip, turn, lift = judge()
    if reason != SUCCESS or not settings.shake or settings.shake_cycles == 0:
        return result(reason, detail, held=held, closed_gap=closed_gap, slip=slip, turn=turn, lift=lift)

    # 6. shake along world x, then y
    period_steps = max(1, int(round(1.0 / (settings.shake_frequency * dt * k))))
    for axis in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        for i in range(1, settings.shake_cycles * period_steps + 1):
            offset = axis * settings.shake_amplitude * np.sin(2 * np.pi * i / period_steps)
            run.base_target(at_grasp + up + run.world_offset_to_local(offset))
            if not run.step(k):
                return result(UNSTABLE, run.unstable, held=held, closed_gap=closed_gap)
    reason, detail, slip, turn, lift = judge()
    if reason != SUCCESS:
        return result(UNSTABLE, f"lost during the shake: {detail}", held=held, closed_gap=closed_gap, slip=slip,
                      turn=turn, lift=lift)
    return result(SUCCESS, detail + " (shaken)", held=held, closed_gap=closed_gap, slip=slip, turn=turn, lift=lift)
