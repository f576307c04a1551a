"""Writing evaluation results: JSON, CSV and PNG confusion matrices, and a readable table.

Files written into the output folder (each atomically, byte-deterministic for the same results):

    evaluation.json      every metric (null where undefined), per class and per scene, and settings
    confusion_53.csv     the summed 53 x 53 confusion matrix (rows ground truth, columns prediction)
    confusion_53.png     the same, row-normalised, as an image (matplotlib if installed, else Pillow;
                         skipped with a note in evaluation.json when neither is importable)
    per_class_iou.png    bars of the 52-class IoU of every class with ground truth or prediction
                         (training.plots; the plotted values are in its `tabletop:data` text chunk)
    summary.txt          the table that `tabletop evaluate` prints
"""

from __future__ import annotations

import csv
import importlib
import io
import math
import os
from pathlib import Path

import numpy as np

from toolkit.io import ensure_writable_dir, write_bytes_atomic, write_json_atomic, write_text_atomic
from training.evaluation.runner import EvaluationResult
from training.evaluation.semantic import class_names_53

REPORT_FORMAT = "tabletop.evaluation"
REPORT_VERSION = 2  # 2: 'unpaired' and 'overlapping_instance_scenes'


def _fmt(v: float | None, pct: bool = True) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "    -"
    return f"{100 * v:5.1f}" if pct else f"{v:5.3f}"


def _listed(names: tuple[str, ...], most: int = 10) -> str:
    more = f" and {len(names) - most} more (all in evaluation.json)" if len(names) > most else ""
    return ", ".join(names[:most]) + more


def result_dict(result: EvaluationResult) -> dict:
    """The JSON document of a result (plain types; NaN as null)."""
    cfg = result.config
    return {
        "format": REPORT_FORMAT,
        "version": REPORT_VERSION,
        "semantic": {"52": result.semantic_52.to_dict(), "52_plus_background": result.semantic_bg.to_dict(),
                     "released_code_miou": result.released},
        "instance": None if result.instance is None else result.instance.to_dict(),
        "scenes": [
            {
                "name": s.name,
                "points": s.num_points,
                "gt_instances": s.num_gt_instances,
                "pred_instances": s.num_pred_instances,
                "oa_52": s.oa_52,
            }
            for s in result.scenes
        ],
        "unpaired": {
            "missing_predictions": list(result.missing_predictions),
            "unmatched_predictions": list(result.unmatched_predictions),
        },
        "overlapping_instance_scenes": result.overlapping_instances,
        "settings": {
            "instance_classes": list(cfg.classes),
            "min_region_size": cfg.min_region_size,
            "background_void": cfg.background_void,
        },
    }


def summary_table(result: EvaluationResult) -> str:
    """A fixed-width text table of the headline numbers and per-class values."""
    s52, s53, inst = result.semantic_52, result.semantic_bg, result.instance
    lines = [
        f"scenes: {len(result.scenes)}, points evaluated: {s53.num_points} (52-class: {s52.num_points})",
        "",
        "semantic        mIoU   mAcc     OA",
        f"52 classes     {_fmt(s52.miou)}  {_fmt(s52.macc)}  {_fmt(s52.oa)}",
        f"52 + backgr.   {_fmt(s53.miou)}  {_fmt(s53.macc)}  {_fmt(s53.oa)}",
        f"released-code mIoU (absent and dead class 91 count 0): 52 classes {_fmt(result.released['52'])}, "
        f"53 classes {_fmt(result.released['53'])}",
    ]
    if inst is not None:
        lines += [
            "",
            "instance (ScanNet protocol, AP over IoU 0.50:0.05:0.90)",
            f"AP {_fmt(inst.ap)}   AP50 {_fmt(inst.ap50)}   AP25 {_fmt(inst.ap25)}",
        ]
    lines += [
        "",
        f"{'class':<16} {'IoU':>5} {'Acc':>5}"
        + (f" {'AP':>5} {'AP50':>5} {'AP25':>5} {'gt':>4} {'pred':>5}" if inst is not None else ""),
    ]
    per_inst = {} if inst is None else {d["name"]: d for d in inst.per_class.values()}
    for name, iou, acc in zip(s53.class_names, s53.iou, s53.acc, strict=True):
        row = f"{name:<16} {_fmt(iou)} {_fmt(acc)}"
        d = per_inst.get(name)
        if d is not None:
            row += f" {_fmt(d['ap'])} {_fmt(d['ap50'])} {_fmt(d['ap25'])} {d['num_gt']:>4} {d['num_pred']:>5}"
        lines.append(row)
    lines.append("(per-class IoU/Acc in the 53-class space; '-' = undefined: no ground truth or prediction)")
    if result.missing_predictions:
        lines.append(f"ground truth without a prediction, left out (--allow-missing): "
                     f"{len(result.missing_predictions)}: {_listed(result.missing_predictions)}")
    if result.unmatched_predictions:
        lines.append(f"predictions without ground truth, not scored: {len(result.unmatched_predictions)}: "
                     f"{_listed(result.unmatched_predictions)}")
    return "\n".join(lines) + "\n"


