"""How much of each object every view saw, and how many views saw each point of the fused cloud.

Per (object, view) (`ObjectInView`): the amodal pixel count (the object rendered alone, clipped to the
image; `scene_gen.views.amodal`), the visible pixel count (the renderer's own instance ids of the clean
view), the pixels of the amodal mask with a valid measured depth, both boxes, and the visible fraction
`px_visib / px_all` (BOP's `visib_fract`; 0 when the object is out of the image).

Occlusion classes of a visible fraction f (in the image): "hidden" (f = 0), "mostly_hidden" (f < 0.3),
"partly_visible" (0.3 <= f <= 0.7), "mostly_visible" (f > 0.7); "out_of_view" when px_all = 0.
An instance's class is that of its mean visible fraction over the views that have it in the image.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from scene_gen.geometry import pixels_of
from scene_gen.views.amodal import AmodalCaster, AmodalMask
from toolkit.contracts import LabelledCloud, RenderedView, Scene

OCCLUSION_CLASSES = ("hidden", "mostly_hidden", "partly_visible", "mostly_visible")
OUT_OF_VIEW = "out_of_view"
#: visible-fraction bounds of the classes after "hidden": < LOW, LOW..HIGH, > HIGH
LOW, HIGH = 0.3, 0.7


def occlusion_class(fraction: float) -> str:
    """The occlusion class of a visible fraction in [0, 1] (see the module docstring)."""
    if fraction <= 0.0:
        return "hidden"
    if fraction < LOW:
        return "mostly_hidden"
    return "partly_visible" if fraction <= HIGH else "mostly_visible"


def bbox_xywh(mask: np.ndarray) -> list[int]:
    """[x, y, w, h] (pixels, inclusive extent) of a (H, W) bool mask; [-1, -1, -1, -1] when empty (BOP)."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not len(rows):
        return [-1, -1, -1, -1]
    return [int(cols[0]), int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1)]


@dataclass(frozen=True, eq=False)
class ObjectInView:
    """One object in one view.

    Attributes:
        instance_id: the object's instance id (>= 1, the TO-Scene instance id of the scene).
        view: the view index.
        amodal: its amodal mask (cropped; union with the visible pixels).
        px_all: amodal pixels in the image. px_visib: visible pixels. px_valid: amodal pixels with a valid
            measured depth. bbox_obj / bbox_visib: [x, y, w, h] of the amodal / visible masks ([-1]*4 if empty).
    """

    instance_id: int
    view: int
    amodal: AmodalMask
    px_all: int
    px_visib: int
    px_valid: int
    bbox_obj: list[int]
    bbox_visib: list[int]

    @property
    def visible_fraction(self) -> float:
        return self.px_visib / self.px_all if self.px_all else 0.0

    @property
    def occlusion(self) -> str:
        return occlusion_class(self.visible_fraction) if self.px_all else OUT_OF_VIEW


def objects_in_views(scene: Scene, clean: tuple[RenderedView, ...],
                     measured: tuple[RenderedView, ...]) -> tuple[tuple[ObjectInView, ...], ...]:
    """Per view (in order), per object of the scene (in instance order): its ObjectInView.

    clean: the renderer's views at the true poses (instance images, cameras). measured: the same views as
    the sensor reported them (their depth gives px_valid)."""
    caster = AmodalCaster(scene.objects)
    out = []
    for i, (cv, mv) in enumerate(zip(clean, measured, strict=True)):
        k = cv.camera.intrinsics
        valid = mv.depth > 0
        visible_count = np.bincount((cv.instance + 1).ravel(), minlength=2 + max((e.instance_id for e in scene.objects), default=0))
        row = []
        for e in scene.objects:
            iid = e.instance_id
            m = caster.mask(iid, cv.camera, cv.instance, cv.depth)  # holds every visible pixel inside its box
            u0, v0, u1, v1 = m.box
            n_visible = int(visible_count[iid + 1])
            visible = cv.instance[v0:v1, u0:u1] == iid
            if int(visible.sum()) != n_visible:  # a visible pixel outside the box: work on the whole image
                full_visible = cv.instance == iid
                full = m.full(k.height, k.width) | full_visible
                x, y, w, h = bbox_xywh(full)
                m = AmodalMask((x, y, x + w, y + h), full[y:y + h, x:x + w].copy())
                u0, v0, u1, v1 = m.box
                visible = full_visible[v0:v1, u0:u1]
            amodal = m.mask
            row.append(ObjectInView(iid, i, m, px_all=int(amodal.sum()), px_visib=n_visible,
                                    px_valid=int((amodal & valid[v0:v1, u0:u1]).sum()),
                                    bbox_obj=_shifted(bbox_xywh(amodal), u0, v0),
                                    bbox_visib=_shifted(bbox_xywh(visible), u0, v0)))
        out.append(tuple(row))
    return tuple(out)


