"""DDP over 2 CPU processes (gloo, started with torchrun) matches one process with the same global batch."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import write_scenes

from toolkit.errors import ConfigError
from training.checkpoint import load_checkpoint
from training.config import load_train_config, train_config_from_dict, with_num_classes
from training.distributed import DistInfo, GlobalBatchSchedule
from training.metrics_log import read_metrics
from training.models import build_model
from training.train import train

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "training" / "configs" / "smoke.yaml"


def _torchrun(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS="1", GLOO_SOCKET_IFNAME=os.environ.get("GLOO_SOCKET_IFNAME", "lo"))
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=400, cwd=cwd, env=env)


def test_global_batches_are_split_over_ranks_deterministically():
    one = GlobalBatchSchedule(10, 4, DistInfo(), seed=3)
    two = [GlobalBatchSchedule(10, 4, DistInfo(rank=r, world_size=2), seed=3) for r in range(2)]
    for s in (one, *two):
        s.set_epoch(5)
    global_batches = list(one)
    assert len(global_batches) == 3 and all(len(b) == 4 for b in global_batches)  # last one topped up
    assert set(np.concatenate(global_batches).tolist()) == set(range(10))
    for step, (a, b) in enumerate(zip(*two, strict=True)):
        assert sorted(a + b) == sorted(global_batches[step]) and len(a) == len(b) == 2
    again = GlobalBatchSchedule(10, 4, DistInfo(), seed=3)
    again.set_epoch(5)
    assert list(again) == global_batches
    again.set_epoch(6)
    assert list(again) != global_batches
    with pytest.raises(ConfigError, match="divisible"):
        GlobalBatchSchedule(10, 3, DistInfo(rank=0, world_size=2), seed=0)


BN_SCRIPT = textwrap.dedent("""
    import sys, torch, torch.distributed as dist
    from training.distributed import init_distributed, shutdown
    from training.models.norm import DistBatchNorm
    info = init_distributed(torch.device("cpu"))
    torch.manual_seed(0)
    x = torch.randn(30, 6) * 3 + 1          # rank 0 takes rows 0-9, rank 1 rows 10-29 (unequal counts)
    g = torch.randn(30, 6)
    rows = slice(0, 10) if info.rank == 0 else slice(10, 30)
    bn = DistBatchNorm(6)
    with torch.no_grad():
        bn.weight.uniform_(0.5, 1.5); bn.bias.uniform_(-1, 1)
    xl = x[rows].clone().requires_grad_(True)
    y = bn(xl)
    (y * g[rows]).sum().backward()
    torch.save({"y": y.detach(), "gx": xl.grad, "gw": bn.weight.grad, "rm": bn.running_mean, "rv": bn.running_var},
               sys.argv[1] + f"/rank{info.rank}.pt")
    shutdown()
