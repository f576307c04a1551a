"""`loaders.torch.grasps`: scenes with their grasp labels as torch samples, and the batch collate, on a
generated 2-scene dataset (`generate grasps.enabled=true`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from loaders.torch.grasps import GraspSceneDataset, collate_grasps, grasp_scenes, read_grasp_arrays

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

RUN = ("sensor.width=424", "sensor.height=240", "sensor.num_views=6", "physics.collision=convex",
       "scene.classes=[can,bottle,charger,phone,remote_control,eraser]", "scene.num_objects=[3,4]",
       "grasps.enabled=true", "grasps.per_scene=30")


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    from scene_gen.dataset.config import resolve_generate_config
    from scene_gen.dataset.runner import generate_dataset

    out = tmp_path_factory.mktemp("torch_grasps")
    generate_dataset(out, 2, seed=5, cfg=resolve_generate_config("vanilla", None, RUN), progress=False)
    return out


def test_samples_hold_the_cloud_labels_and_the_scene_grasps(root):
    from loaders.label_maps import get_label_map
    from loaders.toscene import read_scene

    ds = GraspSceneDataset(root)
    assert len(ds) == 2
    lm = get_label_map("toscene52")
    for k, (cloud, npz) in enumerate(grasp_scenes(root)):
        s = ds[k]
        raw = read_scene(cloud, bbox_check="off")
        g = read_grasp_arrays(npz)
        n, m = len(raw.xyz), len(g["pose"])
        assert s["coord"].shape == (n, 3) and s["coord"].dtype == torch.float32
        assert torch.equal(s["coord"], torch.from_numpy(raw.xyz.astype(np.float32)))
        assert torch.equal(s["segment"], torch.from_numpy(lm.encode(raw.semantic.astype(np.int64))))
        assert torch.equal(s["instance"], torch.from_numpy(raw.instance.astype(np.int64)))
        assert s["grasp_pose"].shape == (m, 4, 4) and m >= 30
        assert torch.equal(s["grasp_label"], torch.from_numpy(g["success"].astype(np.float32)))
        assert torch.equal(s["grasp_instance"], torch.from_numpy(g["instance"].astype(np.int64)))
        assert len(s["contact_offset"]) == m + 1 and int(s["contact_offset"][-1]) == len(s["contact_index"])
        assert int(s["contact_index"].max()) < n
        assert set(s["grasp_instance"].tolist()) <= set(s["instance"].tolist()) | set(g["instance"].tolist())


def test_collate_keeps_every_grasp_with_its_own_points(root):
    ds = GraspSceneDataset(root)
    samples = [ds[0], ds[1]]
    b = collate_grasps(samples)
    counts = [len(s["coord"]) for s in samples]
    grasps = [len(s["grasp_pose"]) for s in samples]
    assert b["offset"].tolist() == np.cumsum(counts).tolist()
    assert b["grasp_offset"].tolist() == np.cumsum(grasps).tolist()
    assert b["grasp_batch"].tolist() == [0] * grasps[0] + [1] * grasps[1]
    assert len(b["contact_offset"]) == sum(grasps) + 1 and int(b["contact_offset"][-1]) == len(b["contact_index"])
    # round trip: grasp j of the batch -> its sample's grasp, and its contact points are the same coordinates
    j = 0
    for bi, s in enumerate(samples):
        for k in range(len(s["grasp_pose"])):
            assert torch.equal(b["grasp_pose"][j], s["grasp_pose"][k])
            own = s["contact_index"][s["contact_offset"][k]:s["contact_offset"][k + 1]]
            got = b["contact_index"][b["contact_offset"][j]:b["contact_offset"][j + 1]]
            assert torch.equal(b["coord"][got], s["coord"][own]) and torch.equal(b["instance"][got], s["instance"][own])
            assert int(b["grasp_batch"][j]) == bi
            j += 1
    loader = torch.utils.data.DataLoader(ds, batch_size=2, collate_fn=collate_grasps)
    (batch,) = list(loader)
    assert torch.equal(batch["contact_index"], b["contact_index"]) and batch["name"] == b["name"]


def test_missing_labels_and_bad_files_are_named(root, tmp_path):
    from toolkit.errors import FormatError
    from toolkit.io import write_npz_atomic

    with pytest.raises(FormatError, match="no scenes with grasp labels in split val"):
        GraspSceneDataset(root, split="val")
    cloud, npz = grasp_scenes(root)[0]
    g = read_grasp_arrays(npz)
    g["contact_indices"] = g["contact_indices"] + 10**9
    write_npz_atomic(tmp_path / "g.npz", g)
    with pytest.raises(FormatError, match=r"g\.npz: field 'contact_indices' must index"):
        read_grasp_arrays(tmp_path / "g.npz", points=1000)
