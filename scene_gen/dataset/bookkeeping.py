"""A run's records: per-scene timing, manifest.jsonl, failures.jsonl and the dataset card.

Everything here is rebuilt from the files on disk at the end of every run (and of every resumed run),
so it does not matter how the scenes were split between processes or runs:

    DIR/manifest.jsonl      one line per requested scene, by index: scene id, seed, split, status
                            ("done" / "failed"), sha256 of each of its files, points, objects, attempt,
                            and per-stage seconds (the only content that differs between runs)
    DIR/failures.jsonl      the failed scenes and why (every attempt's reason)
    DIR/dataset_card.json   counts, class histograms (objects and points), settings and versions
    DIR/README.md           the same card for people
    DIR/thumbnails.png      the first scenes' clouds on a grid (linked from README.md)

Per-scene seconds live in the scene's sidecar `timing.json`, written before its done marker.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.io import write_json_atomic, write_text_atomic

MANIFEST = "manifest.jsonl"
FAILURES = "failures.jsonl"
CARD_JSON = "dataset_card.json"
CARD_README = "README.md"
TIMING = "timing.json"
THUMBNAILS = "thumbnails.png"
#: Scenes shown in thumbnails.png (the first finished ones, by index).
THUMBNAIL_SCENES = 8


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def reason_kind(reason: str) -> str:
    """A short, number-free key for grouping failure reasons ("fusion gave N points ..." -> "fusion gave points")."""
    head = reason.split(";")[0].split(":")[0]
    words = [w for w in re.sub(r"[-+]?\d[\d.e-]*", " ", head).split() if w]
    return " ".join(words[:6]) or "unknown"


def scene_entry(root: Path, job, record: dict[str, Any], timing: dict[str, float] | None) -> dict[str, Any]:
    files = {name: {"path": rel, "sha256": sha256_of(root / rel)} for name, rel in sorted(record["files"].items())}
    return {
        "scene_id": job.scene_id, "index": job.index, "seed": job.seed, "split": job.split, "status": "done",
        "points": record["points"], "objects": len(record["objects"]), "attempt": record["attempt"],
        "files": files,
        "seconds": timing or {},
    }


def write_records(root: Path, paths, jobs, failures: dict[str, list[str]]) -> list[dict[str, Any]]:
    """manifest.jsonl and failures.jsonl from the done markers and this run's failures; returns the manifest."""
    manifest, failed = [], []
    for job in jobs:
        marker = paths.done_marker(job)
        if marker.exists():
            record = json.loads(marker.read_text())
            timing_path = marker.parent / TIMING
            timing = json.loads(timing_path.read_text()) if timing_path.exists() else None
            manifest.append(scene_entry(root, job, record, timing))
        elif job.scene_id in failures:
            reasons = failures[job.scene_id]
            failed.append({"scene_id": job.scene_id, "seed": job.seed, "reasons": reasons})
            manifest.append({"scene_id": job.scene_id, "index": job.index, "seed": job.seed, "split": job.split,
                             "status": "failed", "reasons": reasons})
    write_text_atomic(root / MANIFEST, "".join(json.dumps(m, sort_keys=True) + "\n" for m in manifest))
    write_text_atomic(root / FAILURES, "".join(json.dumps(f, sort_keys=True) + "\n" for f in failed))
    return manifest


