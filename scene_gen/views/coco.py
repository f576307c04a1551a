"""`output.views: [coco]`: COCO instance annotations of every view, one JSON per split.

Per scene a part file `coco/parts/<split>/id<N>.json` (its images and annotations) is written with the
scene; at the end of every run the parts of the finished scenes are merged, by scene index, into
`coco/<split>.json` (`merge_coco`). Image `file_name`s are relative to the views root
(`DIR/views/TO-<variant>/`): the frames' colour images when `frames` is written too, else the images coco
writes itself under `coco/images/<split>/id<N>/`.

Ids: image id = scene index * 1000 + view index; annotation id = image id * 1000 + instance id.
Categories: the 52 TO-Scene tabletop classes, id = the raw TO-Scene id (as in `semantic_label`), name as
in `toolkit.taxonomy`. An annotation per object of a tabletop class visible in a view (px_visib > 0):
`segmentation` = uncompressed RLE ({"counts": [...], "size": [h, w]}, column-major as pycocotools) of
the visible mask (the renderer's instance ids), `area` = visible pixels, `bbox` = [x, y, w, h] of the
visible mask, iscrowd 0; also instance_id, visib_fract and bbox_obj (the amodal box).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.io import write_json_atomic
from toolkit.taxonomy import class_name, is_tabletop_id, tabletop_classes

COCO_IDS_PER_SCENE = 1000


def rle_encode(mask: np.ndarray) -> dict[str, Any]:
    """Uncompressed COCO RLE of a (H, W) bool mask: run lengths over the column-major pixels, first run = 0s."""
    flat = np.asarray(mask, bool).ravel(order="F")
    change = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
    bounds = np.concatenate([[0], change, [flat.size]])
    runs = np.diff(bounds).tolist()
    if flat.size and flat[0]:
        runs = [0, *runs]
    return {"counts": [int(r) for r in runs], "size": [int(mask.shape[0]), int(mask.shape[1])]}


def categories() -> list[dict[str, Any]]:
    return [{"id": c.id, "name": c.name, "supercategory": "tabletop"} for c in tabletop_classes()]


def scene_coco(scene, scene_index: int, clean_views, per_view, file_names: list[str]) -> dict[str, Any]:
    """The COCO images and annotations of one scene (see the module docstring)."""
    images, annotations = [], []
    class_of = {e.instance_id: e.class_id for e in scene.objects}
    for i, (view, row) in enumerate(zip(clean_views, per_view, strict=True)):
        k = view.camera.intrinsics
        image_id = scene_index * COCO_IDS_PER_SCENE + i
        images.append({"id": image_id, "file_name": file_names[i], "width": k.width, "height": k.height,
                       "scene_id": scene.scene_id, "view": i})
        for cell in row:
            cid = class_of[cell.instance_id]
            if cell.px_visib == 0 or not is_tabletop_id(cid):
                continue
            visible = view.instance == cell.instance_id
            annotations.append({
                "id": image_id * COCO_IDS_PER_SCENE + cell.instance_id, "image_id": image_id, "category_id": cid,
                "segmentation": rle_encode(visible), "area": cell.px_visib,
                "bbox": [float(x) for x in cell.bbox_visib], "iscrowd": 0,
                "instance_id": cell.instance_id, "category_name": class_name(cid),
                "visib_fract": round(cell.visible_fraction, 6), "bbox_obj": [float(x) for x in cell.bbox_obj],
            })
    return {"images": images, "annotations": annotations}


def merge_coco(parts: list[Path], target: Path, split: str) -> Path:
    """`target` = one COCO instances file from the per-scene `parts` (in the order given), written atomically."""
    images, annotations = [], []
    for p in parts:
        doc = json.loads(p.read_text())
        images += doc["images"]
        annotations += doc["annotations"]
    return write_json_atomic(target, {
        "info": {"description": f"tabletop-toolkit synthetic views, split {split}", "version": "1.0"},
        "licenses": [{"id": 1, "name": "CC BY 4.0", "url": "https://creativecommons.org/licenses/by/4.0/"}],
        "images": images, "annotations": annotations, "categories": categories()})
