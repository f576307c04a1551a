"""PNG pictures of scenes, grasps and datasets without a display (numpy splatting + Pillow).

    scene_sheet(views, cloud)      a contact sheet: per view RGB | depth (colour-mapped, shared scale with
                                   a colour bar) | instance mask; then the fused cloud rendered by RGB, by
                                   class and by instance, and a legend of the classes shown
    grasp_picture(xyz, rgb, ...)   a cloud with grasps drawn as the gripper's boxes, coloured by outcome
    thumbnail_grid(items)          small RGB renders of several clouds on a grid, each with a caption

Every function returns an (H, W, 3) uint8 image; `toolkit.vis.sheet.write_png` writes it atomically.
Inputs are plain arrays in the project's conventions: world frame metres, z up; depth float32 z-depth
metres (0 = none); labels raw semantic ids / instance ids, IGNORE_LABEL (-1) = nothing / ignore.
Colours of classes and instances are those of the rerun recordings (`toolkit.vis.rerun_log`). Same
arrays in, same pixels out: nothing here is random.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Final

import numpy as np

from toolkit.conventions import IGNORE_LABEL
from toolkit.errors import ContractError
from toolkit.vis import sheet
from toolkit.vis.rerun_log import GRASP_FAILURE, GRASP_PLANNED, GRASP_SUCCESS, class_color, instance_color
from toolkit.vis.splat import PinholeView, fit_view, orbit_view, point_spacing, splat

#: Colour of "nothing" in label images (IGNORE_LABEL) and of invalid depth.
NOTHING: Final = (0, 0, 0)
#: Colour of ignored points in a cloud (IGNORE_LABEL).
IGNORED: Final = (200, 200, 200)
OUTCOME_COLORS: Final = {"success": GRASP_SUCCESS, "failure": GRASP_FAILURE, "planned": GRASP_PLANNED}
DEPTH_MAP: Final = "turbo"


@dataclass(frozen=True, eq=False)
class ViewImages:
    """One camera's images: rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = none; instance (H, W)
    integer ids, IGNORE_LABEL where nothing was hit. Any of them may be None."""

    name: str
    rgb: np.ndarray | None = None
    depth: np.ndarray | None = None
    instance: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class CloudArrays:
    """A labelled cloud: xyz (N, 3) metres world; color (N, 3) uint8; semantic / instance (N,) ints or None."""

    xyz: np.ndarray
    color: np.ndarray | None = None
    semantic: np.ndarray | None = None
    instance: np.ndarray | None = None

    def __post_init__(self) -> None:
        xyz = np.asarray(self.xyz, dtype=np.float64).reshape(-1, 3)
        object.__setattr__(self, "xyz", xyz)
        for name in ("color", "semantic", "instance"):
            a = getattr(self, name)
            if a is not None and len(a) != len(xyz):
                raise ContractError(f"CloudArrays.{name}: {len(a)} rows for {len(xyz)} points")


# ----------------------------------------------------------------------------------------- colours


def _lookup(labels: np.ndarray, color_of, nothing) -> np.ndarray:
    a = np.asarray(labels).astype(np.int64)
    ids, inverse = np.unique(a, return_inverse=True)
    table = np.array([nothing if i == IGNORE_LABEL else color_of(int(i)) for i in ids.tolist()], dtype=np.uint8)
    return table.reshape(-1, 3)[inverse.reshape(a.shape)] if len(ids) else np.zeros((*a.shape, 3), np.uint8)


def class_colors(semantic, nothing=IGNORED) -> np.ndarray:
    """(..., 3) uint8 colours of raw semantic ids (IGNORE_LABEL -> `nothing`)."""
    return _lookup(semantic, class_color, nothing)


def instance_colors(instance, nothing=IGNORED) -> np.ndarray:
    """(..., 3) uint8 colours of instance ids (IGNORE_LABEL -> `nothing`)."""
    return _lookup(instance, instance_color, nothing)


@lru_cache(maxsize=2)
def depth_lut(name: str = DEPTH_MAP) -> np.ndarray:
    """(256, 3) uint8 of a matplotlib colour map (no pyplot, no figure)."""
    import matplotlib

    return np.rint(matplotlib.colormaps[name](np.linspace(0.0, 1.0, 256))[:, :3] * 255).astype(np.uint8)


def depth_range(depths: Sequence[np.ndarray]) -> tuple[float, float]:
    """A shared colour scale (metres) for depth images: the 1st and 99th percentiles of the valid depths,
    widened outward to 5 cm steps; (0, 1) when there is none."""
    valid = [np.asarray(d)[np.asarray(d) > 0] for d in depths if d is not None]
    valid = [v for v in valid if v.size]
    if not valid:
        return 0.0, 1.0
    v = np.concatenate(valid).astype(np.float64)
    lo, hi = np.percentile(v, [1, 99])
    lo, hi = np.floor(lo * 20) / 20, np.ceil(hi * 20) / 20
    return float(lo), float(hi if hi > lo else lo + 0.05)


def depth_colors(depth, lo: float, hi: float) -> np.ndarray:
    """(H, W, 3) uint8: depth mapped through `depth_lut` from lo (first colour) to hi; 0 -> NOTHING."""
    d = np.asarray(depth, dtype=np.float64)
    k = np.clip(np.rint((d - lo) / max(hi - lo, 1e-9) * 255), 0, 255).astype(np.int64)
    out = depth_lut()[k]
    out[~(d > 0)] = NOTHING
    return out


# ----------------------------------------------------------------------------------------- cloud renders


def cloud_view(cloud: CloudArrays, width: int, height: int, azimuth_deg: float = 30.0, elevation_deg: float = 50.0,
               fov_deg: float = 40.0, percentile: float = 0.5) -> PinholeView:
    """A camera looking at the table: it frames the objects' points (instance > 0, or semantic > 0, or all
    points when fewer than 20 are labelled), a ball around their box plus 5 cm, looked at from the given
    direction; then zoomed and shifted so that the points within 15 cm of that ball (the table around the
    objects; but the outer `percentile` % on each side) fill the picture."""
    xyz = cloud.xyz
    sel = None
    for labels in (cloud.instance, cloud.semantic):
        if labels is not None and np.count_nonzero(np.asarray(labels) > 0) >= 20:
            sel = np.asarray(labels) > 0
            break
    pts = xyz[sel] if sel is not None else xyz
    if not len(pts):
        pts = np.zeros((1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center = (lo + hi) / 2
    radius = 0.5 * float(np.linalg.norm(hi - lo)) + 0.05
    view = orbit_view(center, radius, azimuth_deg, elevation_deg, width, height, fov_deg, margin=1.0)
    near = xyz[np.linalg.norm(xyz - center, axis=1) < radius + 0.15]
    return fit_view(view, near, percentile=percentile) if len(near) >= 20 else view


def render_cloud(cloud: CloudArrays, view: PinholeView, color: str = "rgb", point_size=None) -> np.ndarray:
    """(H, W, 3) uint8 of the cloud seen from `view`, coloured by "rgb", "class" or "instance"; splat sizes
    `point_size` metres (default: from the local density, `point_spacing`)."""
    if point_size is None:
        point_size = point_spacing(cloud.xyz)
    if color == "rgb":
        c = cloud.color if cloud.color is not None else np.full((len(cloud.xyz), 3), 128, np.uint8)
    elif color == "class":
        if cloud.semantic is None:
            raise ContractError("render_cloud: the cloud has no semantic labels")
        c = class_colors(cloud.semantic)
    elif color == "instance":
        if cloud.instance is None:
            raise ContractError("render_cloud: the cloud has no instance labels")
        c = instance_colors(cloud.instance)
    else:
        raise ContractError(f"render_cloud: color must be rgb, class or instance, got {color!r}")
    return splat(cloud.xyz, c, view, point_size=point_size, shading=0.0 if color == "rgb" else 0.5).rgb


def class_legend(semantic, width: int, limit: int = 40) -> np.ndarray:
    """A legend of the classes present (raw ids > 0), by number of points."""
    from toolkit.taxonomy import class_name

    ids, counts = np.unique(np.asarray(semantic).astype(np.int64), return_counts=True)
    order = np.argsort(-counts, kind="stable")
    entries = []
    for i in ids[order].tolist():
        if i <= 0:
            continue
        try:
            name = class_name(i)
        except KeyError:
            name = f"class {i}"
        entries.append((class_color(i), name))
    return sheet.legend(entries[:limit], width)


# ----------------------------------------------------------------------------------------- sheets


def scene_sheet(views: Sequence[ViewImages], cloud: CloudArrays | None, title: str = "", panel_width: int = 320,
                cloud_width: int = 400) -> np.ndarray:
    """The contact sheet of one scene (layout in the module docstring); `views` may be empty and `cloud`
    None, not both."""
    if not views and cloud is None:
        raise ContractError("scene_sheet: nothing to draw (no views and no cloud)")
    rows: list[list[sheet.Panel | np.ndarray]] = []
    lo, hi = depth_range([v.depth for v in views])
    for v in views:
        row: list[sheet.Panel | np.ndarray] = []
        if v.rgb is not None:
            row.append(sheet.Panel(sheet.resize(np.asarray(v.rgb, np.uint8), panel_width), f"{v.name} RGB"))
        if v.depth is not None:
            row.append(sheet.Panel(sheet.resize(depth_colors(v.depth, lo, hi), panel_width, nearest=True),
                                   f"{v.name} depth ({DEPTH_MAP}, {lo:.2f}-{hi:.2f} m)"))
        if v.instance is not None:
            n = int(np.count_nonzero(np.unique(v.instance) > 0))
            row.append(sheet.Panel(sheet.resize(instance_colors(v.instance, NOTHING), panel_width, nearest=True),
                                   f"{v.name} instances ({n} objects)"))
        if v.depth is not None:
            h = row[-1].image.shape[0] if isinstance(row[-1], sheet.Panel) else panel_width
            row.append(sheet.colorbar(depth_lut(), lo, hi, h + sheet.TITLE_PX + 6))
        rows.append(row)
    if cloud is not None:
        h = round(cloud_width * 0.75)
        view = cloud_view(cloud, cloud_width, h)
        sizes = point_spacing(cloud.xyz)
        row = [sheet.Panel(render_cloud(cloud, view, "rgb", sizes), f"cloud RGB ({len(cloud.xyz):,} points)")]
        if cloud.semantic is not None:
            row.append(sheet.Panel(render_cloud(cloud, view, "class", sizes), "cloud by class"))
        if cloud.instance is not None:
            n = int(np.count_nonzero(np.unique(cloud.instance) > 0))
            row.append(sheet.Panel(render_cloud(cloud, view, "instance", sizes), f"cloud by instance ({n} objects)"))
        rows.append(row)
        if cloud.semantic is not None:
            rows.append([class_legend(cloud.semantic, len(row) * (cloud_width + sheet.GAP))])
    return sheet.framed(sheet.grid(rows), title=title)


def _segment_pixels(view: PinholeView, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels (u, v) int64 and depths z of the 3D segment a-b (world), sampled every half pixel; points
    behind the near plane dropped."""
    uv, z = view.project(np.stack([a, b]))
    if np.all(np.isfinite(uv)) and np.all(z > 0):
        n = int(np.clip(np.ceil(2 * np.linalg.norm(uv[1] - uv[0])), 2, 20000))
    else:
        n = 400
    t = np.linspace(0.0, 1.0, n)[:, None]
    uv, z = view.project(a[None] * (1 - t) + b[None] * t)
    ok = (z > 0.02) & np.all(np.isfinite(uv), axis=1)
    return np.rint(uv[ok, 0]).astype(np.int64), np.rint(uv[ok, 1]).astype(np.int64), z[ok]


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(corners[i] != corners[j]) == 1:
                edges.append((corners[i], corners[j]))
    return edges