def dataset_card(paths, jobs, run_record: dict[str, Any], versions: dict[str, str],
                 points: Counter[str]) -> dict[str, Any]:
    """Counts and class histograms of the finished scenes; `points` is their points per class name."""
    splits: Counter[str] = Counter()
    objects: Counter[str] = Counter()
    sources: dict[str, Counter[str]] = {}
    per_scene: list[int] = []
    visibility: list[list[dict[str, Any]]] = []  # scenes' per-instance visibility (output.views / visibility)
    grasps: list[dict[str, Any]] = []  # scenes' grasp label summaries (grasps.enabled)
    for job in jobs:
        marker = paths.done_marker(job)
        if not marker.exists():
            continue
        record = json.loads(marker.read_text())
        splits[job.split] += 1
        objects.update(o["class_name"] for o in record["objects"])
        for o in record["objects"]:
            name = o.get("library") or o.get("source", "procedural")
            sources.setdefault(name, Counter())[o.get("license", "unknown")] += 1
        per_scene.append(record["points"])
        if "visibility" in record:
            visibility.append(record["visibility"])
        if "grasps" in record:
            grasps.append(record["grasps"])
    cfg = run_record["config"]
    card = {
        "format": "tabletop.dataset_card", "version": 1,
        "name": f"TO-{cfg['output']['variant']} (synthetic, tabletop-toolkit)",
        "preset": run_record["preset"], "seed": run_record["seed"],
        "scenes_requested": run_record["num_scenes"],
        "scenes": {"train": splits.get("train", 0), "val": splits.get("val", 0), "test": splits.get("test", 0),
                   "failed": run_record["num_scenes"] - sum(splits.values())},
        "objects": sum(objects.values()), "points": sum(per_scene),
        "points_per_scene": ({"min": min(per_scene), "median": float(np.median(per_scene)), "max": max(per_scene)}
                             if per_scene else None),
        "class_histogram": {"objects": dict(sorted(objects.items())), "points": dict(sorted(points.items()))},
        "class_mix": class_mix_report(objects, cfg["scene"]["class_weights"]),
        "sources": [{"source": name, "objects": sum(lic.values()), "licenses": dict(sorted(lic.items()))}
                    for name, lic in sorted(sources.items())],
        "unknown_license_objects": sum(lic.get("unknown", 0) for lic in sources.values()),
        "sensor": {"camera": cfg["sensor"]["camera"], "noise": cfg["sensor"]["noise"]["preset"],
                   "views": cfg["sensor"]["num_views"], "trajectory": cfg["sensor"]["trajectory"]},
        "fusion": {"voxel_size": cfg["fusion"]["voxel_size"], "labels": cfg["labels"]["method"]},
        "format_notes": "TO-Scene layout: TO-<variant>/<split>/id<N>.npz with xyz, color, semantic_label, "
                        "instance_label, bbox; meta_data/ split lists and class means; sidecar/ scene descriptions.",
        "license": "Generated data: CC BY 4.0. Meshes: see `sources` (each object's licence is in its scene.json).",
        "versions": versions,
    }
    if visibility:  # issue 18: occlusion statistics over the run (scene_gen.views.visibility)
        from scene_gen.views.visibility import visibility_summary

        card["visibility"] = visibility_summary(visibility)
    if grasps:  # issue 19: grasp labels over the run
        card["grasps"] = grasp_summary(grasps)
    return card


def grasp_summary(scenes: list[dict[str, Any]]) -> dict[str, Any]:
    """Run totals of the scenes' grasp summaries (scene.json "grasps"): tried, success, per reason, per
    class (tried, success, success_rate) and the fewest grasps a scene got."""
    reasons: Counter[str] = Counter()
    tried: Counter[str] = Counter()
    ok: Counter[str] = Counter()
    for g in scenes:
        reasons.update(g["reasons"])
        for cls, c in g["per_class"].items():
            tried[cls] += c["tried"]
            ok[cls] += c["success"]
    total = sum(g["tried"] for g in scenes)
    return {"scenes": len(scenes), "tried": total, "success": sum(g["success"] for g in scenes),
            "min_per_scene": min(g["tried"] for g in scenes), "reasons": dict(sorted(reasons.items())),
            "per_class": {c: {"tried": tried[c], "success": ok[c], "success_rate": round(ok[c] / tried[c], 4)}
                          for c in sorted(tried)},
            "gripper": sorted({g["gripper"] for g in scenes})}


def class_mix_report(objects: Counter[str], weights: Any) -> dict[str, Any]:
    """The run's class shares next to the target mix of `scene.class_weights` (tabletop classes), and
    their Pearson correlation over the classes with a target weight > 0."""
    from scene_gen.scenes.class_mix import class_weight_table

    table = class_weight_table(weights if isinstance(weights, str) else tuple(tuple(p) for p in weights))
    total_w = sum(table.values()) or 1.0
    target = {c: w / total_w for c, w in table.items() if w > 0}
    n = sum(v for c, v in objects.items() if c in table) or 1
    observed = {c: objects.get(c, 0) / n for c in target}
    corr = None
    if len(target) > 2 and sum(objects.values()):
        a, b = np.array(list(target.values())), np.array([observed[c] for c in target])
        if a.std() > 0 and b.std() > 0:
            corr = float(np.corrcoef(a, b)[0, 1])
    return {"weights": weights if isinstance(weights, str) else "custom", "target": dict(sorted(target.items())),
            "observed": dict(sorted(observed.items())), "correlation": corr}


