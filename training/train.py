"""The training loop of `tabletop train`: data, model, SGD + MultiStepLR, AMP, DDP, checkpoints, metrics.

    result = train(load_train_config("training/configs/smoke.yaml"), out_dir="runs/smoke")

Output folder (rank 0 writes):
    config.yaml               the resolved config (model.num_classes filled in)
    metrics.csv               one row per epoch: lr, seconds, train loss parts, val_mIoU<C> / val_OA<C> /
                              val_mAcc<C> (C = the label map's class count: 52, 53, ...; metrics_log)
    curves.png                train loss per epoch, val mIoU<C> and mAcc<C> per evaluation (training.plots)
    class_weights.yaml        points and CE weight per class, when loss.class_weighting is set
    tensorboard/              the same scalars, when the `tensorboard` package is installed
    checkpoints/last.pt       after every epoch; best.pt at the best val mIoU; epoch_NNNN.pt if asked

Determinism: parameters are initialised from `derive_seed(train.seed, "init")`, the batches of
epoch e from `make_rng(seed, "batches", e)` and every sample's augmentation from
`make_rng(seed, "sample", e, index)` (loaders.torch), independent of DataLoader workers; on CPU two
runs with the same config produce the same numbers, and a run resumed from `last.pt` continues
exactly as the uninterrupted one (epoch granularity). Under torchrun, `train.batch_size` is the
global batch, split over the processes; loss denominators are global counts (see losses.py).

Progress (rank 0, stderr; `training.run_progress`): a bar per epoch over its batches with the loss and
an ETA for the whole run (plain lines every 30 s when stderr is not a terminal), and one summary line
per epoch; `progress="off"` drops the bar/lines, `quiet=True` everything. `train.log_every` step lines
are printed in the plain-lines mode only (on a terminal the bar shows the loss).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import yaml
from torch.utils.data import DataLoader, Dataset

from loaders.label_maps import get_label_map
from loaders.pointcept import is_scene_folder
from loaders.torch import (
    Compose,
    Crop,
    GridSample,
    MixedDataset,
    MixSource,
    ToSceneTorchDataset,
    collate_points,
    eval_transforms,
    train_transforms,
)
from loaders.torch.dataset import load_sample
from loaders.toscene import TosceneDataset, discover, read_split_list
from toolkit.config import config_to_dict
from toolkit.errors import ConfigError, FormatError, OutputError
from toolkit.io import ensure_writable_dir, write_text_atomic
from toolkit.progress import resolve_mode
from toolkit.seeding import derive_seed
from training.checkpoint import (
    load_checkpoint,
    load_scheduler_state,
    rng_state,
    save_checkpoint,
    scheduler_state,
    set_rng_state,
    unwrap,
)
from training.config import DataConfig, TrainConfig, with_num_classes
from training.devices import resolve_device as _resolve_device
from training.distributed import (
    DistInfo,
    GlobalBatchSchedule,
    all_reduce_sum,
    barrier,
    env_world,
    init_distributed,
)
from training.losses import combine, loss_sums
from training.metrics_log import ConfusionMatrix, MetricsLogger, val_metric_names
from training.models import build_model
from training.run_progress import RunProgress
from training.sampling import class_weights, label_counts, recipe_transforms

# ----------------------------------------------------------------------------------------------- data


def source_files(source: str, variant: str, split: str) -> list[Path]:
    """Scene files of one data source (see DataConfig); ConfigError naming the source otherwise."""
    path = Path(source)
    if not path.exists():
        raise ConfigError(f"config: data source {source!r} does not exist")
    if path.is_file():
        if path.suffix == ".txt":
            return read_split_list(path)
        if path.suffix == ".npz":
            return [path]
        raise ConfigError(f"config: data source {source!r} is a file but not a split list (.txt) or a scene (.npz)")
    if is_scene_folder(path):
        return [path]
    if discover(path):
        ds = TosceneDataset(path, variant)
        if ds.folder is None:
            found = ", ".join(d.folder_name for d in discover(path))
            raise ConfigError(f"config: data source {source!r} has no TO-{variant} folder (it has {found}); "
                              f"set data.variant")
        data_dir = ds.data_dir(split)
        if data_dir is not None and not any(data_dir.glob("*.npz")):
            folders = sorted(d for d in data_dir.iterdir() if is_scene_folder(d))
            if folders:  # a Pointcept mirror of the layout
                return folders
        return ds.files(split)
    files = sorted(path.glob("*.npz")) + sorted(d for d in path.iterdir() if is_scene_folder(d))
    if not files:
        raise ConfigError(f"config: data source {source!r} holds no .npz scenes, Pointcept scene folders or "
                          f"TO-<variant> folders")
    return files


def _train_transform(cfg: DataConfig) -> Callable:
    if cfg.crop == "object":
        return recipe_transforms(cfg.voxel_size, cfg.max_points, cfg.augment, "object", cfg.crop_object_share)
    if cfg.augment:
        return train_transforms(cfg.voxel_size, cfg.max_points)
    return Compose([GridSample(cfg.voxel_size, return_inverse=False), Crop(cfg.max_points)])


def train_label_counts(train_set: Dataset, num_classes: int, voxel_size: float) -> np.ndarray:
    """(C,) points per class of the train scenes, voxelised at `voxel_size` (first point per voxel).

    Reads every file of a ToSceneTorchDataset (or of each source of a MixedDataset) once, without
    augmentation or crops; any other dataset is iterated once as it is.
    """
    sets = [s.dataset for s in train_set.sources] if isinstance(train_set, MixedDataset) else [train_set]
    segments = []
    for ds in sets:
        if isinstance(ds, ToSceneTorchDataset):
            grid = GridSample(voxel_size, return_inverse=False, random_point=False)
            for f in ds.files:
                data = load_sample(f)
                if "segment_raw" in data:
                    seg = ds.label_map.encode(data["segment_raw"])
                    segments.append(grid({"coord": data["coord"], "segment": seg}, None)["segment"])
        else:
            segments.extend(np.asarray(ds[i]["segment"]) for i in range(len(ds)))
    return label_counts(segments, num_classes)


def build_datasets(cfg: DataConfig, seed: int) -> tuple[Dataset, Dataset | None, int, tuple[str, ...]]:
    """(train set, val set or None, number of classes, class names) from the data config."""
    if not cfg.train:
        raise ConfigError("config: data.train names no source (a dataset root, split list or scene folder)")
    from training.models_zoo import label_map_spec  # a shipped config's relative remap path, from any folder

    transform = _train_transform(cfg)
    maps = [label_map_spec(m) for m in cfg.train_label_maps or (cfg.label_map,) * len(cfg.train)]
    sets = [ToSceneTorchDataset(source_files(s, cfg.variant, cfg.train_split), label_map=m, transform=transform,
                                seed=seed, loop=cfg.loop) for s, m in zip(cfg.train, maps, strict=True)]
    sizes = {ds.label_map.num_classes for ds in sets}
    if len(sizes) != 1:
        raise ConfigError(f"config: data.train_label_maps give different class counts {sorted(sizes)}; "
                          f"every source must map to the same classes")
    if len(sets) == 1:
        train_set: Dataset = sets[0]
    else:
        ratios = cfg.train_ratios or (1.0,) * len(sets)
        length = cfg.epoch_length or sum(len(ds) for ds in sets)
        train_set = MixedDataset([MixSource(ds, r, name=s) for ds, r, s in zip(sets, ratios, cfg.train, strict=True)],
                                 length=length, seed=seed)
    lm = sets[0].label_map
    val_set = None
    if cfg.val:
        files = [f for s in cfg.val for f in source_files(s, cfg.variant, cfg.val_split)]
        if cfg.val_max_scenes:
            files = files[: cfg.val_max_scenes]
        val_set = ToSceneTorchDataset(files, label_map=get_label_map(label_map_spec(cfg.label_map)), transform=eval_transforms(cfg.voxel_size),
                                      seed=seed)
        if val_set.label_map.num_classes != lm.num_classes:
            raise ConfigError(f"config: data.label_map has {val_set.label_map.num_classes} classes but the train "
                              f"label maps have {lm.num_classes}")
    return train_set, val_set, lm.num_classes, tuple(lm.class_names)


def to_device(batch: dict, device: torch.device, dtype: torch.dtype = torch.float32) -> dict:
    """Tensors of `batch` on `device`; floating ones (coord, color, normal) in `dtype`."""
    nb = device.type == "cuda"
    return {k: (v.to(device, dtype=dtype if v.is_floating_point() else None, non_blocking=nb)
                if isinstance(v, torch.Tensor) else v) for k, v in batch.items()}


def _require_labels(batch: dict) -> None:
    for key in ("segment", "instance"):
        if key not in batch:
            names = batch.get("name", [])
            raise FormatError(f"training needs labelled scenes, but {', '.join(map(str, names))} has no {key!r}")


# ----------------------------------------------------------------------------------------------- loop


@dataclass
class TrainResult:
    """What a call of `train` did (this process's view; equal on every rank)."""

    out_dir: Path
    epochs: list[int] = field(default_factory=list)
    step_losses: list[float] = field(default_factory=list)
    metrics: list[dict[str, float]] = field(default_factory=list)
    best_miou: float = float("nan")
    miou_name: str = "val_mIoU"  # the column best_miou is the best of, e.g. val_mIoU52 (metrics_log)
    world_size: int = 1
    num_classes: int = 0
    final_state: dict[str, torch.Tensor] = field(default_factory=dict)


def resolve_device(spec: str, info_local_rank: int = 0) -> torch.device:
    return _resolve_device(spec, "train.device", info_local_rank)


@torch.no_grad()
def evaluate(model: torch.nn.Module, dataset: Dataset, num_classes: int, device: torch.device,
             info: DistInfo, amp: Callable[[], object] = nullcontext,
             dtype: torch.dtype = torch.float32) -> tuple[float, float]:
    """(mIoU, accuracy) over `dataset`, at full resolution when samples carry `inverse`.

    Scenes are split over processes (i = rank, rank + W, ...) and the confusion matrices summed.
    """
    cm = evaluate_confusion(model, dataset, num_classes, device, info, amp, dtype)
    return cm.miou(), cm.accuracy()


@torch.no_grad()
def evaluate_confusion(model: torch.nn.Module, dataset: Dataset, num_classes: int, device: torch.device,
                       info: DistInfo, amp: Callable[[], object] = nullcontext,
                       dtype: torch.dtype = torch.float32) -> ConfusionMatrix:
    """The summed (all processes) confusion matrix of `model` over `dataset` (see `evaluate`)."""
    model.eval()
    cm = ConfusionMatrix(num_classes)
    for i in range(info.rank, len(dataset), info.world_size):
        batch = to_device(collate_points([dataset[i]]), device, dtype)
        with amp():
            out = model(batch)
        pred = out["seg_logits"].argmax(dim=1)
        if "inverse" in batch and "origin_segment" in batch:
            cm.update(pred[batch["inverse"]], batch["origin_segment"])
        elif "segment" in batch:
            cm.update(pred, batch["segment"])
    matrix = cm.matrix.to(device)
    all_reduce_sum(matrix)
    cm.matrix = matrix.cpu()
    model.train()
    return cm


def _log(info: DistInfo, text: str) -> None:
    if info.is_main:
        print(text, file=sys.stderr, flush=True)


def _make_optimizer(model: torch.nn.Module, cfg: TrainConfig) -> tuple[torch.optim.Optimizer, object]:
    o = cfg.optim
    if o.name == "adamw":  # momentum / nesterov do not apply; betas are torch's defaults (0.9, 0.999)
        opt: torch.optim.Optimizer = torch.optim.AdamW(model.parameters(), lr=o.lr, weight_decay=o.weight_decay)
    else:
        opt = torch.optim.SGD(model.parameters(), lr=o.lr, momentum=o.momentum, weight_decay=o.weight_decay,
                              nesterov=o.nesterov and o.momentum > 0)
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, milestones=o.milestone_epochs(cfg.train.epochs), gamma=o.gamma)
    return opt, sched