def draw_grasps(image: np.ndarray, depth: np.ndarray, view: PinholeView, poses, boxes, colors,
                hidden_alpha: float = 0.35, thickness: int = 2) -> np.ndarray:
    """`image` (H, W, 3) uint8 with each grasp's boxes drawn as wireframes: poses (K, 4, 4)
    T_world_from_grasp, boxes (B, 2, 3) min/max corners in the grasp frame (metres), colors K RGB.
    An edge pixel behind the cloud (`depth` > 0 and nearer than the edge by more than 1 cm) is blended in
    at `hidden_alpha`, once per grasp; a visible one is painted. Far grasps first, near ones over them."""
    out = np.asarray(image, dtype=np.uint8).copy()
    H, W = out.shape[:2]
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    B = np.asarray(boxes, dtype=np.float64).reshape(-1, 2, 3)
    if len(colors) != len(P):
        raise ContractError(f"draw_grasps: {len(colors)} colours for {len(P)} grasps")
    d = np.asarray(depth, dtype=np.float64)
    order = np.argsort(-view.project(P[:, :3, 3])[1], kind="stable") if len(P) else []
    for k in order:
        T, color = P[k], np.asarray(colors[k], dtype=np.float64)
        visible = np.zeros((H, W), dtype=bool)
        hidden = np.zeros((H, W), dtype=bool)
        for lo, hi in B:
            for a, b in _box_edges(lo, hi):
                u, v, z = _segment_pixels(view, T[:3, :3] @ a + T[:3, 3], T[:3, :3] @ b + T[:3, 3])
                for du in range(thickness):
                    for dv in range(thickness):
                        uu, vv = u + du, v + dv
                        ok = (uu >= 0) & (uu < W) & (vv >= 0) & (vv < H)
                        uu, vv, zz = uu[ok], vv[ok], z[ok]
                        behind = (d[vv, uu] > 0) & (d[vv, uu] < zz - 0.01)
                        hidden[vv[behind], uu[behind]] = True
                        visible[vv[~behind], uu[~behind]] = True
        blend = hidden & ~visible
        out[blend] = np.rint(hidden_alpha * color + (1 - hidden_alpha) * out[blend]).astype(np.uint8)
        out[visible] = color.astype(np.uint8)
    return out


