"""Resuming a run written before a setting existed: a missing key at its default is no difference."""

from __future__ import annotations

import json

import pytest

from scene_gen.dataset.config import GenerateConfig, resolve_generate_config
from scene_gen.dataset.runner import generate_dataset
from scene_gen.dataset.settings_diff import settings_diff
from toolkit.config import config_to_dict
from toolkit.errors import OutputError

SMALL = ("sensor.width=160", "sensor.height=120", "sensor.num_views=3", "physics.collision=convex",
         "scene.num_objects=[1, 2]")


def test_a_missing_key_at_its_default_is_not_a_difference():
    defaults = {"config": config_to_dict(GenerateConfig())}
    new = {"seed": 1, "config": config_to_dict(GenerateConfig())}
    old = json.loads(json.dumps(new))
    del old["config"]["grasps"]  # a run.json from before the grasps section
    assert settings_diff(old, new, defaults=defaults) == []
    assert settings_diff(old, new) != []  # without defaults every new key differs
    changed = json.loads(json.dumps(new))
    changed["config"]["grasps"]["enabled"] = True
    diff = settings_diff(old, changed, defaults=defaults)
    assert [k for k, _, _ in diff] == ["config.grasps.enabled"]


def test_an_older_run_resumes_and_a_changed_setting_is_still_refused(tmp_path):
    cfg = resolve_generate_config("vanilla", None, SMALL)
    first = generate_dataset(tmp_path, 1, seed=4, cfg=cfg, progress=False)
    run = tmp_path / "run.json"
    record = json.loads(run.read_text())
    del record["config"]["grasps"], record["config"]["output"]["views"]  # as an older toolkit wrote it
    run.write_text(json.dumps(record))
    again = generate_dataset(tmp_path, 1, seed=4, cfg=cfg, progress=False)
    assert first.written == 1 and again.skipped_existing == 1 and again.written == 0
    record = json.loads(run.read_text())
    del record["config"]["grasps"]
    run.write_text(json.dumps(record))
    with pytest.raises(OutputError, match=r"config\.grasps\.enabled: \(absent\) -> True"):
        generate_dataset(tmp_path, 1, seed=4, cfg=resolve_generate_config("vanilla", None, SMALL + ("grasps.enabled=true",)),
                         progress=False)
