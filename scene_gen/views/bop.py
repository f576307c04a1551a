"""`output.views: [bop]`: the BOP scenewise format (https://github.com/thodan/bop_toolkit/blob/master/docs/bop_datasets_format.md).

Under the views root (`DIR/views/TO-<variant>/bop/`):

    <split>/<scene index, 6 digits>/scene_camera.json   per view "<i>": cam_K (3x3 row-major), cam_R_w2c (3x3),
                                                         cam_t_w2c (mm), depth_scale (mm per depth unit)
    <split>/<scene>/scene_gt.json        per view: one entry per object (instance order): cam_R_m2c, cam_t_m2c (mm),
                                         obj_id (written by `finalize_bop`, see below)
    <split>/<scene>/scene_gt_info.json   per view and object: bbox_obj, bbox_visib ([x, y, w, h], -1s when empty),
                                         px_count_all, px_count_valid, px_count_visib, visib_fract
    <split>/<scene>/scene_objects.json   per object (gt index order): instance_id, mesh name, class id (ours)
    <split>/<scene>/rgb/<view 6>.png, depth/<view 6>.png (uint16 measured depth, depth * depth_scale = mm)
    <split>/<scene>/mask/<view 6>_<gt 6>.png (amodal: the object ray cast alone), mask_visib/... (visible part)
    models/obj_<id 6>.ply   each mesh in its asset frame, millimetres; models/models_info.json: per obj_id
                            diameter, min_x/y/z, size_x/y/z (mm); models/obj_ids.json: obj_id -> mesh name

Poses are the true ones (the images were rendered there; the tracked poses of the frames are not used).
Object ids: one per mesh (its `MeshAsset.name`: one pool, YCB or library mesh), 1..M in mesh-name order over
the run's finished scenes, so a mesh has the same id in every scene of a run. They are assigned at the end of
every run (`finalize_bop`), which then writes each finished scene's scene_gt.json and the models.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from scene_gen.fusion.rgbd_images import encode_depth
from scene_gen.views.frames import fast_png, put
from toolkit.io import json_dumps, write_json_atomic, write_text_atomic


def _r(x: float) -> float:
    return float(x)


def scene_folder(vroot: Path, split: str, index: int) -> Path:
    return vroot / "bop" / split / f"{index:06d}"


def _link_or_write(target: Path, source: Path | None, data) -> Path:
    """`target` as a hard link of `source` (the same bytes, already written) or else written from data()."""
    target.parent.mkdir(parents=True, exist_ok=True)
    if source is not None:
        try:
            os.link(source, target)
            return target
        except OSError:  # no hard links on this file system: copy the bytes
            return put(target, source.read_bytes())
    return put(target, data())


def write_scene_bop(folder: Path, scene, clean, measured, per_view, scale: int, frames: Path | None = None) -> list[Path]:
    """Write one scene's BOP folder except scene_gt.json into `folder` (a temporary one, renamed into place
    by the caller); depth at `scale` units per metre. `frames`: the scene's written frames folder, whose
    colour and measured depth PNGs (the same bytes) are hard-linked instead of encoded again."""
    depth_scale_mm = 1000.0 / scale
    files, cams, info = [], {}, {}
    for i, (cv, mv, row) in enumerate(zip(clean, measured, per_view, strict=True)):
        k = cv.camera.intrinsics
        T = cv.camera.T_camera_from_world
        cams[str(i)] = {"cam_K": [_r(k.fx), 0.0, _r(k.cx), 0.0, _r(k.fy), _r(k.cy), 0.0, 0.0, 1.0],
                        "cam_R_w2c": [_r(x) for x in T[:3, :3].ravel()],
                        "cam_t_w2c": [_r(x) * 1000.0 for x in T[:3, 3]], "depth_scale": depth_scale_mm}
        name = f"{i:06d}.png"
        files.append(_link_or_write(folder / "rgb" / name, frames and frames / "color" / name,
                                    lambda mv=mv: fast_png(mv.color)))
        files.append(_link_or_write(folder / "depth" / name, frames and frames / "depth" / name,
                                    lambda mv=mv, i=i: fast_png(encode_depth(mv.depth, scale, f"view {i}"))))
        entries = []
        for g, cell in enumerate(row):
            amodal = cell.amodal.full(k.height, k.width)
            visible = cv.instance == cell.instance_id
            mask_name = f"{i:06d}_{g:06d}.png"
            files.append(put(folder / "mask" / mask_name, fast_png(amodal.astype(np.uint8) * 255)))
            files.append(put(folder / "mask_visib" / mask_name, fast_png(visible.astype(np.uint8) * 255)))
            entries.append({"bbox_obj": cell.bbox_obj, "bbox_visib": cell.bbox_visib, "px_count_all": cell.px_all,
                            "px_count_valid": cell.px_valid, "px_count_visib": cell.px_visib,
                            "visib_fract": cell.visible_fraction})
        info[str(i)] = entries
    files.append(put(folder / "scene_camera.json", json_dumps(cams)))
    files.append(put(folder / "scene_gt_info.json", json_dumps(info)))
    files.append(put(folder / "scene_objects.json", json_dumps([
        {"instance_id": e.instance_id, "mesh": e.asset.name, "class_id": e.class_id} for e in scene.objects])))
    return files


def scene_gt(record: dict[str, Any], obj_ids: dict[str, int]) -> dict[str, list[dict[str, Any]]]:
    """scene_gt.json of a finished scene from its sidecar scene.json record (true camera poses, object poses)."""
    out = {}
    for i, cam in enumerate(record["cameras"]):
        T_cw = np.linalg.inv(np.asarray(cam["T_world_from_camera"], np.float64))
        entries = []
        for o in record["objects"]:
            T = T_cw @ np.asarray(o["T_world_from_object"], np.float64)
            entries.append({"cam_R_m2c": [float(x) for x in T[:3, :3].ravel()],
                            "cam_t_m2c": [float(x) * 1000.0 for x in T[:3, 3]], "obj_id": obj_ids[o["asset"]]})
        out[str(i)] = entries
    return out


def model_info(vertices_mm: np.ndarray) -> dict[str, float]:
    """BOP models_info entry of (V, 3) model vertices in mm: diameter (largest vertex distance), min, size."""
    from scipy.spatial import ConvexHull, distance

    pts = np.asarray(vertices_mm, np.float64)
    try:
        hull = pts[ConvexHull(pts).vertices]
    except Exception:  # flat or degenerate: all points
        hull = pts
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return {"diameter": float(distance.pdist(hull).max()) if len(hull) > 1 else 0.0,
            "min_x": float(lo[0]), "min_y": float(lo[1]), "min_z": float(lo[2]),
            "size_x": float(hi[0] - lo[0]), "size_y": float(hi[1] - lo[1]), "size_z": float(hi[2] - lo[2])}


def ply_text(vertices_mm: np.ndarray, faces: np.ndarray, colors: np.ndarray) -> str:
    """An ASCII PLY (BOP's model format) of a mesh: vertices x y z (mm) with red green blue, triangle faces."""
    head = ["ply", "format ascii 1.0", f"element vertex {len(vertices_mm)}", "property float x", "property float y",
            "property float z", "property uchar red", "property uchar green", "property uchar blue",
            f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    rows = [f"{x:.6f} {y:.6f} {z:.6f} {r} {g} {b}" for (x, y, z), (r, g, b) in zip(vertices_mm.tolist(), colors.tolist(), strict=True)]
    rows += [f"3 {a} {b} {c}" for a, b, c in faces.tolist()]
    return "\n".join(head + rows) + "\n"


def finalize_bop(root: Path, vroot: Path, records: list[tuple[Any, dict[str, Any]]]) -> list[Path]:
    """Object ids over the finished scenes' `(job, scene.json record)` pairs, each scene's scene_gt.json, and
    models/ (meshes from the scenes' scene.npz). Returns the files written."""
    from toolkit.contracts import Scene, load

    names = sorted({o["asset"] for _, rec in records for o in rec["objects"]})
    obj_ids = {n: k + 1 for k, n in enumerate(names)}
    files = []
    first: dict[str, tuple[Path, int]] = {}
    for job, rec in records:
        folder = scene_folder(vroot, job.split, job.index)
        files.append(write_json_atomic(folder / "scene_gt.json", scene_gt(rec, obj_ids)))
        for j, o in enumerate(rec["objects"]):
            first.setdefault(o["asset"], (root / rec["files"]["scene"], j))
    models = vroot / "bop" / "models"
    models.mkdir(parents=True, exist_ok=True)
    info, loaded = {}, {}
    for name in names:
        path, j = first[name]
        if path not in loaded:
            loaded[path] = load(Scene, path)
        asset = loaded[path].objects[j].asset
        v = np.asarray(asset.vertices, np.float64) * 1000.0
        oid = obj_ids[name]
        files.append(write_text_atomic(models / f"obj_{oid:06d}.ply", ply_text(v, asset.faces, asset.vertex_colors)))
        info[str(oid)] = model_info(v)
    for stale in models.glob("obj_*.ply"):
        if stale not in files:
            stale.unlink()
    files.append(write_json_atomic(models / "models_info.json", info))
    files.append(write_json_atomic(models / "obj_ids.json", {str(obj_ids[n]): n for n in names}))
    return files