def mix_report(train_set, drawn: torch.Tensor) -> str:
    """'name items share (target T); ...' of the items each source of a MixedDataset gave this epoch."""
    total = float(drawn.sum()) or 1.0
    ratios = np.asarray([src.ratio for src in train_set.sources], np.float64)
    target = ratios / ratios.sum()
    return "; ".join(f"{Path(src.name).name or k} {int(n)} {n / total:.3f} (target {t:.3f})"
                     for k, (src, n, t) in enumerate(zip(train_set.sources, drawn.tolist(), target, strict=True)))


def init_weights(spec: str, cfg: TrainConfig) -> tuple[Path, dict[str, torch.Tensor]]:
    """(path, model state dict) of checkpoint `spec` (a path or a shipped model's name) to start `cfg` from.

    ConfigError naming the file when its model settings (the class count included) differ from `cfg`'s.
    """
    from training.models_zoo import resolve_model

    path = resolve_model(spec)
    source = load_checkpoint(path, map_location="cpu")
    detail = model_differences(source, cfg)
    if detail:
        raise ConfigError(f"train.init_from: {path} was trained with other model settings ({detail}); "
                          f"fine-tuning needs the same model and label count")
    return path, source["model"]


def model_differences(state: dict, cfg: TrainConfig) -> str:
    """'key: saved there, cfg here; ...' for each model setting a checkpoint `state` and `cfg` differ in ('' if none)."""
    theirs, ours = state["config"]["model"], config_to_dict(cfg.model)
    return "; ".join(f"{k}: {theirs.get(k)!r} there, {ours.get(k)!r} here"
                     for k in sorted(set(theirs) | set(ours)) if theirs.get(k) != ours.get(k))