def _shifted(box: list[int], du: int, dv: int) -> list[int]:
    """A crop's [x, y, w, h] in image pixels ([-1] * 4 stays)."""
    return box if box[0] < 0 else [box[0] + du, box[1] + dv, box[2], box[3]]


def views_seeing_points(xyz: np.ndarray, clean: tuple[RenderedView, ...], tolerance: float = 0.01,
                        tolerance_z2: float = 0.012) -> np.ndarray:
    """(N,) uint8: for each world point (N, 3) metres, the number of views whose clean depth at the point's
    pixel is within tolerance + tolerance_z2 * z^2 (m) of the point's own z-depth (the view saw that surface)."""
    counts = np.zeros(len(xyz), np.uint16)
    for view in clean:
        idx, u, v, z = pixels_of(xyz, view.camera)
        d = view.depth[v, u].astype(np.float64)
        seen = (d > 0) & (np.abs(d - z) <= tolerance + tolerance_z2 * z * z)
        counts[idx[seen]] += 1
    return np.minimum(counts, 255).astype(np.uint8)


def instance_visibility(scene: Scene, per_view: tuple[tuple[ObjectInView, ...], ...],
                        cloud: LabelledCloud) -> list[dict[str, Any]]:
    """Per object (instance order) the scene.json record: visible fraction / class / pixels per view, the
    best view, the mean fraction over the views that have it in the image, its class, and its cloud points."""
    out = []
    for j, e in enumerate(scene.objects):
        cells = [row[j] for row in per_view]
        fr = [c.visible_fraction for c in cells]
        in_view = [c.visible_fraction for c in cells if c.px_all > 0]
        best = int(np.argmax(fr)) if fr else -1
        mean = float(np.mean(in_view)) if in_view else 0.0
        out.append({
            "instance_id": e.instance_id,
            "visible_fraction": [round(f, 6) for f in fr],
            "view_class": [c.occlusion for c in cells],
            "px_count_all": [c.px_all for c in cells],
            "px_count_visib": [c.px_visib for c in cells],
            "best_view": best,
            "best_visible_fraction": round(fr[best], 6) if fr else 0.0,
            "mean_visible_fraction": round(mean, 6),
            "views_in_image": len(in_view),
            "views_hidden": sum(1 for c in cells if c.px_all > 0 and c.px_visib == 0),
            "occlusion_class": occlusion_class(mean) if in_view else OUT_OF_VIEW,
            "points_in_cloud": int(np.count_nonzero(cloud.instance == e.instance_id)),
        })
    return out


def visibility_summary(records: list[list[dict[str, Any]]]) -> dict[str, Any]:
    """The dataset card's summary of the scenes' instance_visibility records (one list per scene)."""
    inst = [r for scene in records for r in scene]
    per_view = [c for r in inst for c in r["view_class"]]
    classes = (*OCCLUSION_CLASSES, OUT_OF_VIEW)
    return {
        "instances": len(inst),
        "occlusion_class": {c: sum(r["occlusion_class"] == c for r in inst) for c in classes},
        "object_views": {c: per_view.count(c) for c in classes},
        "instances_hidden_in_some_view": sum(r["views_hidden"] > 0 for r in inst),
        "instances_without_cloud_points": sum(r["points_in_cloud"] == 0 for r in inst),
        "mean_visible_fraction": round(float(np.mean([r["mean_visible_fraction"] for r in inst])), 6) if inst else None,
        "classes": {"hidden": "0", "mostly_hidden": f"< {LOW}", "partly_visible": f"{LOW}-{HIGH}",
                    "mostly_visible": f"> {HIGH}", OUT_OF_VIEW: "not in the image"},
    }
