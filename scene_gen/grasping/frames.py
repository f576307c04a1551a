"""The one grasp frame convention of the toolkit, and small pose helpers.

Grasp frame G (a right-handed frame attached to a parallel-jaw gripper):
    origin  the tool centre point (TCP): midway between the two pads' contact surfaces, at the centre
            of the pads' contact area.
    +z      the approach direction: from the palm towards the fingertips, i.e. the direction in which
            the gripper moves to reach the object.
    +x      the closing axis: the pads face each other along x; the "left" pad sits at +x, the
            "right" pad at -x, and closing moves both towards x = 0.
    +y      z cross x, parallel to the pads' faces (the fingers' width direction).

A grasp is a (4, 4) float64 pose `T_world_from_grasp` (or `T_mesh_from_grasp` for single-mesh grasps).
Turning a grasp by pi about its z axis swaps the fingers: for a symmetric gripper it is the same grasp
(`flip`). Grasps of another convention convert with a fixed right-multiplied transform:
`T_world_from_ours = T_world_from_theirs @ T_theirs_from_ours`, see `T_theirs_from_ours`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from toolkit.errors import ContractError

#: Axis index of the approach direction and of the closing axis in the grasp frame.
APPROACH_AXIS = 2
CLOSING_AXIS = 0

_ORTHO_TOL = 1e-5


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    v = np.asarray(v, np.float64).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n < 1e-12:
        raise ContractError(f"{what} must be a finite non-zero 3-vector, got {v.tolist()}")
    return v / n


def grasp_pose(center: Sequence[float], approach: Sequence[float], closing: Sequence[float]) -> np.ndarray:
    """(4, 4) grasp pose with its TCP at `center`, +z along `approach`, +x along `closing`.

    `closing` is made perpendicular to `approach` (Gram-Schmidt); it must not be parallel to it.
    """
    z = _unit(np.asarray(approach, np.float64), "approach")
    c = np.asarray(closing, np.float64).reshape(3)
    x = c - np.dot(c, z) * z
    x = _unit(x, "closing axis (after removing its component along the approach)")
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y, z
    T[:3, 3] = np.asarray(center, np.float64).reshape(3)
    return T


def approach_axis(T: np.ndarray) -> np.ndarray:
    """(3,) unit approach direction (+z of the grasp) in the parent frame; works on (..., 4, 4)."""
    return np.asarray(T)[..., :3, APPROACH_AXIS]


def closing_axis(T: np.ndarray) -> np.ndarray:
    """(3,) unit closing axis (+x of the grasp) in the parent frame; works on (..., 4, 4)."""
    return np.asarray(T)[..., :3, CLOSING_AXIS]


def translation(xyz: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(xyz, np.float64).reshape(3)
    return T


def rotation_about(axis: Sequence[float], angle: float) -> np.ndarray:
    """(4, 4) rotation by `angle` (rad) about the unit `axis` through the origin (Rodrigues)."""
    k = _unit(np.asarray(axis, np.float64), "rotation axis")
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)
    return T


def pregrasp(T: np.ndarray, distance: float) -> np.ndarray:
    """The pose `distance` metres back along the approach axis (where the approach starts); (..., 4, 4)."""
    return np.asarray(T, np.float64) @ translation((0.0, 0.0, -float(distance)))


def flip(T: np.ndarray) -> np.ndarray:
    """The same grasp with the fingers swapped (rotation by pi about the grasp's z); (..., 4, 4)."""
    F = np.diag([-1.0, -1.0, 1.0, 1.0])
    return np.asarray(T, np.float64) @ F


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid pose(s) (..., 4, 4)."""
    T = np.asarray(T, np.float64)
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def T_theirs_from_ours(their_approach: str, their_closing: str) -> np.ndarray:
    """The fixed (4, 4) rotation taking our grasp axes to another convention's.

    `their_approach` / `their_closing` name which of the other convention's axes ("x", "y", "z",
    optionally with "-") is the approach direction and the closing axis. Then
    `T_parent_from_ours = T_parent_from_theirs @ T_theirs_from_ours(...)`. E.g. a convention with
    approach +z and closing +y gives a rotation by +90 degrees about z.
    """
    def axis(name: str) -> np.ndarray:
        name = name.strip().lower()
        sign = -1.0 if name.startswith("-") else 1.0
        letter = name.lstrip("+-")
        if letter not in ("x", "y", "z"):
            raise ContractError(f"axis name must be x, y or z with an optional sign, got {name!r}")
        v = np.zeros(3)
        v["xyz".index(letter)] = sign
        return v

    a, c = axis(their_approach), axis(their_closing)
    if abs(float(np.dot(a, c))) > 0.5:
        raise ContractError(f"approach {their_approach!r} and closing {their_closing!r} must be different axes")
    # columns: our x, y, z expressed in their frame
    return grasp_pose((0, 0, 0), a, c)


def check_grasp_poses(poses: np.ndarray, where: str = "grasps") -> np.ndarray:
    """Validate and return (M, 4, 4) float64 rigid poses; a (4, 4) array is taken as M = 1.

    ContractError naming `where` when the shape is wrong, a value is not finite, the rotation is not
    orthonormal with determinant +1 (tolerance 1e-5), or the last row is not (0, 0, 0, 1).
    """
    arr = np.asarray(poses, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ContractError(f"{where}: expected grasp poses of shape (M, 4, 4), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ContractError(f"{where}: grasp poses contain NaN or inf")
    R = arr[:, :3, :3]
    err = np.abs(np.einsum("mji,mjk->mik", R, R) - np.eye(3)).max(axis=(1, 2)) if len(arr) else np.zeros(0)
    bad = np.flatnonzero((err > _ORTHO_TOL) | (np.linalg.det(R) < 0) if len(arr) else np.zeros(0, bool))
    if bad.size:
        raise ContractError(f"{where}: pose {int(bad[0])} has no proper rotation (orthonormal, det +1) in its top-left 3x3")
    last = np.abs(arr[:, 3, :] - np.array([0, 0, 0, 1.0])).max(axis=1) if len(arr) else np.zeros(0)
    bad = np.flatnonzero(last > 1e-9)
    if bad.size:
        raise ContractError(f"{where}: pose {int(bad[0])} must have last row (0, 0, 0, 1)")
    return np.ascontiguousarray(arr)


def pose_distance(A: np.ndarray, B: np.ndarray, symmetric: bool = True) -> tuple[float, float]:
    """(translation m, rotation rad) between two grasp poses; with `symmetric`, also against flip(B)."""
    A = np.asarray(A, np.float64)
    B = np.asarray(B, np.float64)
    dt = float(np.linalg.norm(A[:3, 3] - B[:3, 3]))

    def angle(R: np.ndarray) -> float:
        return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))

    da = angle(A[:3, :3].T @ B[:3, :3])
    if symmetric:
        da = min(da, angle(A[:3, :3].T @ flip(B)[:3, :3]))
    return dt, da


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) of a 3x3 rotation (MuJoCo's order), w >= 0."""
    R = np.asarray(R, np.float64)
    t = np.trace(R)
    if t > 0:
        s = np.sqrt(t + 1.0) * 2
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def rotation_from_quat(q: Sequence[float]) -> np.ndarray:
    """3x3 rotation of a quaternion (w, x, y, z); it is normalised first."""
    w, x, y, z = _unit_quat(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _unit_quat(q: Sequence[float]) -> np.ndarray:
    q = np.asarray(q, np.float64).reshape(4)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-12:
        raise ContractError(f"quaternion must be finite and non-zero, got {q.tolist()}")
    return q / n


def pose_from(rotation: np.ndarray, position: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(rotation, np.float64).reshape(3, 3)
    T[:3, 3] = np.asarray(position, np.float64).reshape(3)
    return T
