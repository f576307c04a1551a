"""TSDF fusion of RenderedViews with Open3D's tensor `VoxelBlockGrid`.

Depth is float32 z-depth in metres (depth_scale 1), colour float32 RGB in [0, 1]. The extracted
points are sorted lexicographically by (x, y, z) so that the output does not depend on the order
of Open3D's parallel hash map: the same views give the same bytes.
"""

from __future__ import annotations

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
    min_weight: a surface point needs at least this accumulated weight (about "views that saw it").
    block_count: initial hash-map capacity in 16^3-voxel blocks (grows when needed).
    device: Open3D device string, "CPU:0" or "CUDA:0".
    """

    voxel_size: float = 0.004
    trunc_voxels: float = 2.0
    depth_max: float = 3.0
    min_weight: float = 1.0
    block_count: int = 12_000
    device: str = "CPU:0"


@dataclass(frozen=True, eq=False)
class FusedPoints:
    """Surface points extracted from a TSDF volume (world frame).

    Attributes:
        xyz: (N, 3) float32 metres.  color: (N, 3) uint8 RGB.  normal: (N, 3) float32 unit normals.
    """

    xyz: np.ndarray
    color: np.ndarray
    normal: np.ndarray


class TsdfFuser:
    """Accumulates views into one VoxelBlockGrid, then extracts surface points."""

    def __init__(self, settings: TsdfSettings = TsdfSettings()) -> None:
        self._o3d = require("open3d", "TSDF fusion")
        o3c = self._o3d.core
        self.settings = settings
        self._device = o3c.Device(settings.device)
        if settings.device.upper().startswith("CUDA") and not o3c.cuda.is_available():
            raise ContractError(f"TSDF device {settings.device} asked for, but this open3d build has no CUDA device")
        self._grid = self._o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight", "color"),
            attr_dtypes=(o3c.float32, o3c.float32, o3c.float32),
            attr_channels=((1), (1), (3)),
            voxel_size=settings.voxel_size,
            block_resolution=16,
            block_count=settings.block_count,
            device=self._device,
        )
        self.num_integrated = 0

    def integrate(self, view: RenderedView) -> None:
        if not np.any(view.depth > 0):
            return  # nothing measured: integrating would only allocate nothing
        o3d, o3c = self._o3d, self._o3d.core
        s = self.settings
        depth = o3d.t.geometry.Image(o3c.Tensor(view.depth, device=self._device))
        color = o3d.t.geometry.Image(o3c.Tensor(view.color.astype(np.float32) / 255.0, device=self._device))
        intrinsic = o3c.Tensor(view.camera.intrinsics.K, o3c.float64)
        extrinsic = o3c.Tensor(view.camera.T_camera_from_world, o3c.float64)
        blocks = self._grid.compute_unique_block_coordinates(depth, intrinsic, extrinsic, 1.0, s.depth_max)
        self._grid.integrate(blocks, depth, color, intrinsic, extrinsic, 1.0, s.depth_max, s.trunc_voxels)
        self.num_integrated += 1

    def extract(self) -> FusedPoints:
        if self.num_integrated == 0:
            empty = np.zeros((0, 3), np.float32)
            return FusedPoints(empty, np.zeros((0, 3), np.uint8), empty.copy())
        pcd = self._grid.extract_point_cloud(self.settings.min_weight)
        xyz = pcd.point.positions.cpu().numpy().astype(np.float32)
        if len(xyz) == 0:
            empty = np.zeros((0, 3), np.float32)
            return FusedPoints(empty, np.zeros((0, 3), np.uint8), empty.copy())
        color = np.clip(np.rint(pcd.point.colors.cpu().numpy() * 255.0), 0, 255).astype(np.uint8)
        normal = pcd.point.normals.cpu().numpy().astype(np.float32)
        order = np.lexsort((xyz[:, 2], xyz[:, 1], xyz[:, 0]))
        return FusedPoints(xyz[order], color[order], normal[order])


def fuse_views(views: list[RenderedView] | tuple[RenderedView, ...], settings: TsdfSettings = TsdfSettings()) -> FusedPoints:
    fuser = TsdfFuser(settings)
    for view in views:
        fuser.integrate(view)
    return fuser.extract()
