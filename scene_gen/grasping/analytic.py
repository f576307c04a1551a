"""An analytic check of a closed two-finger grasp, beside the simulated outcome.

From the contacts between each finger's pads and the object at the end of closing (before the lift),
`check_grasp` decides from rigid-body statics alone whether the grasp should hold:

    force closure  the line between the two contact patches' centres lies inside both friction cones
                   (half-angle atan(mu) about each patch's inward normal, mu the configured pad-object
                   friction): the two squeezing forces can then cancel with friction to spare (the
                   antipodal condition of Nguyen 1988 for two soft-finger contacts).
    on the pad     each patch's centre lies inside the gripper's common pad region (its offset from the
                   region's centre, divided by the region's half-size, is `centring`; > 1: the object
                   is held by a pad's edge or by the finger beside it).
    load           the squeeze F (the measured normal force per finger) carries the object's weight: with
                   the weight's component across the closing axis W_t, its torque about the closing
                   axis T_a and its torque across it T_p (about the midpoint of the patches, d apart),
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
    (pointing from the pad into the object), world frame, and its total normal force (N)."""

    centre: np.ndarray
    normal: np.ndarray
    force: float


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
    return ContactPatch(c, n, float(np.maximum(np.asarray(forces, np.float64), 0).sum()))


def check_grasp(left: ContactPatch, right: ContactPatch, mu: float, mu_torsion: float, mass: float,
                com: np.ndarray, gravity: np.ndarray, T_world_from_grasp: np.ndarray,
                pad_y: tuple[float, float], pad_z: tuple[float, float]) -> AnalyticResult:
    """The analytic verdict for the two patches (world frame) of a grasp whose frame is
    `T_world_from_grasp` (4, 4) at that moment; `pad_y`, `pad_z`: the common pad region in the grasp
    frame (m); `com` (3,): the object's centre of mass; `gravity` (3,) m/s^2; `mass` kg."""
    limit = float(np.arctan(max(mu, 0.0)))
    axis = left.centre - right.centre
    d = float(np.linalg.norm(axis))
    if d < 1e-9:
        return AnalyticResult(False, "cone", float(np.pi), limit, float("inf"), float("inf"))
    u = axis / d  # from the right patch to the left one
    # the left pad pushes along -u into the object, the right one along +u
    ang_l = float(np.arccos(np.clip(left.normal @ -u, -1, 1)))
    ang_r = float(np.arccos(np.clip(right.normal @ u, -1, 1)))
    cone = max(ang_l, ang_r)
    T = np.asarray(T_world_from_grasp, np.float64)
    Rinv, t = T[:3, :3].T, T[:3, 3]
    yc, zc = 0.5 * (pad_y[0] + pad_y[1]), 0.5 * (pad_z[0] + pad_z[1])
    hy, hz = max(0.5 * (pad_y[1] - pad_y[0]), 1e-6), max(0.5 * (pad_z[1] - pad_z[0]), 1e-6)
    centring = 0.0
    for p in (left, right):
        q = Rinv @ (p.centre - t)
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
    elif centring > 1.0:
        reason = "off_pad"
    elif load > 1.0:
        reason = "load"
    else:
        reason = ""
    return AnalyticResult(reason == "", reason, cone, limit, float(centring), float(load))