""")


def test_dist_batchnorm_synchronises_statistics_and_gradients_over_gloo(tmp_path):
    script = tmp_path / "bn.py"
    script.write_text(BN_SCRIPT)
    r = _torchrun([str(script), str(tmp_path)], ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    parts = [torch.load(tmp_path / f"rank{i}.pt", weights_only=True) for i in range(2)]
    # the reference: one BatchNorm1d over all 30 rows in one process
    torch.manual_seed(0)
    x = torch.randn(30, 6) * 3 + 1
    g = torch.randn(30, 6)
    bn = torch.nn.BatchNorm1d(6)
    with torch.no_grad():
        bn.weight.uniform_(0.5, 1.5)
        bn.bias.uniform_(-1, 1)
    xr = x.clone().requires_grad_(True)
    y = bn(xr)
    (y * g).sum().backward()
    torch.testing.assert_close(torch.cat([parts[0]["y"], parts[1]["y"]]), y.detach(), rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(torch.cat([parts[0]["gx"], parts[1]["gx"]]), xr.grad, rtol=1e-5, atol=1e-5)
    # parameter gradients: each rank holds its share; DDP sums (averages) them
    torch.testing.assert_close(parts[0]["gw"] + parts[1]["gw"], bn.weight.grad, rtol=1e-5, atol=1e-5)
    for p in parts:
        torch.testing.assert_close(p["rm"], bn.running_mean, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(p["rv"], bn.running_var, rtol=1e-5, atol=1e-6)


def _settings(scenes: Path, *extra: str) -> list[str]:
    return [f"data.train=[{scenes}]", f"data.val=[{scenes}]", "train.batch_size=2", "train.threads=1",
            "model.norm=batch", "model.mnfs=true", *extra]


def _initial_state(cfg) -> dict[str, torch.Tensor]:
    from toolkit.seeding import derive_seed

    torch.manual_seed(derive_seed(cfg.train.seed, "init"))
    return build_model(with_num_classes(cfg, 53).model).state_dict()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    folder = write_scenes(tmp_path_factory.mktemp("ddp") / "scenes", range(4))[0].parent
    write_scenes(folder, [1], points=1800)  # unequal point counts: per-process means differ from the global one
    return folder


def test_two_gloo_processes_match_one_process_in_float64(scenes, tmp_path):
    """4 optimiser steps, BatchNorm + MNFS: parameters, BN statistics and losses agree to ~1e-10.

    float64 because the gradient of max-pooling is discontinuous: a 1e-7 change of the inputs
    (float32 summation order) can move a near-tied maximum and change some gradients by 1e-3, and
    SGD at lr 0.05 amplifies that over steps. In float64 no such flip occurs, so this compares the
    algorithm (sharding, synchronised BatchNorm, loss normalisation, gradient averaging) itself.
    """
    settings = _settings(scenes, "train.epochs=2", "train.precision=float64")
    r = _torchrun(["-m", "toolkit", "train", "--config", str(SMOKE), *settings, "--out", str(tmp_path / "ddp")], ROOT)
    assert r.returncode == 0, r.stderr[-4000:]
    single = train(load_train_config(SMOKE, settings), tmp_path / "single")
    ddp = load_checkpoint(tmp_path / "ddp" / "checkpoints" / "last.pt")
    assert ddp["world_size"] == 2 and ddp["step"] == 4 and single.world_size == 1
    init = _initial_state(train_config_from_dict(ddp["config"]))
    moved = 0.0
    for name, value in ddp["model"].items():
        ref = single.final_state[name]
        if value.is_floating_point():
            assert value.dtype == torch.float64
            torch.testing.assert_close(value, ref, rtol=1e-8, atol=1e-10, msg=name)
            moved = max(moved, float((ref - init[name].double()).abs().max()))
        else:
            assert torch.equal(value, ref), name
    assert moved > 1e-2  # training changed the parameters by far more than the tolerance
    a = read_metrics(tmp_path / "ddp" / "metrics.csv")
    b = read_metrics(tmp_path / "single" / "metrics.csv")
    for key in ("train_loss", "train_seg", "train_offset", "train_direction", "val_mIoU53", "val_OA53"):
        np.testing.assert_allclose([x[key] for x in a], [x[key] for x in b], rtol=1e-9, atol=1e-12, err_msg=key)


def test_two_gloo_processes_match_one_process_in_float32_for_one_step(scenes, tmp_path):
    """The default float32 path: after one step both runs agree to < 1% of the step taken."""
    settings = _settings(scenes, "train.epochs=1", "train.max_steps_per_epoch=1", "data.val=[]")
    r = _torchrun(["-m", "toolkit", "train", "--config", str(SMOKE), *settings, "--out", str(tmp_path / "ddp")], ROOT)
    assert r.returncode == 0, r.stderr[-4000:]
    single = train(load_train_config(SMOKE, settings), tmp_path / "single")
    ddp = load_checkpoint(tmp_path / "ddp" / "checkpoints" / "last.pt")
    assert ddp["world_size"] == 2 and ddp["step"] == 1
    init = _initial_state(train_config_from_dict(ddp["config"]))
    for name, value in ddp["model"].items():
        if not value.is_floating_point() or name.endswith("num_batches_tracked"):
            continue
        step = (single.final_state[name] - init[name]).abs().max()
        diff = (value - single.final_state[name]).abs().max()
        assert diff <= 0.01 * step + 1e-7, (name, float(diff), float(step))
    loss_ddp = read_metrics(tmp_path / "ddp" / "metrics.csv")[0]["train_loss"]
    assert abs(loss_ddp - single.step_losses[0]) < 1e-5 * abs(loss_ddp)
