"""Crop a fused cloud to the table's surroundings, as TO-Scene's scenes are crops around a table.

TO-Scene cut each table with its nearby floor and furniture out of a ScanNet room. A generated room
(`scene.room`) puts walls, a ceiling and furniture around the table so that views see a background;
fusion reaches up to `fusion.depth_max` into it. This keeps every object point and the background
points within `margin` metres of the table top's box in x and y and below `height` metres above the
top, so the cloud covers what a TO-Scene crop covers. World frame, metres.
"""

from __future__ import annotations

import numpy as np

from toolkit.contracts import LabelledCloud, Scene


def crop_to_table(cloud: LabelledCloud, scene: Scene, margin: float, height: float = 1.2) -> LabelledCloud:
    """`cloud` without the background points (instance <= 0) outside the table's surroundings; margin <= 0
    keeps everything. Object points (instance >= 1) are always kept."""
    if margin <= 0 or len(cloud) == 0:
        return cloud
    hx, hy = scene.table_top_size[0] / 2 + margin, scene.table_top_size[1] / 2 + margin
    xyz = cloud.xyz
    inside = (np.abs(xyz[:, 0]) <= hx) & (np.abs(xyz[:, 1]) <= hy) & (xyz[:, 2] <= scene.table_top_height + height)
    keep = inside | (cloud.instance >= 1)
    if keep.all():
        return cloud
    return LabelledCloud(xyz=xyz[keep], color=cloud.color[keep], normal=cloud.normal[keep], semantic=cloud.semantic[keep],
                         instance=cloud.instance[keep], distance=cloud.distance[keep])
