import numpy as np
import pytest
import torch
from loaders_testdata import build_dataset, scene_arrays
from torch.utils.data import DataLoader

from loaders.convert import convert_dataset
from loaders.torch import (
    ChromaticAugment,
    Crop,
    GridSample,
    MixedDataset,
    MixSource,
    RandomFlip,
    RandomJitter,
    RandomRotateZ,
    RandomScale,
    ToSceneTorchDataset,
    collate_points,
    eval_transforms,
    grid_sample_indices,
    train_transforms,
)
from toolkit.io import write_npz_atomic
from toolkit.seeding import make_rng


def _voxels(coord, v):
    c = coord.astype(np.float64)
    return np.floor((c - c.min(axis=0)) / v).astype(np.int64)


def test_grid_inverse_reconstructs_full_resolution_exactly():
    rng = np.random.default_rng(5)
    coord = rng.uniform(0, 0.3, size=(200_000, 3)).astype(np.float32)
    coord[:1000] = coord[0]  # a heavily shared voxel
    kept, inverse, grid = grid_sample_indices(coord, 0.004, make_rng(1, "grid"))
    vox = _voxels(coord, 0.004)
    # kept points are one per occupied voxel
    assert len(np.unique(vox[kept], axis=0)) == len(kept) == len(np.unique(vox, axis=0))
    assert np.array_equal(grid, vox[kept])
    # every original point maps to the kept point of its own voxel
    assert inverse.shape == (len(coord),) and inverse.min() == 0 and inverse.max() == len(kept) - 1
    assert np.array_equal(vox[kept[inverse]], vox)
    # a per-voxel prediction expands to every point exactly
    pred_kept = rng.integers(0, 52, len(kept))
    full = pred_kept[inverse]
    by_voxel = {tuple(v): p for v, p in zip(vox[kept][:5000], pred_kept[:5000], strict=True)}
    sample = rng.choice(len(coord), 5000, replace=False)
    for i in sample:
        if tuple(vox[i]) in by_voxel:
            assert full[i] == by_voxel[tuple(vox[i])]
    # random point per voxel, reproducible for a seed
    kept2, _, _ = grid_sample_indices(coord, 0.004, make_rng(2, "grid"))
    assert not np.array_equal(kept, kept2)
    assert np.array_equal(kept, grid_sample_indices(coord, 0.004, make_rng(1, "grid"))[0])


def test_grid_inverse_through_dataset_and_collate(tmp_path):
    paths = [write_npz_atomic(tmp_path / f"id{i}.npz", scene_arrays(n=4000, k=3, seed=i)) for i in range(3)]
    ds = ToSceneTorchDataset(paths, transform=eval_transforms(0.01))
    batch = collate_points([ds[0], ds[1], ds[2]])
    assert batch["offset"].tolist() == np.cumsum([len(ds[i]["coord"]) for i in range(3)]).tolist()
    assert batch["inverse_offset"].tolist() == [4000, 8000, 12000]
    # predicting the kept points' labels and expanding gives every original label within a voxel
    full = batch["segment"][batch["inverse"]]
    vox_ok = full == batch["origin_segment"]
    assert vox_ok.float().mean() > 0.95  # labels differ only where a voxel straddles two objects
    coords_full = torch.cat([torch.from_numpy(np.load(p)["xyz"]) for p in paths])
    assert torch.all((batch["coord"][batch["inverse"]] - coords_full).abs() <= 0.01 + 1e-6)


def test_transforms_are_seeded_vectorised_and_correct():
    a = scene_arrays(n=200_000, k=5)
    data = {"coord": a["xyz"], "color": a["color"].astype(np.float32), "segment": a["semantic_label"].astype(np.int64),
            "instance": a["instance_label"].astype(np.int64), "normal": np.tile([0, 0, 1], (200_000, 1)).astype(np.float32)}
    t = train_transforms()
    out1 = t(data, make_rng(0, "s"))
    out2 = t(data, make_rng(0, "s"))
    out3 = t(data, make_rng(1, "s"))
    assert len(out1["coord"]) <= 60_000
    for k in ("coord", "color", "segment", "instance", "grid_coord"):
        assert np.array_equal(out1[k], out2[k])
        assert len(out1[k]) == len(out1["coord"])
    assert not np.array_equal(out1["coord"], out3["coord"])
    assert "inverse" not in out1
    # rotation about z keeps z and pairwise distances
    r = RandomRotateZ()(data, make_rng(3))
    assert np.allclose(r["coord"][:, 2], data["coord"][:, 2], atol=1e-5)
    d0 = np.linalg.norm(data["coord"][1:100] - data["coord"][0], axis=1)
    d1 = np.linalg.norm(r["coord"][1:100] - r["coord"][0], axis=1)
    assert np.allclose(d0, d1, atol=1e-5) and np.allclose(r["normal"], data["normal"], atol=1e-6)
    s = RandomScale()(data, make_rng(4))
    ratio = s["coord"][:50] / data["coord"][:50]
    assert 0.9 <= ratio.min() and ratio.max() <= 1.1 and np.allclose(ratio, ratio.flat[0], rtol=1e-5)
    f = RandomFlip(p=1.0)(data, make_rng(5))
    c = data["coord"].mean(axis=0)
    assert np.allclose(f["coord"][:, :2], 2 * c[:2] - data["coord"][:, :2], atol=1e-5)
    j = RandomJitter(0.01, 0.02)(data, make_rng(6))
    assert 0 < np.abs(j["coord"] - data["coord"]).max() <= 0.02 + 1e-6
    col = ChromaticAugment(p_contrast=1, p_translate=1, p_jitter=1)(data, make_rng(7))["color"]
    assert col.min() >= 0 and col.max() <= 255 and not np.array_equal(col, data["color"])
    cr = Crop(1000)(data, make_rng(8))
    assert len(cr["coord"]) == 1000 and len(np.unique(cr["coord"], axis=0)) == 1000
    gs = GridSample(0.004)(data, make_rng(9))
    assert gs["inverse"].shape == (200_000,) and np.array_equal(gs["origin_segment"], data["segment"])
    assert data["coord"] is a["xyz"]  # inputs are untouched


