"""An analytic check of a closed two-finger grasp, beside the simulated outcome.

From the contacts between each finger's pads and the object at the end of closing (before the lift),
`check_grasp` decides from rigid-body statics alone whether the grasp should hold:

    force closure  some line through a contact point of each finger lies inside both friction cones
                   (half-angle atan(mu) about each contact's inward normal, mu the configured pad-object
                   friction): the two squeezing forces can then cancel with friction to spare (the
                   antipodal condition of Nguyen 1988 for two soft-finger contacts; over all pairs of
                   the patches' contact points, so a flat face held by a flat pad passes wherever the
                   patches overlap).
    on the pad     each patch's centre lies inside the gripper's common pad region, clear of its edge
                   (its offset from the region's centre, divided by the region's half-size, is
                   `centring`; above `edge` (default 1: outside the region) -> off the pad. Contacts
                   right at the pad's edge (centring 0.98-1) are where the check and the simulation
                   disagree most: a curved object touching the edge there rolls off in simulation
                   though it passes the cone and load tests, while a flat face resting on the edge
                   holds, so no edge threshold below 1 separates them; docs/grasping.md has the counts).
    load           the squeeze F (the measured normal force per finger) carries the object's weight: with
                   the weight's component across the closing axis W_t, its torque about the closing
                   axis T_a and its torque across it T_p (about the midpoint of the patches, d apart;
                   the weight taken at gravity plus the protocol's peak lift acceleration, as the trial
                   passes it),
                   load = W_t / (2 mu F) + T_a / (2 mu_t F) + T_p / (mu F d) <= 1 (a linear,
                   conservative bound on the soft fingers' limit surfaces; mu_t: torsional friction, m).

`holds` = force closure and on the pad and load <= 1. Reason codes: "cone", "off_pad", "load"
(the first that fails), "" when it holds. Lengths in metres, forces in newtons, the world frame.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

#: Analytic reason codes, in the order they are checked ("" = holds).
ANALYTIC_REASONS: tuple[str, ...] = ("", "cone", "off_pad", "load")


@dataclass(frozen=True)
class ContactPatch:
    """One finger's contact with the object: force-weighted centre (3,) and unit inward normal (3,)
    (pointing from the pad into the object), world frame, its total normal force (N), and its contact
    points (K, 3) and their normals (K, 3)."""

    centre: np.ndarray
    normal: np.ndarray
    force: float
    points: np.ndarray | None = None
    normals: np.ndarray | None = None


@dataclass(frozen=True)
class AnalyticResult:
    """The analytic verdict (see the module docstring); angles in radians."""

    holds: bool
    reason: str
    cone_angle: float
    cone_limit: float
    centring: float
    load: float

    def as_dict(self) -> dict:
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def patch(points: np.ndarray, normals: np.ndarray, forces: np.ndarray) -> ContactPatch:
    """A `ContactPatch` from K contacts: points (K, 3), inward normals (K, 3), normal forces (K,)."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    normals = np.asarray(normals, np.float64).reshape(-1, 3)
    w = np.maximum(np.asarray(forces, np.float64).reshape(-1), 0.0)
    if w.sum() <= 0:
        w = np.ones(len(points))
    c = (points * w[:, None]).sum(0) / w.sum()
    n = (normals * w[:, None]).sum(0)
    n = n / max(np.linalg.norm(n), 1e-12)
    nn = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return ContactPatch(c, n, float(np.maximum(np.asarray(forces, np.float64), 0).sum()), points, nn)


def _cone_angle(left: ContactPatch, right: ContactPatch) -> float:
    """min over pairs of contact points (left i, right j) of the larger angle between the line i-j and
    the two inward normals (the left pad pushes along -u into the object, the right one along +u)."""
    pl = left.points if left.points is not None else left.centre[None]
    nl = left.normals if left.normals is not None else left.normal[None]
    pr = right.points if right.points is not None else right.centre[None]
    nr = right.normals if right.normals is not None else right.normal[None]
    u = pl[:, None, :] - pr[None, :, :]
    u = u / np.maximum(np.linalg.norm(u, axis=2, keepdims=True), 1e-12)
    a_l = np.arccos(np.clip(np.einsum("ik,ijk->ij", nl, -u), -1, 1))
    a_r = np.arccos(np.clip(np.einsum("jk,ijk->ij", nr, u), -1, 1))
    return float(np.maximum(a_l, a_r).min())


def check_grasp(left: ContactPatch, right: ContactPatch, mu: float, mu_torsion: float, mass: float,
                com: np.ndarray, gravity: np.ndarray, T_world_from_grasp: np.ndarray,
                pad_y: tuple[float, float], pad_z: tuple[float, float], edge: float = 1.0) -> AnalyticResult:
    """The analytic verdict for the two patches (world frame) of a grasp whose frame is
    `T_world_from_grasp` (4, 4) at that moment; `pad_y`, `pad_z`: the common pad region in the grasp
    frame (m); `com` (3,): the object's centre of mass; `gravity` (3,) m/s^2; `mass` kg."""
    limit = float(np.arctan(max(mu, 0.0)))
    axis = left.centre - right.centre
    d = float(np.linalg.norm(axis))
    if d < 1e-9:
        return AnalyticResult(False, "cone", float(np.pi), limit, float("inf"), float("inf"))
    u = axis / d  # from the right patch to the left one
    cone = _cone_angle(left, right)
    T = np.asarray(T_world_from_grasp, np.float64)
    Rinv, t = T[:3, :3].T, T[:3, 3]
    yc, zc = 0.5 * (pad_y[0] + pad_y[1]), 0.5 * (pad_z[0] + pad_z[1])
    hy, hz = max(0.5 * (pad_y[1] - pad_y[0]), 1e-6), max(0.5 * (pad_z[1] - pad_z[0]), 1e-6)
    centring = 0.0
    for p in (left, right):  # the patch's extent: the plain mean of its contact points (not force-weighted,
        # which leans to one corner of a flat face when the pad is a little tilted)
        q = Rinv @ ((p.points.mean(axis=0) if p.points is not None else p.centre) - t)
        centring = max(centring, abs(q[1] - yc) / hy, abs(q[2] - zc) / hz)
    F = max(min(left.force, right.force), 1e-9)
    W = mass * np.asarray(gravity, np.float64)
    W_t = float(np.linalg.norm(W - (W @ u) * u))
    mid = 0.5 * (left.centre + right.centre)
    tau = np.cross(np.asarray(com, np.float64) - mid, W)
    T_a = abs(float(tau @ u))
    T_p = float(np.linalg.norm(tau - (tau @ u) * u))
    load = W_t / (2 * max(mu, 1e-9) * F) + T_a / (2 * max(mu_torsion, 1e-9) * F) + T_p / (max(mu, 1e-9) * F * d)
    if cone > limit:
        reason = "cone"
    elif centring > edge:
        reason = "off_pad"
    elif load > 1.0:
        reason = "load"
    else:
        reason = ""
    return AnalyticResult(reason == "", reason, cone, limit, float(centring), float(load))
