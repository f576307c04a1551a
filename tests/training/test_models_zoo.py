"""Shipped models: `--model NAME` resolves to training/models_zoo/NAME.pt; slim checkpoints predict as the full ones."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import write_scenes

from toolkit.cli.main import main as tabletop
from toolkit.errors import ConfigError
from training.checkpoint import load_checkpoint
from training.config import load_train_config
from training.inference.segment import Segmenter
from training.models_zoo import ZOO, resolve_model, shipped_models, slim_checkpoint
from training.train import train

ROOT = Path(__file__).resolve().parents[2]


def test_slim_checkpoint_predicts_exactly_as_the_training_checkpoint(tmp_path):
    scenes = write_scenes(tmp_path / "scenes", range(2))[0].parent
    cfg = load_train_config(ROOT / "training" / "configs" / "smoke.yaml",
                            [f"data.train=[{scenes}]", "train.threads=1", "train.epochs=2"])
    train(cfg, tmp_path / "run")
    full = tmp_path / "run" / "checkpoints" / "last.pt"
    slim = slim_checkpoint(full, tmp_path / "slim.pt", {"note": "test"})
    state = load_checkpoint(slim)
    assert "optimizer" not in state and "rng" not in state and state["provenance"] == {"note": "test"}
    assert slim.stat().st_size < full.stat().st_size
    data = np.load(scenes / "id0.npz")
    a = Segmenter.from_checkpoint(full, device="cpu").predict(data["xyz"], data["color"])
    b = Segmenter.from_checkpoint(resolve_model(slim), device="cpu").predict(data["xyz"], data["color"])
    assert np.array_equal(a.semantic, b.semantic) and np.array_equal(a.instance, b.instance)


def test_unknown_model_name_is_one_clear_error():
    with pytest.raises(ConfigError, match="no shipped model of that name"):
        resolve_model("no_such_model")


@pytest.mark.parametrize("name", shipped_models() or [pytest.param("none", marks=pytest.mark.skip("no shipped model"))])
def test_shipped_model_is_small_has_a_card_and_segments_a_scene_quickly(name, tmp_path):
    path = resolve_model(name)
    assert path == ZOO / f"{name}.pt" and path.stat().st_size <= 30 * 2**20
    card = (ZOO / f"{name}.md").read_text()
    for needed in ("mIoU", "AP50", "seed", "commit", "Limits", "tabletop generate", "tabletop train"):
        assert needed in card, needed
    state = load_checkpoint(path)
    prov = state["provenance"]
    assert prov["generator_commit"] in card and f"{prov['test_scenes']} " in card
    for key in ("test_miou", "test_ap50"):
        assert f"{prov[key]:.3f}" in card, key  # the card quotes the measured numbers of the checkpoint
    scene = write_scenes(tmp_path / "scenes", [0], points=60_000)[0]
    t = time.perf_counter()
    assert tabletop(["segment", "--model", name, str(scene), "--out", str(tmp_path / "pred"), "--device", "cpu"]) == 0
    assert time.perf_counter() - t < 10.0  # < 5 s per scene on an idle core; margin for a loaded machine
    doc = json.loads((tmp_path / "pred" / "segment.json").read_text())
    assert doc["model"] == name and len(doc["scenes"]) == 1


def test_a_repository_relative_remap_of_a_checkpoint_resolves_from_any_folder(tmp_path, monkeypatch):
    from training.models_zoo import label_map_spec

    monkeypatch.chdir(tmp_path)
    spec = label_map_spec("training/configs/objects_map.yaml")
    assert Path(spec) == ROOT / "training" / "configs" / "objects_map.yaml"
    assert label_map_spec("toscene52+background") == "toscene52+background"


def test_fine_tuning_the_shipped_objects_model_from_the_command_line(tmp_path, monkeypatch):
    """The way a user fine-tunes `objects` on their own scenes: `tabletop train --config cpu_frames.yaml
    train.init_from=objects` (run outside the repository) starts from the shipped weights -- the first step's
    loss is that of the shipped net, lower than a fresh net's on the same batch -- and `tabletop segment`
    reads the result."""
    scenes = write_scenes(tmp_path / "scenes", [0, 1], points=20_000)[0].parent
    monkeypatch.chdir(tmp_path)
    common = ["train", "--config", str(ROOT / "training" / "configs" / "cpu_frames.yaml"), f"data.train=[{scenes}]",
              "train.epochs=1", "train.max_steps_per_epoch=1", "data.epoch_length=2", "train.threads=1",
              "data.augment=false", "optim.lr=1e-30"]
    assert tabletop([*common, "train.init_from=objects", "--out", str(tmp_path / "tuned"), "--quiet"]) == 0
    assert tabletop([*common, "--out", str(tmp_path / "fresh"), "--quiet"]) == 0
    from training.metrics_log import read_metrics

    tuned = read_metrics(tmp_path / "tuned" / "metrics.csv")[0]["train_loss"]
    fresh = read_metrics(tmp_path / "fresh" / "metrics.csv")[0]["train_loss"]
    assert tuned < fresh
    state = load_checkpoint(tmp_path / "tuned" / "checkpoints" / "last.pt")
    assert state["config"]["train"]["init_from"] == "objects"
    assert tabletop(["segment", "--model", str(tmp_path / "tuned" / "checkpoints" / "last.pt"), str(scenes / "id0.npz"),
                     "--out", str(tmp_path / "pred"), "--device", "cpu", "--quiet"]) == 0
    assert (tmp_path / "pred" / "id0.npz").is_file()