def card_readme(card: dict[str, Any]) -> str:
    s = card["scenes"]
    lines = [f"# {card['name']}", "",
             f"Made by `tabletop generate --preset {card['preset']} --seed {card['seed']} --num-scenes "
             f"{card['scenes_requested']}` (tabletop-toolkit {card['versions'].get('tabletop-toolkit', '?')}).", "",
             f"- scenes: {s['train']} train, {s['val']} val, {s['test']} test, {s['failed']} failed (see failures.jsonl)",
             f"- objects: {card['objects']}, points: {card['points']:,}",
             f"- sensor: {card['sensor']['camera']}, noise {card['sensor']['noise']}, {card['sensor']['views']} views "
             f"({card['sensor']['trajectory']}); fusion voxel {card['fusion']['voxel_size']} m, {card['fusion']['labels']} labels",
             "", "| mesh source | objects | licences |", "|---|---:|---|"]
    if card.get("thumbnails"):
        lines[-3:-3] = ["", f"![the first scenes: fused clouds]({card['thumbnails']})"]
    for src in card.get("sources", []):
        lic = ", ".join(f"{k} ({v})" for k, v in src["licenses"].items())
        lines.append(f"| {src['source']} | {src['objects']} | {lic} |")
    if card.get("unknown_license_objects"):
        lines += ["", f"**Warning:** {card['unknown_license_objects']} objects come from meshes of unknown licence; "
                      "check before publishing this dataset."]
    mix = card.get("class_mix") or {}
    corr = mix.get("correlation")
    lines += ["", f"Class mix `{mix.get('weights', 'uniform')}`" + (f" (correlation with the target: {corr:.3f})" if corr is not None else ""),
              "", "| class | objects | share | target share | points |", "|---|---:|---:|---:|---:|"]
    pts = card["class_histogram"]["points"]
    total = sum(card["class_histogram"]["objects"].values()) or 1
    for name, n in card["class_histogram"]["objects"].items():
        tgt = mix.get("target", {}).get(name)
        lines.append(f"| {name} | {n} | {n / total:.3f} | {'' if tgt is None else f'{tgt:.3f}'} | {pts.get(name, 0):,} |")
    vis = card.get("visibility")
    if vis:
        oc = ", ".join(f"{k} {v}" for k, v in vis["occlusion_class"].items() if v)
        lines += ["", f"Visibility ({vis['instances']} objects; mean visible fraction {vis['mean_visible_fraction']}): "
                      f"{oc}; {vis['instances_hidden_in_some_view']} hidden in some view, "
                      f"{vis['instances_without_cloud_points']} without cloud points (per scene: sidecar scene.json)"]
    gr = card.get("grasps")
    if gr:
        lines += ["", f"Grasps ({gr['tried']} tried in {gr['scenes']} scenes, {gr['success']} lifted; gripper "
                      f"{', '.join(gr['gripper'])}; per scene: sidecar grasps.npz, grasps.csv)", "",
                  "| class | tried | success rate |", "|---|---:|---:|"]
        lines += [f"| {c} | {v['tried']} | {v['success_rate']:.3f} |" for c, v in gr["per_class"].items()]
    lines += ["", card["format_notes"], "", f"License: {card['license']}", ""]
    return "\n".join(lines)


def write_thumbnails(root: Path, paths, jobs, count: int = THUMBNAIL_SCENES) -> str | None:
    """DIR/thumbnails.png: the clouds of the first `count` finished scenes rendered offscreen
    (`toolkit.vis.pictures.thumbnail_grid`), captioned "id<N> (<split>)"; returns its name relative to
    DIR, or None (and no file) when no scene is finished. Deterministic: same clouds, same bytes."""
    from toolkit.vis.pictures import CloudArrays, thumbnail_grid
    from toolkit.vis.sheet import write_png

    items = []
    for job in jobs:
        if len(items) >= count:
            break
        if not paths.done_marker(job).exists():
            continue
        with np.load(paths.cloud(job), allow_pickle=False) as z:
            labels = {k: z[k] for k in ("semantic_label", "instance_label") if k in z.files}
            cloud = CloudArrays(z["xyz"], z["color"], labels.get("semantic_label"), labels.get("instance_label"))
        items.append((f"{job.scene_id} ({job.split})", cloud))
    target = root / THUMBNAILS
    if not items:
        target.unlink(missing_ok=True)
        return None
    write_png(target, thumbnail_grid(items, title=f"the first {len(items)} scenes (fused clouds)"))
    return THUMBNAILS


def write_card(root: Path, card: dict[str, Any]) -> None:
    write_json_atomic(root / CARD_JSON, card)
    write_text_atomic(root / CARD_README, card_readme(card))
