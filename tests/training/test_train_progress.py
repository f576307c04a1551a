"""Training progress and metric names: a bar/lines per epoch with the run's ETA (toolkit.progress policy),
`val_mIoU<C>` names in log lines, metrics.csv and curves.png, and old metrics.csv files still read."""

from __future__ import annotations

import csv
import io
import re
import subprocess
import sys
from contextlib import redirect_stderr
from pathlib import Path

import numpy as np
import pytest
from conftest import write_scenes

from training.config import load_train_config
from training.metrics_log import read_metrics, rename_legacy, val_columns, val_metric_names
from training.plots import curve_series, curves_png, png_data
from training.run_progress import RunProgress
from training.train import train

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "training" / "configs" / "smoke.yaml"

# the header and two rows of a metrics.csv written before the names carried the class set (an
# older run still lacked val_macc)
LEGACY_CSV = (
    "epoch,step,lr,seconds,train_loss,train_seg,train_offset,train_direction,val_miou,val_acc,val_seconds\n"
    "1,60,0.05,169.9,4.16,3.91,0.428,-0.184,,,\n"
    "2,120,0.05,266.7,3.82,3.73,0.384,-0.298,0.025025,0.664614,15.97\n"
)


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_run_eta_counts_batches_and_validations():
    clock = Clock()
    out = io.StringIO()
    run = RunProgress("lines", 1, 3, 4, {1, 2, 3}, every_s=0, clock=clock, file=out)
    run.start_epoch(1)
    assert run.eta_text() == "run ETA -"  # nothing measured yet
    for _ in range(2):
        clock.t += 2.0
        run.step(1.0)
    # 10 batches left at 2 s, no validation measured yet
    assert run.eta() == pytest.approx(20.0) and run.eta_text() == "run ETA 20s"
    for _ in range(2):
        clock.t += 2.0
        run.step(1.0)
    run.end_epoch()
    clock.t += 5.0
    run.validated(5.0)
    # 8 batches at 2 s (validation time not counted per batch) + 2 validations at 5 s
    assert run.eta() == pytest.approx(26.0) and run.eta_text() == "run ETA 26s"
    run.start_epoch(2)
    clock.t += 4.0  # a slower batch: 12 s of training for 5 batches
    run.step(0.5)
    assert run.eta() == pytest.approx(7 * 12 / 5 + 2 * 5.0)  # the current epoch's validation is still due
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("epoch 1/3: 1/4 batch (25 %), 2.0 s/batch, ETA 6s, loss 1.0000, run ETA")
    assert "epoch 1/3: 4/4 batch (100 %), done in 8s" in lines
    assert lines[-1].startswith("epoch 2/3: 1/4 batch (25 %), 4.0 s/batch, ETA 12s, loss 0.5000, run ETA 27s")
    for _ in range(3):
        clock.t += 2.0
        run.step(0.5)
    run.end_epoch()
    run.validated(5.0)
    run.start_epoch(3)
    for _ in range(4):
        run.step(0.5)
    run.end_epoch()
    run.validated(5.0)
    assert run.eta_text().startswith("run done in")
    quiet = io.StringIO()
    silent = RunProgress("lines", 1, 1, 2, set(), quiet=True, every_s=0, clock=clock, file=quiet)
    silent.start_epoch(1)
    silent.step(1.0)
    silent.step(1.0)
    silent.end_epoch()
    silent.say("summary")
    assert quiet.getvalue() == ""


def _tiny(tmp_path, *extra):
    scenes = write_scenes(tmp_path / "scenes", range(4))[0].parent
    return load_train_config(SMOKE, [f"data.train=[{scenes}]", f"data.val=[{scenes}]", "train.threads=1",
                                     "train.epochs=2", "train.log_every=1", *extra])


