"""Offscreen pictures of point clouds without GL: a perspective pinhole camera and a z-buffered splatter.

Conventions (`toolkit.conventions`): world frame in metres, z up; cameras are OpenCV pinholes
(+x right, +y down, +z forward), posed by T_world_from_camera (4, 4). A point p_cam = (x, y, z) lands
on pixel (u, v) = (fx x / z + cx, fy y / z + cy), integer (u, v) at pixel centres (as OpenCV), so the
point is drawn at column round(u), row round(v).

`splat` draws every point as a square of pixels whose side follows its depth (a surface element
`point_size` metres wide); per pixel the nearest point wins (ties: the lower point index), so the
picture depends only on the input arrays, never on the order numpy happens to write in.
`eye_dome_shading` darkens pixels just behind a depth edge (eye-dome lighting), so flat label colours
still show shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.errors import ContractError

#: Nothing is drawn nearer to the camera than this (metres).
NEAR = 0.02
#: Largest splat half-size in pixels (a point very close to the camera stays a small square).
MAX_RADIUS_PX = 8


@dataclass(frozen=True, eq=False)
class PinholeView:
    """A posed pinhole camera for pictures.

    K: (3, 3) float64 pixels (OpenCV); width, height: image size in pixels;
    T_world_from_camera: (4, 4) float64 rigid, OpenCV camera axes.
    """

    K: np.ndarray
    width: int
    height: int
    T_world_from_camera: np.ndarray

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64)
        T = np.asarray(self.T_world_from_camera, dtype=np.float64)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ContractError(f"PinholeView.K: expected a finite (3, 3) matrix with fx, fy > 0, got {K.tolist()}")
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ContractError("PinholeView.T_world_from_camera: expected a finite (4, 4) matrix")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ContractError(f"PinholeView: image size must be positive, got {self.width}x{self.height}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "T_world_from_camera", T)
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))

    def project(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) -> (uv (N, 2) float64 pixel coordinates, z (N,) float64 depth in metres)."""
        p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        T_cam_world = np.linalg.inv(self.T_world_from_camera)
        c = p @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
        z = c[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.K[0, 0] * c[:, 0] / z + self.K[0, 1] * c[:, 1] / z + self.K[0, 2]
            v = self.K[1, 1] * c[:, 1] / z + self.K[1, 2]
        return np.stack([u, v], axis=1), z


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_from_camera (4, 4) of an OpenCV camera at `eye` looking at `target` (+z forward), with
    world `up` pointing up in the image (-y). ContractError when eye == target or the view is along `up`."""
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    n = np.linalg.norm(forward)
    if n < 1e-12:
        raise ContractError("look_at: eye and target coincide")
    forward /= n
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:
        raise ContractError("look_at: viewing direction is parallel to up")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = right, down, forward, eye
    return T


def intrinsics_for(width: int, height: int, fov_deg: float = 40.0) -> np.ndarray:
    """K (3, 3) of a square-pixel camera with horizontal field of view `fov_deg`, principal point at the
    image centre ((W - 1) / 2, (H - 1) / 2) in OpenCV's pixel-centre convention."""
    f = 0.5 * width / np.tan(np.radians(fov_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


def orbit_view(center, radius: float, azimuth_deg: float, elevation_deg: float, width: int, height: int,
               fov_deg: float = 40.0, margin: float = 1.15) -> PinholeView:
    """A camera on a sphere around `center` (metres, world) that keeps a ball of `radius` metres in view.

    azimuth 0 looks along +y (camera on the -y side), 90 along -x; elevation above the horizon."""
    center = np.asarray(center, dtype=np.float64)
    half = np.radians(fov_deg) / 2 * min(1.0, height / width)  # the narrower of the two image angles
    distance = max(float(radius), 1e-3) * margin / np.sin(half)
    a, e = np.radians(azimuth_deg), np.radians(elevation_deg)
    offset = np.array([np.sin(a) * np.cos(e), -np.cos(a) * np.cos(e), np.sin(e)])
    return PinholeView(intrinsics_for(width, height, fov_deg), width, height, look_at(center + distance * offset, center))


def fit_view(view: PinholeView, xyz, margin: float = 0.04, percentile: float = 0.5) -> PinholeView:
    """`view` with focal length and principal point changed (pose and size kept) so that the points in
    front of it fill the image: their projections' `percentile`..100-`percentile` range, plus `margin` of
    the image on each side, centred. The view unchanged when fewer than 2 points are in front."""
    uv, z = view.project(xyz)
    ok = (z > NEAR) & np.all(np.isfinite(uv), axis=1)
    if np.count_nonzero(ok) < 2:
        return view
    # normalised image coordinates (x/z, y/z) of the points
    K = view.K
    y = (uv[ok, 1] - K[1, 2]) / K[1, 1]
    x = (uv[ok, 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
    (x0, x1), (y0, y1) = np.percentile(x, [percentile, 100 - percentile]), np.percentile(y, [percentile, 100 - percentile])
    W, H = view.width, view.height
    span_x, span_y = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
    f = min(W * (1 - 2 * margin) / span_x, H * (1 - 2 * margin) / span_y)
    cx = (W - 1) / 2 - f * (x0 + x1) / 2
    cy = (H - 1) / 2 - f * (y0 + y1) / 2
    return PinholeView(np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]]), W, H, view.T_world_from_camera)


@dataclass(frozen=True, eq=False)
class Splat:
    """A splatted picture: rgb (H, W, 3) uint8 (background colour where no point), depth (H, W) float32
    z-depth metres (0 = no point), index (H, W) int64 index of the point drawn (-1 = none)."""

    rgb: np.ndarray
    depth: np.ndarray
    index: np.ndarray


def splat(xyz, colors, view: PinholeView, point_size: float = 0.004, min_px: int = 1,
          background=(255, 255, 255), shading: float = 1.0) -> Splat:
    """Draw points (N, 3) world metres with colours (N, 3) uint8 into `view`.

    Each point covers a square of side 2r + 1 pixels, r = round(f * s / (2 z) - 0.5) clipped to
    [(min_px - 1) // 2, MAX_RADIUS_PX], s = `point_size` metres (a number, or (N,) per point, e.g. from
    `point_spacing`); the nearest point wins per pixel. shading: eye-dome strength (0 = flat colours)."""
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    c = np.asarray(colors)
    if c.shape != (len(p), 3):
        raise ContractError(f"splat: colors must be ({len(p)}, 3) uint8, got {c.shape}")
    c = c.astype(np.uint8)
    W, H = view.width, view.height
    uv, z = view.project(p)
    ok = np.isfinite(z) & (z > NEAR) & np.all(np.isfinite(uv), axis=1)
    ids = np.nonzero(ok)[0]
    u = np.rint(uv[ids, 0]).astype(np.int64)
    v = np.rint(uv[ids, 1]).astype(np.int64)
    zz = z[ids]
    size = np.broadcast_to(np.asarray(point_size, dtype=np.float64), (len(p),))[ids]
    f = 0.5 * (view.K[0, 0] + view.K[1, 1])
    r = np.clip(np.rint(f * size / (2 * zz) - 0.5), (max(min_px, 1) - 1) // 2, MAX_RADIUS_PX).astype(np.int64)
    keep = (u + r >= 0) & (u - r < W) & (v + r >= 0) & (v - r < H)
    ids, u, v, zz, r = ids[keep], u[keep], v[keep], zz[keep], r[keep]
    # rank of each point by (depth, index): the nearest point has the lowest rank, ties by point index
    by_depth = np.lexsort((ids, zz))
    rank = np.empty(len(ids), dtype=np.int64)
    rank[by_depth] = np.arange(len(ids))
    best = np.full(H * W, np.iinfo(np.int64).max, dtype=np.int64)
    for radius in np.unique(r).tolist():
        sel = np.nonzero(r == radius)[0]
        du, dv = np.meshgrid(np.arange(-radius, radius + 1), np.arange(-radius, radius + 1))
        uu = (u[sel][:, None] + du.reshape(1, -1)).reshape(-1)
        vv = (v[sel][:, None] + dv.reshape(1, -1)).reshape(-1)
        inside = (uu >= 0) & (uu < W) & (vv >= 0) & (vv < H)
        np.minimum.at(best, (vv * W + uu)[inside], np.repeat(rank[sel], du.size)[inside])
    index = np.full(H * W, -1, dtype=np.int64)
    depth = np.zeros(H * W, dtype=np.float32)
    hit_pix = np.nonzero(best < len(ids))[0]
    winner = by_depth[best[hit_pix]]  # position in ids of each pixel's nearest point
    index[hit_pix] = ids[winner]
    depth[hit_pix] = zz[winner]
    index, depth = index.reshape(H, W), depth.reshape(H, W)
    rgb = np.empty((H, W, 3), dtype=np.uint8)
    rgb[:] = np.asarray(background, dtype=np.uint8)
    hit = index >= 0
    rgb[hit] = c[index[hit]]
    if shading > 0 and hit.any():
        shade = eye_dome_shading(depth, shading)
        rgb[hit] = np.rint(rgb[hit].astype(np.float32) * shade[hit][:, None]).astype(np.uint8)
    return Splat(rgb=rgb, depth=depth, index=index)


def point_spacing(xyz, cell: float = 0.03, lo: float = 0.003, hi: float = 0.03, factor: float = 1.6) -> np.ndarray:
    """(N,) float64 splat sizes in metres from the local density: a surface crossing a `cell`-sized voxel
    that holds n points has them about cell / sqrt(n) apart; that times `factor`, clipped to [lo, hi].
    (A voxel count, not a neighbour search: about 20 ms for 100k points.)"""
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if not len(p):
        return np.zeros(0)
    cells = np.floor((p - p.min(axis=0)) / cell).astype(np.int64)
    dims = cells.max(axis=0) + 1
    keys = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    return np.clip(factor * cell / np.sqrt(counts[inverse]), lo, hi)


def eye_dome_shading(depth: np.ndarray, strength: float = 1.0, radius: int = 1) -> np.ndarray:
    """(H, W) float32 factors in (0, 1]: exp(-strength * 60 * sum over the 8 neighbours at `radius` px of
    max(0, log z - log z_neighbour)); pixels without depth and their empty neighbours count as far."""
    d = np.asarray(depth, dtype=np.float64)
    logd = np.where(d > 0, np.log(np.where(d > 0, d, 1.0)), np.inf)
    pad = np.pad(logd, radius, mode="constant", constant_values=np.inf)
    H, W = d.shape
    response = np.zeros((H, W))
    for dy in (-radius, 0, radius):
        for dx in (-radius, 0, radius):
            if dx == 0 and dy == 0:
                continue
            n = pad[radius + dy:radius + dy + H, radius + dx:radius + dx + W]
            with np.errstate(invalid="ignore"):
                diff = logd - n
            response += np.where(np.isfinite(diff) & (diff > 0), diff, 0.0)
    return np.exp(-strength * 60.0 * response).astype(np.float32)
