"""TSDF fusion of RenderedViews with Open3D's tensor `VoxelBlockGrid`.

Depth is float32 z-depth in metres (depth_scale 1), colour float32 RGB in [0, 1]. The extracted
points are sorted lexicographically by (x, y, z) so that the output does not depend on the order
of Open3D's parallel hash map: the same views give the same bytes.

The voxel lattice is shifted by half a voxel against the world frame (the grid works in a "fusion
frame" p_f = p_w + voxel/2 on every axis). Without the shift, a surface lying exactly on a voxel
centre, as the floor at z = 0 does, has TSDF values of exactly zero there, which the zero-crossing
extraction skips, and its points come out up to a voxel off.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from toolkit.contracts import RenderedView
from toolkit.errors import ContractError
from toolkit.extras import require


@dataclass(frozen=True)
class TsdfSettings:
    """Attributes:
    voxel_size: voxel edge in metres (TO-Scene: 0.004).
    trunc_voxels: truncation distance in voxels (Open3D's trunc_voxel_multiplier).
    depth_max: depth beyond this (metres) is not integrated.
    min_views: a surface point must have been observed by at least this many views (each
        observation adds weight 1; Open3D keeps voxels whose weight exceeds its threshold).
    block_resolution: voxels per block edge. Open3D integrates and extracts whole blocks, so small blocks
        waste less work on voxels far from any surface: 8^3 blocks make a default scan's fusion about
        twice as fast as 16^3 (the truncation band is 2 voxels wide, a 16^3 block 16).
    block_count: initial hash-map capacity in blocks. Allocation costs about 3 us and 10 kB per 8^3 block.
        A table scan touches 2000-7000 blocks, and Open3D doubles the capacity when an integration's new
        blocks would not fit: 16000 leaves room, so no scene pays a rehash or a peak-memory jump.
    device: Open3D device string, "CPU:0" or "CUDA:0".
    color_from_views: colour each extracted point with the pixel of the view that sees it best
        (`scene_gen.fusion.recolor`; keeps texture edges sharp) instead of the TSDF's blended voxel
        colour; the fuser then keeps each view's colour and depth until extraction.
    depth_filter: "bilateral" smooths each depth image before integration, edge-preserving, in inverse
        depth (the disparity domain, where stereo noise is uniform), like the RealSense SDK's spatial
        filter; "none" integrates the depth as given.
    filter_kernel: bilateral window in pixels (odd).
    filter_sigma: value sigma of the bilateral filter in inverse depth, 1/m (0.03 is about 0.65 px of
        D435 disparity at 848x480: steps larger than a few sigma, i.e. real edges, are kept).
    filter_spatial_sigma: spatial sigma in pixels.
    """

    voxel_size: float = 0.004
    trunc_voxels: float = 2.0
    depth_max: float = 3.0
    min_views: int = 1
    block_resolution: int = 8
    block_count: int = 16_000
    device: str = "CPU:0"
    color_from_views: bool = True
    depth_filter: str = "bilateral"
    filter_kernel: int = 5
    filter_sigma: float = 0.03
    filter_spatial_sigma: float = 2.0

    def __post_init__(self) -> None:
        for name in ("voxel_size", "trunc_voxels", "depth_max"):
            value = float(getattr(self, name))
            if not value > 0:
                raise ContractError(f"TsdfSettings.{name} must be > 0, got {value}")
            object.__setattr__(self, name, value)
        if int(self.block_resolution) < 2 or int(self.block_count) < 1:
            raise ContractError(f"TsdfSettings.block_resolution must be >= 2 and block_count >= 1, got "
                                f"{self.block_resolution} and {self.block_count}")
        if int(self.min_views) < 1:
            raise ContractError(f"TsdfSettings.min_views must be >= 1, got {self.min_views}")
        if self.depth_filter not in ("bilateral", "none"):
            raise ContractError(f"TsdfSettings.depth_filter must be bilateral or none, got {self.depth_filter!r}")
        if self.filter_kernel < 3 or self.filter_kernel % 2 == 0:
            raise ContractError(f"TsdfSettings.filter_kernel must be an odd number >= 3, got {self.filter_kernel}")


@dataclass(frozen=True, eq=False)
class FusedPoints:
    """Surface points extracted from a TSDF volume (world frame).

    Attributes:
        xyz: (N, 3) float32 metres.  color: (N, 3) uint8 RGB.  normal: (N, 3) float32 unit normals.
    """

    xyz: np.ndarray
    color: np.ndarray
    normal: np.ndarray


def open3d_intrinsic_matrix(K: np.ndarray) -> np.ndarray:
    """K for Open3D's TSDF kernels, which look a projected point up at pixel (int(u), int(v)).

    Truncation assumes pixel centres at +0.5; our convention has them at integers. Shifting the
    principal point by half a pixel makes int(u + 0.5) pick the nearest pixel, as it should. Without
    it, a tilted surface fuses up to half a pixel's worth of depth gradient off (2 mm at 45 degrees
    and 1.4 m here).
    """
    shifted = np.array(K, np.float64)
    shifted[0, 2] += 0.5
    shifted[1, 2] += 0.5
    return shifted


class TsdfFuser:
    """Accumulates views into one VoxelBlockGrid, then extracts surface points."""

    def __init__(self, settings: TsdfSettings = TsdfSettings()) -> None:
        self._o3d = require("open3d", "TSDF fusion")
        o3c = self._o3d.core
        self.settings = settings
        self._device = o3c.Device(settings.device)
        if settings.device.upper().startswith("CUDA") and not o3c.cuda.is_available():
            raise ContractError(f"TSDF device {settings.device} asked for, but this open3d build has no CUDA device")
        self._grid = _take_grid(self._o3d, settings, self._device)
        self.num_integrated = 0
        self._kept: list = []  # (camera, colour, depth) per integrated view, for color_from_views
        self._offset = np.full(3, settings.voxel_size / 2.0)
        self._T_world_from_fusion = np.eye(4)
        self._T_world_from_fusion[:3, 3] = -self._offset

    def filtered_depth(self, depth: np.ndarray) -> np.ndarray:
        """(H, W) float32 depth after the configured pre-filter (0 stays invalid)."""
        s = self.settings
        if s.depth_filter == "none":
            return depth
        o3d = self._o3d
        valid = depth > 0
        inv = np.zeros(depth.shape, np.float32)
        np.divide(np.float32(1.0), depth, out=inv, where=valid)
        out = o3d.t.geometry.Image(o3d.core.Tensor(inv)).filter_bilateral(
            s.filter_kernel, s.filter_sigma, s.filter_spatial_sigma).as_tensor().numpy().reshape(depth.shape)
        # an invalid pixel's neighbours have ~0 weight against its value 0, and vice versa: holes stay holes
        z = np.zeros(depth.shape, np.float32)
        np.divide(np.float32(1.0), out, out=z, where=valid & (out > 0))
        return z

    def integrate(self, view: RenderedView) -> bool:
        """Integrate one view; False (and nothing done) when it has no depth in (0, depth_max)."""
        self._check_not_released()
        if not np.any(view.depth > 0):
            return False  # nothing measured
        filtered = self.filtered_depth(view.depth)
        if not np.any((filtered > 0) & (filtered < np.float32(self.settings.depth_max))):
            return False  # nothing in range: Open3D would touch no block (and raise)
        o3d, o3c = self._o3d, self._o3d.core
        s = self.settings
        depth = o3d.t.geometry.Image(o3c.Tensor(filtered, device=self._device))
        color = o3d.t.geometry.Image(o3c.Tensor(view.color.astype(np.float32) / 255.0, device=self._device))
        intrinsic = o3c.Tensor(open3d_intrinsic_matrix(view.camera.intrinsics.K), o3c.float64)
        extrinsic = o3c.Tensor(view.camera.T_camera_from_world @ self._T_world_from_fusion, o3c.float64)
        # blocks within the truncation band of the measured surface (Open3D's default allocates 8 voxels deep)
        try:
            blocks = self._grid.compute_unique_block_coordinates(depth, intrinsic, extrinsic, 1.0, s.depth_max,
                                                                 s.trunc_voxels)
        except RuntimeError as exc:
            # a view whose few in-range pixels touch no block (Open3D samples the depth image sparsely):
            # nothing to integrate, as for an empty view; anything else is a real error
            if "No block is touched" in str(exc):
                return False
            raise
        self._grid.integrate(blocks, depth, color, intrinsic, extrinsic, 1.0, s.depth_max, s.trunc_voxels)
        self.num_integrated += 1
        if s.color_from_views:
            self._kept.append((view.camera, view.color, np.where(filtered < np.float32(s.depth_max), filtered, 0)))
        return True

    def _check_not_released(self) -> None:
        if self._grid is None:
            raise ContractError("TsdfFuser: used after release() gave its grid back")

    def extract(self) -> FusedPoints:
        self._check_not_released()
        if self.num_integrated == 0:
            empty = np.zeros((0, 3), np.float32)
            return FusedPoints(empty, np.zeros((0, 3), np.uint8), empty.copy())
        pcd = self._grid.extract_point_cloud(self.settings.min_views - 0.5)
        xyz = (pcd.point.positions.cpu().numpy().astype(np.float64) - self._offset).astype(np.float32)
        if len(xyz) == 0:
            empty = np.zeros((0, 3), np.float32)
            return FusedPoints(empty, np.zeros((0, 3), np.uint8), empty.copy())
        color = np.clip(np.rint(pcd.point.colors.cpu().numpy() * 255.0), 0, 255).astype(np.uint8)
        normal = pcd.point.normals.cpu().numpy().astype(np.float32)
        if self.settings.color_from_views and self._kept:
            from scene_gen.fusion.recolor import colors_from_views

            tol = max(2.0 * self.settings.voxel_size, 0.005)
            color = colors_from_views(xyz, normal, color, self._kept, tol)
        order = np.lexsort((xyz[:, 2], xyz[:, 1], xyz[:, 0]))
        return FusedPoints(xyz[order], color[order], normal[order])

    def release(self) -> None:
        """Give the grid back to this process's pool (`_take_grid`); the fuser cannot be used afterwards."""
        grid, self._grid = self._grid, None
        if grid is not None:
            _give_grid(self.settings, grid)