def train(cfg: TrainConfig, out_dir: str | os.PathLike[str] | None = None, resume: bool = False, *,
          train_dataset: Dataset | None = None, val_dataset: Dataset | None = None,
          num_classes: int | None = None, progress: str = "auto", quiet: bool = False,
          progress_every_s: float | None = None, clock: Callable[[], float] = time.monotonic) -> TrainResult:
    """Train `cfg` into `out_dir` (default `train.out_dir`); `resume` continues from checkpoints/last.pt.

    `train_dataset` / `val_dataset` (with `num_classes`) replace the datasets named by `cfg.data`
    (dict samples as loaders.torch produces them). `progress` is a `toolkit.progress` mode, `quiet`
    silences the summary lines too, `progress_every_s` spaces the plain progress lines and `clock`
    times them (see the module docstring).
    """
    rc = cfg.train
    if rc.threads:
        torch.set_num_threads(rc.threads)
    _, _, local_rank = env_world()
    device = resolve_device(rc.device, local_rank)
    info = init_distributed(device)
    out = Path(out_dir if out_dir is not None else rc.out_dir)
    ckpt_dir = out / "checkpoints"

    if train_dataset is None:
        train_set, val_set, n_classes, class_names = build_datasets(cfg.data, rc.seed)
    else:
        if num_classes is None:
            raise ConfigError("train: num_classes is needed with an explicit train_dataset")
        train_set, val_set, n_classes, class_names = train_dataset, val_dataset, num_classes, ()
    cfg = with_num_classes(cfg, n_classes)

    state = None
    if resume:
        last = ckpt_dir / "last.pt"
        if not last.is_file():
            raise ConfigError(f"train: --resume but {last} does not exist")
        state = load_checkpoint(last, map_location="cpu")
        detail = model_differences(state, cfg)
        if detail:
            raise ConfigError(f"train: the model settings differ from those of {last} ({detail}); resume needs the same model")
    elif (ckpt_dir / "last.pt").is_file():
        raise OutputError(f"train: {out} already holds a run (checkpoints/last.pt); pass --resume or another --out")
    init = init_weights(rc.init_from, cfg) if state is None and rc.init_from else None  # refused before any output
    if info.is_main:
        ensure_writable_dir(out)
        write_text_atomic(out / "config.yaml", yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    barrier()

    torch.manual_seed(derive_seed(rc.seed, "init"))
    dtype = torch.float64 if rc.precision == "float64" else torch.float32
    model = build_model(cfg.model).to(device=device, dtype=dtype)
    optimizer, scheduler = _make_optimizer(model, cfg)
    use_amp = rc.amp and device.type == "cuda" and dtype == torch.float32
    amp_dtype = torch.float16 if rc.amp_dtype == "float16" else torch.bfloat16
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp and amp_dtype == torch.float16)

    def amp_ctx():
        return torch.autocast(device_type="cuda", dtype=amp_dtype) if use_amp else nullcontext()

    class_weight = None
    if cfg.loss.class_weighting != "none":
        counts = train_label_counts(train_set, n_classes, cfg.data.voxel_size)
        class_weight = torch.tensor(class_weights(counts, cfg.loss.class_weighting, cfg.loss.class_weight_power),
                                    dtype=dtype, device=device)
        if info.is_main:
            names = class_names or tuple(str(i) for i in range(n_classes))
            write_text_atomic(out / "class_weights.yaml", yaml.safe_dump(
                {"mode": cfg.loss.class_weighting, "power": cfg.loss.class_weight_power,
                 "classes": {str(n): {"points": int(c), "weight": round(float(w), 5)}
                             for n, c, w in zip(names, counts, class_weight.tolist(), strict=True)}},
                sort_keys=False))

    start_epoch, step, best = 1, 0, float("nan")
    if init is not None:
        model.load_state_dict(init[1])
        if not quiet:
            _log(info, f"train: starting from the weights of {init[0]}")
    if state is not None:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        load_scheduler_state(scheduler, state["scheduler"])
        # milestones follow the current config (a resumed run may have more epochs than the first part)
        scheduler.milestones = Counter(cfg.optim.milestone_epochs(rc.epochs))
        if state.get("scaler"):
            scaler.load_state_dict(state["scaler"])
        set_rng_state(state["rng"])
        start_epoch, step = int(state["epoch"]) + 1, int(state["step"])
        best = float(state.get("best_miou", float("nan")))
        if not quiet:
            _log(info, f"train: resuming {out} after epoch {state['epoch']} (step {step})")

    ddp_model: torch.nn.Module = model
    if info.enabled:
        ddp_model = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None, broadcast_buffers=False)
    schedule = GlobalBatchSchedule(len(train_set), rc.batch_size, info, rc.seed, max_steps=rc.max_steps_per_epoch)
    logger = MetricsLogger(out, n_classes, enabled=info.is_main,
                           resume_epoch=start_epoch - 1 if state is not None else None, quiet=quiet)
    names = val_metric_names(n_classes)
    result = TrainResult(out_dir=out, world_size=info.world_size, num_classes=n_classes, best_miou=best,
                         miou_name=names["miou"])
    val_epochs = {e for e in range(start_epoch, rc.epochs + 1)
                  if val_set is not None and rc.val_every and (e % rc.val_every == 0 or e == rc.epochs)}
    run = RunProgress(progress, start_epoch, rc.epochs, len(schedule), val_epochs, enabled=info.is_main,
                      quiet=quiet, every_s=progress_every_s, clock=clock)
    step_lines = rc.log_every and not quiet and run.mode != "off" and resolve_mode(run.mode) == "lines"
    model.train()
    try:
        for epoch in range(start_epoch, rc.epochs + 1):
            t0 = time.perf_counter()
            if hasattr(train_set, "set_epoch"):
                train_set.set_epoch(epoch)
            schedule.set_epoch(epoch)
            lr = optimizer.param_groups[0]["lr"]
            loader = DataLoader(train_set, batch_sampler=list(schedule), collate_fn=collate_points,
                                num_workers=cfg.data.num_workers, pin_memory=device.type == "cuda")
            parts_log: list[torch.Tensor] = []
            n_sources = len(getattr(train_set, "sources", ())) or 1
            seen = torch.zeros(n_sources, dtype=torch.float64)  # items per source this epoch (this process)
            run.start_epoch(epoch)
            for i, batch in enumerate(loader):
                _require_labels(batch)
                if "source" in batch:
                    seen += torch.bincount(batch["source"].cpu(), minlength=n_sources).double()
                batch = to_device(batch, device, dtype)
                with amp_ctx():
                    out_dict = ddp_model(batch)
                sums = loss_sums(out_dict, batch, cfg.loss, class_weight)
                counts = all_reduce_sum(sums.counts().detach().clone())
                parts = combine(sums, cfg.loss, counts, scale=float(info.world_size))
                optimizer.zero_grad(set_to_none=True)
                scaler.scale(parts.total).backward()
                if cfg.optim.grad_clip > 0:
                    scaler.unscale_(optimizer)
                    torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.optim.grad_clip)
                scaler.step(optimizer)
                scaler.update()
                step += 1
                # the loss of the global batch, the same on every process
                logged = all_reduce_sum(torch.stack([sums.seg.detach(), sums.offset.detach(),
                                                     sums.direction.detach()]).double())
                g = combine(dataclasses.replace(sums, seg=logged[0], offset=logged[1], direction=logged[2]),
                            cfg.loss, counts.double())
                vals = torch.stack([g.total, g.seg, g.offset, g.direction]).cpu()
                if not bool(torch.isfinite(vals).all()) and not scaler.is_enabled():  # fp16: the scaler skips it
                    raise FloatingPointError(f"train: loss is not finite at epoch {epoch} step {step} ({vals.tolist()})")
                parts_log.append(vals)
                result.step_losses.append(float(vals[0]))
                run.step(float(vals[0]))
                if step_lines and (i + 1) % rc.log_every == 0:
                    _log(info, f"epoch {epoch} step {i + 1}/{len(schedule)} loss {float(vals[0]):.4f} lr {lr:.4g}")
            run.end_epoch()
            scheduler.step()
            train_s = time.perf_counter() - t0
            stacked = torch.stack(parts_log) if parts_log else torch.full((1, 4), float("nan"))
            means = stacked.double().mean(dim=0).tolist()
            miou = acc = macc = val_s = float("nan")
            if val_set is not None and rc.val_every and (epoch % rc.val_every == 0 or epoch == rc.epochs):
                tv = time.perf_counter()
                cm = evaluate_confusion(model, val_set, n_classes, device, info, amp_ctx, dtype)
                miou, acc, macc = cm.miou(), cm.accuracy(), cm.mean_accuracy()
                val_s = time.perf_counter() - tv
                run.validated(val_s)
            row = {"epoch": epoch, "step": step, "lr": lr, "seconds": train_s, "train_loss": means[0],
                   "train_seg": means[1], "train_offset": means[2], "train_direction": means[3],
                   names["miou"]: miou, names["acc"]: acc, "val_seconds": val_s, names["macc"]: macc}
            if n_sources > 1:  # the mix each epoch really drew, next to its target
                drawn = all_reduce_sum(seen.to(device)).cpu()
                row["source_shares"] = mix_report(train_set, drawn)
                run.say(f"epoch {epoch} mix: {row['source_shares']}")
            logger.log_epoch(row)
            result.metrics.append(row)
            result.epochs.append(epoch)
            improved = not math.isnan(miou) and (math.isnan(best) or miou > best)
            if improved:
                best = miou
            result.best_miou = best
            if info.is_main:
                ckpt = {"model": unwrap(model).state_dict(), "optimizer": optimizer.state_dict(),
                        "scheduler": scheduler_state(scheduler), "scaler": scaler.state_dict() if scaler.is_enabled() else {},
                        "epoch": epoch, "step": step, "rng": rng_state(), "config": config_to_dict(cfg),
                        "class_names": list(class_names), "label_map": cfg.data.label_map,
                        "best_miou": best, "world_size": info.world_size}
                save_checkpoint(ckpt_dir / "last.pt", ckpt)
                if improved:
                    save_checkpoint(ckpt_dir / "best.pt", ckpt)
                if rc.save_every and epoch % rc.save_every == 0:
                    save_checkpoint(ckpt_dir / f"epoch_{epoch:04d}.pt", ckpt)
            val_text = "" if math.isnan(miou) else (
                f" {names['miou'][4:]} {miou:.4f} {names['macc'][4:]} {macc:.4f} {names['acc'][4:]} {acc:.4f}")
            run.say(f"epoch {epoch}/{rc.epochs} loss {means[0]:.4f} (seg {means[1]:.4f} offset {means[2]:.4f} "
                    f"dir {means[3]:.4f}){' val' + val_text if val_text else ''} lr {lr:.4g} {train_s:.1f}s, "
                    f"{run.eta_text()}")
            barrier()
    finally:
        run.end_epoch()
        logger.close()
    result.final_state = {k: v.detach().cpu().clone() for k, v in unwrap(model).state_dict().items()}
    return result
