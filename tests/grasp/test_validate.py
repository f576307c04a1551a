"""Many trials: identical results for any worker count and a seed; summaries; JSON and CSV files."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from grasp_testdata import box_mesh, cylinder_mesh, franka_like, rigid, top_down

from scene_gen.grasping.trial import REASONS, SUCCESS, TrialSettings
from scene_gen.grasping.validate import (
    GraspTask,
    ValidationJob,
    results_csv,
    results_record,
    summarize,
    validate,
    validate_many,
    write_results_csv,
    write_results_json,
)
from scene_gen.grasping.world import GraspWorld
from toolkit.errors import ContractError


def _same(a, b) -> bool:
    """Results equal field by field (NaN == NaN: `as_dict` writes None for it)."""
    return [r.as_dict() for r in a] == [r.as_dict() for r in b]


def _job(seed=0, noise=0.0):
    model, geo = franka_like()
    world = GraspWorld((rigid(box_mesh(), "box", label="box"), rigid(cylinder_mesh(), "can", at=(0.2, 0, 0), label="can")),
                       ground_height=0.0, name="two")
    poses = [top_down(z=0.08), top_down(x=0.2, z=0.1), top_down(x=0.1, z=0.08), top_down(z=-0.01),
             top_down(z=0.08, closing=(0, 1, 0)), top_down(x=0.2, z=0.1, closing=(1, 1, 0))]
    targets = [0, 1, 0, 0, 0, 1]
    tasks = tuple(GraspTask(index=i, pose=p, target=t, info={"class": world.objects[t].label, "k": i})
                  for i, (p, t) in enumerate(zip(poses, targets, strict=True)))
    settings = TrialSettings(position_noise=noise, rotation_noise=noise * 5)
    return ValidationJob(world=world, gripper=model, tasks=tasks, settings=settings, seed=seed, geometry=geo)


def test_results_are_identical_for_one_and_two_workers(tmp_path):
    job = _job(seed=3, noise=0.004)
    one = validate(job, workers=1)
    two = validate(job, workers=2)  # two spawned processes, three trials each
    assert _same(one.results, two.results)
    write_results_json(tmp_path / "a.json", [one], {"seed": 3})
    write_results_json(tmp_path / "b.json", [two], {"seed": 3})
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    write_results_csv(tmp_path / "a.csv", [one])
    write_results_csv(tmp_path / "b.csv", [two])
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_a_seed_fixes_the_pose_noise():
    a = validate(_job(seed=1, noise=0.004)).results
    b = validate(_job(seed=1, noise=0.004)).results
    c = validate(_job(seed=2, noise=0.004)).results
    assert _same(a, b)
    assert not _same(a, c)  # other noise, other contacts
    clean = validate(_job(seed=1, noise=0.0)).results
    assert _same(clean, validate(_job(seed=99, noise=0.0)).results)  # without noise the seed does not matter


def test_expected_outcomes_and_summary_counts():
    rep = validate(_job())
    reasons = [r.reason for r in rep.results]
    assert reasons[0] == SUCCESS and reasons[1] == SUCCESS and reasons[4] == SUCCESS
    assert reasons[2] == "missed" and reasons[3] == "initial_collision"
    s = rep.summary
    assert s.total == 6 and sum(s.reasons.values()) == 6
    assert s.reasons[SUCCESS] == reasons.count(SUCCESS) and s.success_rate == pytest.approx(reasons.count(SUCCESS) / 6)
    assert set(s.groups) == {"box", "can"} and s.groups["can"]["total"] == 2
    assert "all" in s.table() and all(r in s.table() for r in REASONS)


def test_json_and_csv_hold_one_row_per_trial(tmp_path):
    rep = validate(_job())
    rec = write_results_json(tmp_path / "r.json", [rep], {"note": "x"})
    back = json.loads((tmp_path / "r.json").read_text())
    assert back == rec and back["format"] == "tabletop.grasp_results" and len(back["trials"]) == 6
    assert [t["reason"] for t in back["trials"]] == [r.reason for r in rep.results]
    assert back["trials"][0]["k"] == 0 and back["trials"][0]["scene"] == "two"
    rows = list(csv.DictReader(io.StringIO(results_csv([rep]))))
    assert len(rows) == 6 and rows[3]["reason"] == "initial_collision" and rows[3]["lift"] == ""
    assert list(rows[0])[:6] == ["scene", "index", "success", "reason", "target", "held"]
    assert [r["success"] for r in rows] == [("true" if r.success else "false") for r in rep.results]
    assert results_record([rep])["summary"]["reasons"][SUCCESS] == sum(r.success for r in rep.results)


def test_several_jobs_at_once_keep_their_order():
    jobs = [_job(seed=s) for s in (0, 1, 2)]
    many = validate_many(jobs, workers=1)
    assert all(_same(r.results, validate(j).results) for r, j in zip(many, jobs, strict=True))


def test_bad_jobs_are_refused():
    job = _job()
    with pytest.raises(ContractError, match="targets object"):
        ValidationJob(job.world, job.gripper, (GraspTask(0, np.eye(4), target=5),))
    with pytest.raises(ContractError, match="unique"):
        ValidationJob(job.world, job.gripper, (GraspTask(0, np.eye(4)), GraspTask(0, np.eye(4))))
    with pytest.raises(ContractError):
        GraspTask(0, np.zeros((4, 4)))
    with pytest.raises(ContractError):
        validate_many([job], workers=0)
    with pytest.raises(ContractError):
        summarize(validate(job).results, ["a"])