def fuse_views(views: list[RenderedView] | tuple[RenderedView, ...], settings: TsdfSettings = TsdfSettings()) -> FusedPoints:
    fuser = TsdfFuser(settings)
    try:
        for view in views:
            fuser.integrate(view)
        return fuser.extract()
    finally:
        fuser.release()


# ------------------------------------------------------------------------------------- grid pool
#
# A 16000-block grid is 164 MB of voxel buffers: allocating a fresh one per scene costs 0.2-0.3 s here, most
# of it the kernel faulting those pages in again. A released grid is kept (CPU only, at most one per
# settings) and handed to the next fuser emptied: every block erased and every buffer zeroed, which is what
# a new grid holds. Open3D then places the blocks at other buffer indices, so its extraction order differs,
# but `extract` sorts the points: the same views give the same bytes (tests/scene_gen/test_fusion.py).

_POOL: dict[tuple, object] = {}
_POOL_LOCK = threading.Lock()


def _pool_key(settings: TsdfSettings) -> tuple:
    return (settings.voxel_size, int(settings.block_resolution), int(settings.block_count), settings.device.upper())


def _take_grid(o3d, settings: TsdfSettings, device):
    """An empty VoxelBlockGrid for `settings`: the pooled one, emptied, or a new one."""
    o3c = o3d.core
    key = _pool_key(settings)
    with _POOL_LOCK:
        grid = _POOL.pop(key, None)
    if grid is not None:
        hashmap = grid.hashmap()
        active = hashmap.active_buf_indices()
        if active.shape[0]:
            hashmap.erase(hashmap.key_tensor()[active.to(o3c.int64)])
        for i in range(3):
            hashmap.value_tensor(i)[:] = 0
        return grid
    return o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight", "color"),
        attr_dtypes=(o3c.float32, o3c.float32, o3c.float32),
        attr_channels=((1), (1), (3)),
        voxel_size=settings.voxel_size,
        block_resolution=settings.block_resolution,
        block_count=settings.block_count,
        device=device,
    )


def _give_grid(settings: TsdfSettings, grid) -> None:
    key = _pool_key(settings)
    if not key[3].startswith("CPU") or grid.hashmap().capacity() != int(settings.block_count):
        return  # a CUDA grid, or one Open3D grew past its initial capacity: let it go
    with _POOL_LOCK:
        _POOL.setdefault(key, grid)