def test_dataset_over_split_lists_and_pointcept_mmap(tmp_path):
    made = build_dataset(tmp_path / "src", per_split=2, n=1000)
    ds = ToSceneTorchDataset.from_layout(tmp_path / "src", "vanilla", "train", label_map="toscene52")
    s = ds[0]
    assert s["coord"].dtype == torch.float32 and s["color"].max() <= 1.0 and s["segment"].dtype == torch.int64
    assert set(s["segment"].unique().tolist()) <= set(range(52)) | {-1} and (s["segment"] >= 0).any()
    assert s["name"] == "id0"
    convert_dataset(tmp_path / "src", tmp_path / "pc", to="pointcept", progress=False)
    pc = ToSceneTorchDataset([tmp_path / "pc" / "TO-vanilla" / "train" / p.stem for p in made["train"]])
    for a, b in zip((ds[0], ds[1]), (pc[0], pc[1]), strict=True):
        for k in ("coord", "color", "segment", "instance"):
            assert torch.equal(a[k], b[k])
    test = ToSceneTorchDataset(made["test"])
    assert "segment" not in test[0]


def _mixed(tmp_path, seed=3):
    a = [write_npz_atomic(tmp_path / f"a{i}.npz", scene_arrays(n=300, k=2, seed=i)) for i in range(4)]
    b = [write_npz_atomic(tmp_path / f"b{i}.npz", scene_arrays(n=200, k=2, seed=10 + i)) for i in range(3)]
    remap = tmp_path / "remap.yaml"
    remap.write_text("default: 1\nmap: {table: 0, floor: ignore}\n")
    t = train_transforms(voxel_size=0.02, max_points=150)
    sources = [MixSource(ToSceneTorchDataset(a, transform=t, seed=seed), 0.7, name="a"),
               MixSource(ToSceneTorchDataset(b, transform=t, seed=seed), 0.2, label_map=remap, name="b"),
               MixSource(ToSceneTorchDataset(b, transform=t, seed=seed), 0.1, label_map="toscene72", name="c")]
    return sources


def test_mixed_ratios_within_two_percent_over_10000_draws(tmp_path):
    mixed = MixedDataset(_mixed(tmp_path), length=10_000, seed=3)
    share = np.bincount(mixed.source_of, minlength=3) / 10_000
    assert np.all(np.abs(share - [0.7, 0.2, 0.1]) < 0.02)
    for lo in range(0, 10_000, 2_000):  # no long runs of one source either
        window = np.bincount(mixed.source_of[lo:lo + 2_000], minlength=3) / 2_000
        assert np.all(np.abs(window - [0.7, 0.2, 0.1]) < 0.04)
    # within a source every file is used evenly
    counts = np.bincount(mixed.item_of[mixed.source_of == 0], minlength=4)
    assert counts.max() - counts.min() <= 1
    mixed.set_epoch(1)
    other = mixed.source_of.copy()
    mixed.set_epoch(0)
    assert not np.array_equal(other, mixed.source_of)


def test_mixed_is_reproducible_across_worker_counts_and_applies_per_source_maps(tmp_path):
    sources = _mixed(tmp_path)
    runs = []
    for workers in (0, 2):
        mixed = MixedDataset(sources, length=24, seed=3)
        loader = DataLoader(mixed, batch_size=4, num_workers=workers, collate_fn=collate_points)
        runs.append(list(loader))
    assert len(runs[0]) == len(runs[1]) == 6
    for x, y in zip(*runs, strict=True):
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], torch.Tensor):
                assert torch.equal(x[k], y[k]), k
            else:
                assert x[k] == y[k]
    batch = runs[0][0]
    assert batch["source"].tolist() == MixedDataset(sources, 24, seed=3).source_of[:4].tolist()
    seen = {0: set(), 1: set(), 2: set()}
    for b in runs[0]:
        bounds = [0, *b["offset"].tolist()]
        for i, s in enumerate(b["source"].tolist()):
            seen[s] |= set(b["segment"][bounds[i]:bounds[i + 1]].tolist())
    assert seen[1] <= {-1, 0, 1} and 0 in seen[1]  # the remap: table -> 0, objects -> 1
    assert seen[2] & {6} and seen[0] <= set(range(52)) | {-1}  # toscene72: table 7 -> index 6


def test_mixed_rejects_bad_ratios(tmp_path):
    with pytest.raises(ValueError, match="ratios"):
        MixedDataset([MixSource(_mixed(tmp_path)[0].dataset, -1.0)], 10)