def test_a_tiny_run_logs_named_metrics_and_the_run_eta(tmp_path, monkeypatch):
    """2 epochs x 2 steps of the smoke model on 4 real scene files, progress as plain lines."""
    err = io.StringIO()
    with redirect_stderr(err):
        res = train(_tiny(tmp_path), tmp_path / "run", progress="lines", progress_every_s=0)
    text = err.getvalue()
    names = val_metric_names(53)  # smoke.yaml's map toscene52+background
    assert names == {"miou": "val_mIoU53", "macc": "val_mAcc53", "acc": "val_OA53"} and res.miou_name == "val_mIoU53"
    # the epoch's progress line: batches, epoch ETA, loss and the run's ETA
    assert re.search(r"^epoch 1/2: 1/2 batch \(50 %\), [\d.]+ s/batch, ETA \d+s, loss \d+\.\d{4}, run ETA \d+s$",
                     text, re.M), text
    assert re.search(r"^epoch 1/2: 2/2 batch \(100 %\), done in \d+s$", text, re.M), text
    assert re.search(r"^epoch 1 step 2/2 loss \d+\.\d{4} lr ", text, re.M), text  # log_every in lines mode
    summary = re.findall(r"^epoch (\d)/2 loss .* val mIoU53 (\d\.\d{4}) mAcc53 (\d\.\d{4}) OA53 (\d\.\d{4}) "
                         r"lr \S+ [\d.]+s, (run ETA \d+s|run done in \d+s)$", text, re.M)
    assert [s[0] for s in summary] == ["1", "2"], text
    assert summary[0][4].startswith("run ETA") and summary[1][4].startswith("run done in")
    assert "val mIoU " not in text and "val_miou" not in text
    # the same numbers in metrics.csv under the same names, and in the curves
    rows = read_metrics(tmp_path / "run" / "metrics.csv")
    header = (tmp_path / "run" / "metrics.csv").read_text().splitlines()[0].split(",")
    assert {"val_mIoU53", "val_mAcc53", "val_OA53"} <= set(header) and "val_miou" not in header
    for (_, miou, macc, oa, _), row in zip(summary, rows, strict=True):
        assert float(miou) == pytest.approx(row["val_mIoU53"], abs=5e-5)
        assert float(macc) == pytest.approx(row["val_mAcc53"], abs=5e-5)
        assert float(oa) == pytest.approx(row["val_OA53"], abs=5e-5)
    assert res.best_miou == max(r["val_mIoU53"] for r in rows)
    data = png_data(tmp_path / "run" / "curves.png")
    assert data["val_names"]["miou"] == "val_mIoU53" and np.allclose(data["val_miou"], [r["val_mIoU53"] for r in rows])
    # --no-progress: summary lines only; --quiet: nothing
    for mode, quiet, expect_summary in (("off", False, True), ("off", True, False)):
        err = io.StringIO()
        with redirect_stderr(err):
            again = train(_tiny(tmp_path), tmp_path / f"run_{mode}_{quiet}", progress=mode, quiet=quiet,
                          progress_every_s=0)
        assert again.step_losses == res.step_losses  # progress never changes the run
        out = err.getvalue()
        assert "batch (" not in out and " step " not in out
        assert ("val mIoU53" in out) == expect_summary and (out.strip() == "") == (not expect_summary), out


def test_cli_flags_quiet_and_plain_lines(tmp_path):
    cfg = [f"data.train=[{write_scenes(tmp_path / 'scenes', range(4))[0].parent}]", "train.threads=1",
           "train.epochs=1", f"data.val=[{tmp_path / 'scenes'}]"]
    base = [sys.executable, "-m", "toolkit", "train", "--config", str(SMOKE), *cfg]
    env = {"TABLETOP_PROGRESS_EVERY": "0", "OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    r = subprocess.run([*base, "--out", str(tmp_path / "a")], cwd=ROOT, capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "epoch 1/1: 1/2 batch (50 %)" in r.stderr and "run ETA" in r.stderr and "\r" not in r.stderr
    assert "best val_mIoU53 " in r.stdout
    q = subprocess.run([*base, "--out", str(tmp_path / "b"), "--quiet"], cwd=ROOT, capture_output=True, text=True,
                       env=env, timeout=300)
    assert q.returncode == 0 and q.stdout == "" and q.stderr == "", (q.stdout, q.stderr[-2000:])
    assert read_metrics(tmp_path / "b" / "metrics.csv")[0]["val_mIoU53"] == read_metrics(
        tmp_path / "a" / "metrics.csv")[0]["val_mIoU53"]


def test_legacy_metrics_csv_reads_plots_and_resumes(tmp_path):
    legacy = tmp_path / "metrics.csv"
    legacy.write_text(LEGACY_CSV)
    rows = read_metrics(legacy)
    assert val_columns(rows[0]) == ({"miou": "val_miou", "acc": "val_acc"}, None)
    s = curve_series(rows)
    assert s["val_epoch"] == [2] and s["val_miou"] == [0.025025] and s["val_macc"] == [None]
    assert s["val_names"] == {"miou": "val_miou", "macc": None} and s["val_classes"] is None
    assert png_data_of(curves_png(rows))["val_miou"] == [0.025025]
    assert rename_legacy({"val_miou": 0.1, "val_acc": 0.5, "epoch": 1}, 52) == {
        "val_mIoU52": 0.1, "val_OA52": 0.5, "epoch": 1}
    # a run whose metrics.csv has the old names resumes into the new ones, its earlier rows kept
    cfg = _tiny(tmp_path, "train.epochs=1")
    with redirect_stderr(io.StringIO()):
        first = train(cfg, tmp_path / "run", progress="off")
    path = tmp_path / "run" / "metrics.csv"
    old_rows = list(csv.DictReader(path.open()))
    text = path.read_text()
    for new, old in (("val_mIoU53", "val_miou"), ("val_mAcc53", "val_macc"), ("val_OA53", "val_acc")):
        text = text.replace(new, old)
    path.write_text(text)
    with redirect_stderr(io.StringIO()):
        train(_tiny(tmp_path, "train.epochs=2"), tmp_path / "run", resume=True, progress="off")
    rows = read_metrics(path)
    assert [int(r["epoch"]) for r in rows] == [1, 2] and "val_miou" not in rows[0]
    assert rows[0]["val_mIoU53"] == float(old_rows[0]["val_mIoU53"]) == first.metrics[0]["val_mIoU53"]


def png_data_of(png: bytes) -> dict:
    import json

    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        im.load()
        return json.loads(im.info["tabletop:data"])
