"""How good a fused, labelled cloud is, measured against the scene's ground-truth meshes.

* accuracy: distance of each fused point to the nearest true surface (median / p90 / p95, metres);
* completeness: share of the true surface seen by at least `min_views` views (clean depth agrees with
  the surface point within `visibility_tolerance`) that has a fused point within `radius` (5 mm);
* label agreement: share of object points (exact instance >= 1) whose realistic label (instance and
  class) equals the exact one, and per instance the share of its exact points that the realistic labels
  gave to another instance;
* points per instance.

Surface samples are drawn area-uniformly from every mesh with a seeded generator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from scene_gen.fusion.labelling import nearest_surface
from scene_gen.geometry import SceneGeometry, pixels_of
from toolkit.contracts import LabelledCloud, RenderedView
from toolkit.seeding import make_rng


def surface_samples(geometry: SceneGeometry, spacing: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) float64 points on the scene's surfaces, about one per spacing^2 of area, and (M,) element index."""
    rng = make_rng(seed, "surface-samples")
    pts, owner = [], []
    for e, (v, f) in enumerate(zip(geometry.vertices, geometry.faces, strict=True)):
        tri = v.astype(np.float64)[f.astype(np.int64)]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        n = int(np.ceil(area.sum() / spacing**2))
        if n == 0:
            continue
        face = rng.choice(len(f), size=n, p=area / area.sum())
        r1, r2 = rng.random(n), rng.random(n)
        s = np.sqrt(r1)
        w = np.column_stack([1 - s, s * (1 - r2), s * r2])
        pts.append(np.einsum("nk,nkc->nc", w, tri[face]))
        owner.append(np.full(n, e))
    return np.concatenate(pts), np.concatenate(owner)


def views_seeing(points: np.ndarray, views: list[RenderedView] | tuple[RenderedView, ...], tolerance: float,
                 depth_max: float = np.inf) -> np.ndarray:
    """(M,) int: in how many views each world point is visible (inside the image, not beyond `depth_max`, and
    its z-depth agrees with the view's depth at the nearest pixel within `tolerance` metres). Views should hold
    clean depth."""
    count = np.zeros(len(points), np.int64)
    for view in views:
        idx, u, v, z = pixels_of(points, view.camera)
        d = view.depth[v, u]
        count[idx] += (d > 0) & (np.abs(d - z) <= tolerance) & (z <= depth_max)
    return count


@dataclass(frozen=True)
class CloudQuality:
    """Quality figures of one scene's cloud (lengths in metres, shares in 0-1)."""

    points: int
    accuracy_median: float
    accuracy_p90: float
    accuracy_p95: float
    completeness: float
    completeness_radius: float
    surface_samples_seen: int
    label_agreement: float | None = None
    worst_instance_loss: float | None = None
    points_per_instance: dict[int, int] = field(default_factory=dict)
    instance_loss: dict[int, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["points_per_instance"] = {str(k): v for k, v in self.points_per_instance.items()}
        d["instance_loss"] = {str(k): v for k, v in self.instance_loss.items()}
        return d


def label_agreement(exact: LabelledCloud, realistic: LabelledCloud) -> tuple[float, dict[int, float]]:
    """(share of exact object points whose realistic instance and class agree, per-instance share lost to
    another object instance)."""
    obj = exact.instance >= 1
    if not obj.any():
        return 1.0, {}
    agree = (exact.instance == realistic.instance) & (exact.semantic == realistic.semantic)
    losses = {}
    for iid in np.unique(exact.instance[obj]):
        mine = exact.instance == iid
        stolen = mine & (realistic.instance >= 1) & (realistic.instance != iid)
        losses[int(iid)] = float(stolen.sum() / mine.sum())
    return float(agree[obj].mean()), losses


def cloud_quality(cloud: LabelledCloud, geometry: SceneGeometry, clean_views, *, min_views: int = 2,
                  radius: float = 0.005, spacing: float = 0.004, visibility_tolerance: float = 0.004,
                  depth_max: float = np.inf, realistic: LabelledCloud | None = None, seed: int = 0) -> CloudQuality:
    """Measure `cloud` (exact labels) against the true meshes and the clean renderings of its scan.

    Completeness counts the surface that at least `min_views` views saw within `depth_max` (the range fusion
    integrates): what the scan could have reconstructed.
    """
    dist = cloud.distance if len(cloud.distance) == len(cloud) and len(cloud) else nearest_surface(geometry, cloud.xyz)[1]
    samples, _ = surface_samples(geometry, spacing, seed)
    seen = views_seeing(samples, clean_views, visibility_tolerance, depth_max) >= min_views
    if seen.any() and len(cloud):
        near, _ = cKDTree(cloud.xyz.astype(np.float64)).query(samples[seen], distance_upper_bound=radius)
        completeness = float(np.isfinite(near).mean())
    else:
        completeness = 0.0
    ids, counts = np.unique(cloud.instance[cloud.instance >= 1], return_counts=True)
    agreement, losses = (None, {}) if realistic is None else label_agreement(cloud, realistic)
    return CloudQuality(
        points=len(cloud),
        accuracy_median=float(np.median(dist)) if len(dist) else float("nan"),
        accuracy_p90=float(np.percentile(dist, 90)) if len(dist) else float("nan"),
        accuracy_p95=float(np.percentile(dist, 95)) if len(dist) else float("nan"),
        completeness=completeness,
        completeness_radius=radius,
        surface_samples_seen=int(seen.sum()),
        label_agreement=agreement,
        worst_instance_loss=max(losses.values()) if losses else (None if realistic is None else 0.0),
        points_per_instance={int(i): int(c) for i, c in zip(ids, counts, strict=True)},
        instance_loss=losses,
    )
