"""The training loop on real TO-Scene files: loss falls, exact resume, data sources, CLI, overfitting."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from conftest import write_scenes

from loaders.convert import convert_dataset
from loaders.torch import MixedDataset, ToSceneTorchDataset
from toolkit.errors import ConfigError, OutputError
from toolkit.io import write_npz_atomic
from training.checkpoint import load_checkpoint, load_model
from training.config import load_train_config, train_config_from_dict
from training.metrics_log import read_metrics
from training.train import build_datasets, evaluate, source_files, train

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "training" / "configs" / "smoke.yaml"


def _cfg(scenes: Path, *extra: str):
    return load_train_config(SMOKE, [f"data.train=[{scenes}]", f"data.val=[{scenes}]", "train.threads=1",
                                     "optim.lr_step_every=2", *extra])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One uninterrupted 6-epoch run, and the same run stopped after 3 epochs then resumed to 6."""
    tmp = tmp_path_factory.mktemp("runs")
    scenes = write_scenes(tmp / "scenes", range(4))[0].parent
    full = train(_cfg(scenes, "train.epochs=6"), tmp / "full")
    first = train(_cfg(scenes, "train.epochs=3"), tmp / "resumed")
    second = train(_cfg(scenes, "train.epochs=6"), tmp / "resumed", resume=True)
    return {"tmp": tmp, "scenes": scenes, "full": full, "first": first, "second": second}


def test_loss_falls_on_a_tiny_synthetic_set(runs):
    losses = runs["full"].step_losses
    assert len(losses) == 12  # 4 scenes, global batch 2, 6 epochs
    first, last = np.mean(losses[:3]), np.mean(losses[-3:])
    assert last < 0.7 * first, (first, last, losses)
    rows = read_metrics(runs["full"].out_dir / "metrics.csv")
    assert [int(r["epoch"]) for r in rows] == [1, 2, 3, 4, 5, 6]
    assert all(np.isfinite(r["val_mIoU53"]) and 0 <= r["val_mIoU53"] <= 1 for r in rows)
    assert rows[-1]["val_mIoU53"] > rows[0]["val_mIoU53"]


def test_resume_continues_the_same_loss_curve_exactly(runs):
    full, first, second = runs["full"], runs["first"], runs["second"]
    assert first.epochs == [1, 2, 3] and second.epochs == [4, 5, 6]
    assert first.step_losses + second.step_losses == full.step_losses  # bitwise: determinism + exact resume
    for name, value in full.final_state.items():
        assert torch.equal(value, second.final_state[name]), name
    a = read_metrics(full.out_dir / "metrics.csv")
    b = read_metrics(second.out_dir / "metrics.csv")
    keys = ("epoch", "step", "lr", "train_loss", "train_seg", "train_offset", "train_direction", "val_mIoU53")
    assert [[r[k] for k in keys] for r in a] == [[r[k] for k in keys] for r in b]
    # the learning rate halves every 2 epochs, also across the interruption (milestones 2 and 4)
    assert [r["lr"] for r in b] == [0.05, 0.05, 0.025, 0.025, 0.0125, 0.0125]


