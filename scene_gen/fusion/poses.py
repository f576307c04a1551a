"""Camera poses of RGB-D frame folders: checks, quaternions, and Redwood / Open3D `.log` trajectories.

A pose is T_world_from_camera: 4x4 float64, metres, camera axes OpenCV (+x right, +y down, +z forward).
Problems are FormatErrors naming the file and line.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from toolkit.contracts import Camera, CameraIntrinsics
from toolkit.errors import ContractError, FormatError


def check_pose(T: np.ndarray, where: str, reorthonormalise: bool = False) -> np.ndarray:
    """A rigid 4x4 pose; printed poses (Redwood .log) may be re-orthonormalised when off by < 1e-4."""
    T = np.array(T, np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise FormatError(f"{where}: expected a finite 4x4 matrix")
    if not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=1e-6):
        raise FormatError(f"{where}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if reorthonormalise and 1e-9 < err < 1e-4:
        u, _, vt = np.linalg.svd(R)
        T[:3, :3] = u @ vt
        R = T[:3, :3]
        err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > 1e-6 or np.linalg.det(R) <= 0:
        raise FormatError(f"{where}: the rotation part is not a proper rotation (orthonormal, det +1)")
    T[3] = (0.0, 0.0, 0.0, 1.0)
    return T


def quaternion_matrix(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    """(3, 3) rotation of a quaternion (Hamilton, scalar last as in TUM files); normalised first."""
    q = np.array([qx, qy, qz, qw], np.float64)
    n = float(np.linalg.norm(q))
    if not n > 1e-12:
        raise ValueError("zero quaternion")
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def make_camera(name: str, k: CameraIntrinsics, T: np.ndarray, where: str) -> Camera:
    try:
        return Camera(name, k, T)
    except ContractError as exc:
        raise FormatError(f"{where}: {exc}") from None


def read_log_trajectory(path: str | os.PathLike[str]) -> list[np.ndarray]:
    """The poses (4x4 float64 T_world_from_camera) of a Redwood / Open3D `.log` trajectory, in file order.

    Each entry is a metadata line of 3 integers ("i j k") and 4 lines of 4 numbers. Rotations printed
    with few digits are re-orthonormalised (when off by less than 1e-4).
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise FormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    rows = [(n, line.split()) for n, line in enumerate(lines, start=1) if line.strip()]
    poses = []
    for start in range(0, len(rows), 5):
        n, head = rows[start]
        if len(head) != 3 or not all(_is_int(v) for v in head):
            raise FormatError(f"{path}: line {n}: expected a metadata line of 3 integers 'i j k', got {' '.join(head)!r}")
        block = rows[start + 1:start + 5]
        if len(block) < 4:
            raise FormatError(f"{path}: line {n}: the entry is truncated (expected 4 matrix rows after it)")
        T = np.zeros((4, 4))
        for r, (m, vals) in enumerate(block):
            try:
                if len(vals) != 4:
                    raise ValueError
                T[r] = [float(v) for v in vals]
            except ValueError:
                raise FormatError(
                    f"{path}: line {m}: expected 4 numbers (row {r} of T_world_from_camera), got {' '.join(vals)!r}"
                ) from None
        poses.append(check_pose(T, f"{path}: line {n}", reorthonormalise=True))
    return poses


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True