def outcome_colors(outcomes: Sequence[str]) -> list[tuple[int, int, int]]:
    """RGB per outcome ("success", "failure", "planned"); ContractError naming any other value."""
    bad = sorted({o for o in outcomes if o not in OUTCOME_COLORS})
    if bad:
        raise ContractError(f"grasp outcomes must be one of {sorted(OUTCOME_COLORS)}, got {bad}")
    return [OUTCOME_COLORS[o] for o in outcomes]


def grasp_picture(xyz, rgb, poses, boxes, outcomes: Sequence[str], title: str = "", width: int = 560,
                  height: int = 420, azimuths: Sequence[float] = (30.0, 210.0), elevation_deg: float = 45.0,
                  instance=None, fade: float = 0.45) -> np.ndarray:
    """A cloud (xyz (N, 3) world metres, rgb (N, 3) uint8 or None for instance colours, faded toward white
    by `fade` so the grippers stand out) with grasps: poses (K, 4, 4) T_world_from_grasp, boxes (B, 2, 3) gripper boxes in the
    grasp frame (`GripperGeometry.boxes`), outcomes K of "success" / "failure" / "planned". One panel per
    azimuth, framed on the objects (`instance` > 0 when given) and the grasps, and a legend of the outcomes
    that occur, with their counts."""
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    if len(outcomes) != len(P):
        raise ContractError(f"grasp_picture: {len(outcomes)} outcomes for {len(P)} grasps")
    colors = outcome_colors(outcomes)
    if rgb is None:  # no colours: grey background, objects by instance
        if instance is None:
            rgb = np.full((len(np.asarray(xyz).reshape(-1, 3)), 3), 150, np.uint8)
        else:
            rgb = np.where((np.asarray(instance) > 0)[:, None], instance_colors(instance), np.uint8(150))
    c = np.asarray(rgb, dtype=np.float64)
    faded = np.rint(c + (255.0 - c) * fade).astype(np.uint8)
    cloud = CloudArrays(xyz, faded, None, instance)
    framing = cloud
    if len(P):  # frame the objects and the grippers' boxes together
        B = np.asarray(boxes, dtype=np.float64).reshape(-1, 2, 3)
        corners = np.array([[B[b, i, 0], B[b, j, 1], B[b, k, 2]] for b in range(len(B))
                            for i in (0, 1) for j in (0, 1) for k in (0, 1)]).reshape(-1, 3)
        tips = (P[:, None, :3, :3] @ corners[None, :, :, None])[..., 0] + P[:, None, :3, 3]
        objects = cloud.xyz if instance is None else cloud.xyz[np.asarray(instance) > 0]
        framing = CloudArrays(np.concatenate([objects, tips.reshape(-1, 3)]))
    panels = []
    sizes = point_spacing(cloud.xyz)
    for az in azimuths:
        view = cloud_view(framing, width, height, az, elevation_deg, percentile=0.0)  # every gripper in view
        s = splat(cloud.xyz, faded, view, point_size=sizes, shading=0.5)
        img = draw_grasps(s.rgb, s.depth, view, P, boxes, colors)
        panels.append(sheet.Panel(img, f"azimuth {az:g} deg"))
    counts = {o: sum(1 for x in outcomes if x == o) for o in OUTCOME_COLORS}
    entries = [(OUTCOME_COLORS[o], f"{o} ({counts[o]})") for o in OUTCOME_COLORS if counts[o]]
    rows: list[list[sheet.Panel | np.ndarray]] = [panels, [sheet.legend(entries, len(panels) * (width + sheet.GAP))]]
    return sheet.framed(sheet.grid(rows), title=title or f"{len(P)} grasps")


def thumbnail(cloud: CloudArrays, width: int = 240, height: int = 180) -> np.ndarray:
    """A small RGB render of a cloud, framed on its objects."""
    return render_cloud(cloud, cloud_view(cloud, width, height), "rgb")


def thumbnail_grid(items: Sequence[tuple[str, CloudArrays]], columns: int = 4, width: int = 240,
                   height: int = 180, title: str = "") -> np.ndarray:
    """Thumbnails of (caption, cloud) pairs on a grid of `columns` columns."""
    if not items:
        raise ContractError("thumbnail_grid: no scenes")
    panels = [sheet.Panel(thumbnail(cloud, width, height), caption) for caption, cloud in items]
    rows = [panels[i:i + columns] for i in range(0, len(panels), columns)]
    return sheet.framed(sheet.grid(rows), title=title)