def test_tensorboard_events_hold_the_csv_scalars(runs):
    """With the `tensorboard` extra, every metric of every epoch is also a TensorBoard scalar (same values)."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = runs["full"].out_dir
    acc = EventAccumulator(str(out / "tensorboard"))
    acc.Reload()
    rows = read_metrics(out / "metrics.csv")
    for key in ("train_loss", "train_seg", "lr", "val_mIoU53"):
        events = acc.Scalars(key)
        assert [e.step for e in events] == [int(r["epoch"]) for r in rows]
        assert np.allclose([e.value for e in events], [r[key] for r in rows], rtol=1e-6), key


def test_dataloader_workers_do_not_change_the_run(runs):
    """Samples depend only on (seed, epoch, index): two worker processes give the same losses."""
    res = train(_cfg(runs["scenes"], "train.epochs=2", "data.num_workers=2"), runs["tmp"] / "workers")
    assert res.step_losses == runs["full"].step_losses[:4]


def test_checkpoint_holds_plain_state_and_rebuilds_the_model(runs):
    out = runs["full"].out_dir
    state = load_checkpoint(out / "checkpoints" / "last.pt")  # weights_only=True inside
    assert state["epoch"] == 6 and state["step"] == 12 and state["world_size"] == 1
    cfg = train_config_from_dict(state["config"])
    assert cfg.model.num_classes == 53 and cfg == train_config_from_dict(yaml.safe_load((out / "config.yaml").read_text()))
    assert len(state["class_names"]) == 53 and state["class_names"][-1] == "background"
    torch.load(out / "checkpoints" / "best.pt", weights_only=True)
    model, cfg2 = load_model(out / "checkpoints" / "last.pt")
    for name, value in runs["full"].final_state.items():
        assert torch.equal(model.state_dict()[name], value)
    # the saved model reproduces the logged validation mIoU of the last epoch
    _, val, n, _ = build_datasets(cfg2.data, cfg2.train.seed)
    from training.distributed import DistInfo

    miou, _ = evaluate(model, val, n, torch.device("cpu"), DistInfo())
    assert abs(miou - read_metrics(out / "metrics.csv")[-1]["val_mIoU53"]) < 1e-12


def test_a_finished_run_is_not_overwritten_and_resume_needs_a_checkpoint(runs, tmp_path):
    with pytest.raises(OutputError, match="already holds a run"):
        train(_cfg(runs["scenes"], "train.epochs=1"), runs["full"].out_dir)
    with pytest.raises(ConfigError, match="--resume"):
        train(_cfg(runs["scenes"], "train.epochs=1"), tmp_path / "empty", resume=True)
    with pytest.raises(ConfigError, match=r"model settings differ .*\(mnfs: True there, False here\)"):
        train(_cfg(runs["scenes"], "train.epochs=7", "model.mnfs=false"), runs["second"].out_dir, resume=True)


def test_init_from_starts_from_a_checkpoints_weights_with_a_fresh_schedule(runs, tmp_path):
    """train.init_from (fine-tuning): the run starts from the source's weights (with a learning rate too
    small to move them, its parameters end where the source's are, while a run without it ends at a fresh
    init), counts its own epochs from 1, and a source with other model settings is refused before any
    output is written."""
    source = runs["first"].out_dir / "checkpoints" / "last.pt"
    tiny = ("train.epochs=1", "optim.lr=1e-30", "optim.weight_decay=0")
    tuned = train(_cfg(runs["scenes"], *tiny, f"train.init_from={source}"), tmp_path / "tuned")
    fresh = train(_cfg(runs["scenes"], *tiny), tmp_path / "fresh")
    assert tuned.epochs == [1]
    src_params = dict(load_model(source)[0].named_parameters())
    for name, value in load_model(tmp_path / "tuned" / "checkpoints" / "last.pt")[0].named_parameters():
        assert torch.allclose(value, src_params[name], rtol=0, atol=1e-20), name
    moved = [n for n, v in load_model(tmp_path / "fresh" / "checkpoints" / "last.pt")[0].named_parameters()
             if not torch.allclose(v, src_params[n], rtol=0, atol=1e-20)]
    assert len(moved) > len(src_params) // 2
    assert tuned.step_losses[0] < fresh.step_losses[0]  # trained weights fit the same first batch better
    with pytest.raises(ConfigError, match=r"init_from: .*last\.pt.*mnfs: True there, False here"):
        train(_cfg(runs["scenes"], "train.epochs=1", "model.mnfs=false", f"train.init_from={source}"),
              tmp_path / "refused")
    assert not (tmp_path / "refused").exists()
    with pytest.raises(ConfigError, match="no such checkpoint file and no shipped model"):
        train(_cfg(runs["scenes"], "train.epochs=1", "train.init_from=nope"), tmp_path / "refused")
    assert not (tmp_path / "refused").exists()


def test_data_sources_layout_split_list_folder_and_pointcept(tmp_path):
    root = tmp_path / "ds"
    train_files = write_scenes(root / "TO-vanilla" / "train", [0, 1, 2])
    write_scenes(root / "TO-vanilla" / "val", [3])
    (root / "meta_data" / "TO-vanilla").mkdir(parents=True)
    (root / "meta_data" / "TO-vanilla" / "train.txt").write_text("tabletop0_00_id0_0.004\ntabletop2_00_id2_0.004\n")
    assert source_files(str(root), "vanilla", "train") == [train_files[0], train_files[2]]  # the split list wins
    assert [p.name for p in source_files(str(root), "vanilla", "val")] == ["id3.npz"]
    assert source_files(str(root / "meta_data" / "TO-vanilla" / "train.txt"), "vanilla", "train")[1] == train_files[2]
    assert len(source_files(str(root / "TO-vanilla" / "train"), "vanilla", "train")) == 3
    convert_dataset(root, tmp_path / "pc", to="pointcept", progress=False)
    folders = source_files(str(tmp_path / "pc"), "vanilla", "val")
    assert len(folders) == 1 and folders[0].is_dir() and (folders[0] / "coord.npy").is_file()
    with pytest.raises(ConfigError, match="TO-crowd"):
        source_files(str(root), "crowd", "train")
    with pytest.raises(ConfigError, match="does not exist"):
        source_files(str(tmp_path / "nope"), "vanilla", "train")


def test_mixed_real_and_synthetic_sources(tmp_path):
    real = write_scenes(tmp_path / "real", [10, 11])[0].parent
    synth = write_scenes(tmp_path / "synth", [20, 21, 22, 23])[0].parent
    cfg = load_train_config(SMOKE, [f"data.train=[{real},{synth}]", "data.train_ratios=[0.75,0.25]",
                                    "data.epoch_length=8", "data.train_label_maps=[toscene52+background,toscene52+background]"])
    train_set, val_set, n, names = build_datasets(cfg.data, 0)
    assert isinstance(train_set, MixedDataset) and val_set is None and n == 53
    assert train_set.counts.tolist() == [6, 2]
    assert np.bincount(train_set.source_of, minlength=2).tolist() == [6, 2]
    item = train_set[0]
    assert int(item["source"]) == int(train_set.source_of[0])
    with pytest.raises(ConfigError, match="train_ratios"):
        load_train_config(SMOKE, [f"data.train=[{real},{synth}]", "data.train_ratios=[1.0]"])
    # a remap with another class count cannot be mixed with toscene52+background
    remap = tmp_path / "coarse.yaml"
    remap.write_text("map: {mug: 0, bottle: 1}\n")
    bad = load_train_config(SMOKE, [f"data.train=[{real},{synth}]", f"data.train_label_maps=[toscene52,{remap}]"])
    with pytest.raises(ConfigError, match="different class counts"):
        build_datasets(bad.data, 0)


def test_unlabelled_scenes_are_refused(tmp_path):
    from conftest import scene_arrays

    a = scene_arrays(0, 500)
    write_npz_atomic(tmp_path / "id0.npz", {"xyz": a["xyz"], "color": a["color"]})
    cfg = load_train_config(SMOKE, [f"data.train=[{tmp_path}]", "train.epochs=1", "train.threads=1"])
    train_set = ToSceneTorchDataset([tmp_path / "id0.npz"], label_map="toscene52+background")
    from toolkit.errors import FormatError

    with pytest.raises(FormatError, match="no 'segment'"):
        train(cfg, tmp_path / "out", train_dataset=train_set, num_classes=53)


def _tabletop(*args: str, env_extra: dict | None = None) -> subprocess.CompletedProcess:
    import os

    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "toolkit", *args], capture_output=True, text=True, timeout=300,
                          cwd=ROOT, env=env)


def test_cli_trains_and_reports_bad_settings_in_one_line(runs, tmp_path):
    scenes = runs["scenes"]
    out = tmp_path / "cli"
    r = _tabletop("train", "--config", str(SMOKE), f"data.train=[{scenes}]", "train.epochs=1", "train.threads=1",
                  "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "trained 1 epoch(s)" in r.stdout
    assert (out / "metrics.csv").is_file() and (out / "checkpoints" / "last.pt").is_file()
    r = _tabletop("train", "--config", str(SMOKE), f"data.train=[{scenes}]", "train.epochs=2", "train.threads=1",
                  "--out", str(out), "--resume")
    assert r.returncode == 0, r.stderr
    assert [int(x["epoch"]) for x in read_metrics(out / "metrics.csv")] == [1, 2]
    bad = _tabletop("train", "--config", str(SMOKE), "optim.lrr=0.1", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2
    line = bad.stderr.strip().splitlines()
    assert len(line) == 1 and "optim.lrr" in line[0] and "optim.lr" in line[0]


@pytest.mark.slow
@pytest.mark.timeout(2400)
def test_overfits_one_generated_scene_to_miou_090(tmp_path):
    """A real scene from the generation pipeline (cropped to 20k points) is learnt to mIoU >= 0.9.

    About 8 minutes on one core (70 training steps of the full model on 20k points; one thread because
    two threads slow down several-fold when other processes share the two cores).
    """
    from loaders.toscene import bboxes_from_labels, toscene_arrays
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import make_scene, scene_jobs

    gen = resolve_generate_config("vanilla", None, ("sensor.width=424", "sensor.height=240", "sensor.num_views=6",
                                                    "physics.collision=convex"))
    result = make_scene(scene_jobs(1, 3, gen)[0], gen)
    arrays = toscene_arrays(result.cloud)
    xyz = arrays["xyz"]
    # keep the table top and what stands on it: the 20k points nearest the objects' centroid
    obj = arrays["instance_label"] > 0
    centre = xyz[obj].mean(axis=0)
    keep = np.sort(np.argsort(((xyz - centre) ** 2).sum(1))[:20_000])
    scene = {k: v[keep] for k, v in arrays.items() if k != "bbox"}
    scene["bbox"] = bboxes_from_labels(scene["xyz"], scene["semantic_label"], scene["instance_label"])
    (tmp_path / "scene").mkdir()
    write_npz_atomic(tmp_path / "scene" / "id0.npz", scene)
    # the default (paper) architecture with MNFS; one sample per step, no augmentation
    cfg = load_train_config(ROOT / "training" / "configs" / "default.yaml", [
        f"data.train=[{tmp_path / 'scene'}]", f"data.val=[{tmp_path / 'scene'}]", "data.max_points=20000",
        "data.augment=false", "data.num_workers=0", "train.batch_size=1", "train.epochs=70", "train.val_every=10",
        "train.save_every=0", "train.log_every=0", "optim.lr=0.05", "optim.lr_step_every=40", "train.threads=1",
    ])
    res = train(cfg, tmp_path / "run")
    assert res.best_miou >= 0.9, res.metrics[-1]


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "training" / "configs").glob("*.yaml")
                                          if not p.name.endswith("_map.yaml")))  # *_map.yaml: label maps
def test_shipped_configs_load_and_build_their_model(name):
    from training.config import with_num_classes
    from training.models import build_model

    cfg = with_num_classes(load_train_config(ROOT / "training" / "configs" / name), 53)
    model = build_model(cfg.model)
    assert sum(p.numel() for p in model.parameters()) > 0
    assert cfg.model.mnfs  # every shipped recipe is the paper's method


def test_a_shipped_configs_label_map_loads_from_any_working_folder(tmp_path, monkeypatch):
    """cpu_frames.yaml names its remap as training/configs/objects_map.yaml (repository-relative): a run
    started outside the repository still finds it (it failed with 'cannot read label remap')."""
    scenes = write_scenes(tmp_path / "scenes", [0, 1])[0].parent
    monkeypatch.chdir(tmp_path)
    cfg = load_train_config(ROOT / "training" / "configs" / "cpu_frames.yaml",
                            [f"data.train=[{scenes}]", f"data.val=[{scenes}]"])
    assert not Path(cfg.data.label_map).exists()
    train_set, val_set, n, names = build_datasets(cfg.data, 0)
    assert n == 2 and len(train_set) == 2 and val_set is not None and len(names) == 2


def test_a_mixed_run_reports_the_mix_it_drew_each_epoch(small_dataset, tmp_path):
    """Generated scenes (the real pipeline's) mixed with TO-Scene-format files written apart from it."""
    generated = small_dataset / "TO-vanilla" / "train"
    real = write_scenes(tmp_path / "real", [10, 11, 12])[0].parent
    cfg = load_train_config(SMOKE, [f"data.train=[{real},{generated}]", "data.train_ratios=[0.75,0.25]",
                                    "data.epoch_length=8", "train.epochs=2", "train.threads=1", "train.batch_size=2",
                                    "data.train_label_maps=[toscene52+background,toscene52+background]"])
    res = train(cfg, tmp_path / "run")
    rows = read_metrics(tmp_path / "run" / "metrics.csv")
    assert len(rows) == 2 and len(res.metrics) == 2
    for row in rows:
        assert row["source_shares"] == "real 6 0.750 (target 0.750); train 2 0.250 (target 0.250)", row