def confusion_csv(conf: np.ndarray) -> str:
    names = class_names_53()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["gt\\pred", *names])
    for name, row in zip(names, conf, strict=True):
        w.writerow([name, *[int(x) for x in row]])
    return buf.getvalue()


def _normalised(conf: np.ndarray) -> np.ndarray:
    rows = conf.sum(axis=1, keepdims=True).astype(np.float64)
    return np.divide(conf, rows, out=np.zeros(conf.shape), where=rows > 0)


def confusion_png(conf: np.ndarray) -> tuple[bytes | None, str]:
    """(PNG bytes or None, how it was made or why not)."""
    norm = _normalised(conf)
    try:
        importlib.import_module("matplotlib")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        pass
    else:
        names = class_names_53()
        fig = Figure(figsize=(12, 11), dpi=100)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        im = ax.imshow(norm, cmap="viridis", vmin=0.0, vmax=1.0, interpolation="nearest")
        ax.set_xticks(range(len(names)), names, rotation=90, fontsize=6)
        ax.set_yticks(range(len(names)), names, fontsize=6)
        ax.set_xlabel("predicted")
        ax.set_ylabel("ground truth")
        ax.set_title("confusion matrix (rows normalised)")
        fig.colorbar(im, ax=ax, fraction=0.04)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", metadata={"Software": None})
        return buf.getvalue(), "matplotlib"
    try:
        from PIL import Image
    except ImportError:
        return None, "skipped: neither matplotlib nor Pillow is installed"
    cell = 10
    grey = (255 * (1.0 - norm)).astype(np.uint8)  # dark = many
    img = np.kron(grey, np.ones((cell, cell), np.uint8))
    buf = io.BytesIO()
    Image.fromarray(img, mode="L").save(buf, format="PNG")
    return buf.getvalue(), "pillow (no labels: row/column order as in confusion_53.csv)"


def write_report(result: EvaluationResult, out: str | os.PathLike[str]) -> dict[str, Path]:
    """Write the report files into `out` (created if needed); returns name -> path of what was written."""
    out = ensure_writable_dir(out)
    written: dict[str, Path] = {}
    png, how = confusion_png(result.confusion)
    doc = result_dict(result)
    doc["confusion_png"] = how
    if png is not None:
        written["png"] = write_bytes_atomic(out / "confusion_53.png", png)
    try:
        importlib.import_module("matplotlib")
    except ImportError:
        doc["per_class_iou_png"] = "skipped: matplotlib is not installed"
    else:
        from training.plots import per_class_iou_png

        s52 = result.semantic_52
        written["iou_png"] = write_bytes_atomic(out / "per_class_iou.png", per_class_iou_png(
            s52.class_names, s52.iou, title=f"52-class IoU, {len(result.scenes)} scenes"))
        doc["per_class_iou_png"] = "matplotlib"
    written["csv"] = write_text_atomic(out / "confusion_53.csv", confusion_csv(result.confusion))
    written["summary"] = write_text_atomic(out / "summary.txt", summary_table(result))
    written["json"] = write_json_atomic(out / "evaluation.json", doc)
    return written
