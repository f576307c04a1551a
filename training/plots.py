"""PNG figures of training and evaluation: learning curves and per-class IoU bars (matplotlib, Agg).

    curves_png(rows)                 -> bytes   train loss per epoch; val mIoU<C> and mAcc<C> per evaluation
    per_class_iou_png(names, iou)    -> bytes   one bar per class with a defined IoU, sorted

Each PNG carries the plotted numbers as JSON in a text chunk (key `tabletop:data`, read back with
`png_data(path)`), so a test or a reader can check a picture against metrics.csv / evaluation.json
without reading pixels. Output bytes are deterministic for the same inputs (no timestamp, no
Software field).
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

DATA_KEY = "tabletop:data"


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _png(fig, data: Mapping) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None, DATA_KEY: json.dumps(data, sort_keys=True)})
    return buf.getvalue()


def _finite(v: object) -> float | None:
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return None if math.isnan(f) else f


def curve_series(rows: Sequence[Mapping[str, object]]) -> dict[str, object]:
    """The plotted series of metrics rows (dicts with epoch, train_loss and the validation columns, str or
    float), new (`val_mIoU52`, ...) or legacy (`val_miou`, ...) names (`training.metrics_log.val_columns`).

    Returns {"epoch", "train_loss", "train_seg"} over every epoch with a loss, {"val_epoch", "val_miou",
    "val_macc"} over the epochs that were evaluated, and "val_names": the columns the two validation
    series came from (e.g. {"miou": "val_mIoU52", "macc": "val_mAcc52"}), "val_classes": the class count
    the names give (None for a legacy file).
    """
    from training.metrics_log import val_columns

    keys: dict[str, None] = {}
    for r in rows:
        keys.update(dict.fromkeys(r))
    cols, count = val_columns(list(keys))
    miou_col, macc_col = cols.get("miou"), cols.get("macc")
    out: dict[str, object] = {"epoch": [], "train_loss": [], "train_seg": [], "val_epoch": [], "val_miou": [],
                              "val_macc": [], "val_names": {"miou": miou_col, "macc": macc_col},
                              "val_classes": count}
    for r in rows:
        e = int(float(r["epoch"]))  # type: ignore[arg-type]
        loss = _finite(r.get("train_loss"))
        if loss is not None:
            out["epoch"].append(e)
            out["train_loss"].append(loss)
            out["train_seg"].append(_finite(r.get("train_seg")))
        miou = _finite(r.get(miou_col)) if miou_col else None
        if miou is not None:
            out["val_epoch"].append(e)
            out["val_miou"].append(miou)
            out["val_macc"].append(_finite(r.get(macc_col)) if macc_col else None)
    return out


def _label(name: str | None, fallback: str) -> str:
    return fallback if name is None else name.replace("_", " ", 1)


def curves_png(rows: Sequence[Mapping[str, object]], title: str = "") -> bytes:
    """Learning curves of metrics rows (see `curve_series`): loss (left), val mIoU / mAcc (right), labelled
    with their class set (`val mIoU52`; legacy files: `val mIoU (label-map classes)`)."""
    s = curve_series(rows)
    names, count = s["val_names"], s["val_classes"]
    fig = _figure(10, 4)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ax1.plot(s["epoch"], s["train_loss"], "-o", ms=3, color="tab:red", label="total (seg + offset + direction)")
    seg = [float("nan") if v is None else v for v in s["train_seg"]]
    ax1.plot(s["epoch"], seg, "-^", ms=3, color="tab:purple", label="semantic cross-entropy")
    ax1.legend(loc="best", fontsize=8)
    ax1.set_xlabel("epoch")
    ax1.set_ylabel("train loss")
    ax1.set_title("training loss per epoch")
    ax1.grid(alpha=0.3)
    miou_label = _label(names["miou"] if count is not None else None, "val mIoU (label-map classes)")
    macc_label = _label(names["macc"] if count is not None else None, "val mAcc (label-map classes)")
    ax2.plot(s["val_epoch"], s["val_miou"], "-o", ms=4, label=miou_label, color="tab:blue")
    macc = [float("nan") if v is None else v for v in s["val_macc"]]
    ax2.plot(s["val_epoch"], macc, "-s", ms=4, label=macc_label, color="tab:green")
    ax2.set_ylim(0, 1)
    ax2.set_xlabel("epoch")
    ax2.set_title("validation (label-map classes)" if count is None else f"validation ({count} classes)")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="best")
    if s["epoch"]:
        lo, hi = min(s["epoch"]), max(s["epoch"])
        for ax in (ax1, ax2):
            ax.set_xlim(lo - 0.5, hi + 0.5)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _png(fig, s)


def per_class_iou_png(names: Sequence[str], iou: Sequence[float | None], title: str = "per-class IoU") -> bytes:
    """Horizontal bars of the classes with a defined IoU, highest first; mean as a dashed line."""
    pairs = [(n, float(v)) for n, v in zip(names, iou, strict=True) if _finite(v) is not None]
    pairs.sort(key=lambda p: (-p[1], p[0]))
    data = {"class": [p[0] for p in pairs], "iou": [p[1] for p in pairs]}
    fig = _figure(8, max(3.0, 0.22 * len(pairs) + 1.2))
    ax = fig.add_subplot(1, 1, 1)
    y = list(range(len(pairs)))
    ax.barh(y, data["iou"], color="tab:blue")
    ax.set_yticks(y, data["class"], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("IoU")
    if pairs:
        mean = sum(data["iou"]) / len(pairs)
        ax.axvline(mean, color="k", ls="--", lw=1)
        title = f"{title} (mean {mean:.3f} over {len(pairs)} classes)"
    ax.set_title(title, fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return _png(fig, data)


def png_data(path: str | os.PathLike[str]) -> dict:
    """The JSON a figure of this module stored in its PNG text chunk (ValueError if none)."""
    from PIL import Image

    with Image.open(Path(path)) as im:
        im.load()
        text = im.info.get(DATA_KEY)
    if text is None:
        raise ValueError(f"{path}: no {DATA_KEY!r} text chunk (not a tabletop figure)")
    return json.loads(text)
