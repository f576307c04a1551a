"""Many grasp trials: jobs, worker processes, results, and their JSON / CSV files.

A `ValidationJob` is one world (a scene or a single mesh), one gripper, the trial settings and a list
of `GraspTask`s (a pose in the world frame, the target object or None to infer it, and free-form info
carried into the results). `validate` runs its trials in this process or spread over worker
processes; `validate_many` does the same for several jobs at once (scenes of a dataset).

Determinism: every trial starts from a full reset, and its pose noise (if any) is drawn from
`make_rng(seed, "trial", task.index)`, so the results are the same for any worker count and any order
of work. The JSON and CSV files hold no timings; `ValidationReport.seconds` does (not written).
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from scene_gen.grasping.frames import check_grasp_poses
from scene_gen.grasping.gripper import GripperGeometry, GripperModel, measure_gripper
from scene_gen.grasping.trial import REASONS, SUCCESS, TrialResult, TrialSettings, run_trial
from scene_gen.grasping.world import GraspWorld, build_sim
from toolkit.errors import ContractError
from toolkit.io import write_json_atomic, write_text_atomic
from toolkit.seeding import make_rng

RESULTS_FORMAT = "tabletop.grasp_results"
RESULTS_VERSION = 1


@dataclass(frozen=True, eq=False)
class GraspTask:
    """One grasp to try.

    Attributes:
        index: its index in the job (results are sorted by it; its noise stream is keyed by it).
        pose: (4, 4) T_world_from_grasp.
        target: index of the object to grasp in the world's objects, or None to infer it.
        info: JSON-able values copied into the result rows (instance id, class, source, score, ...).
    """

    index: int
    pose: np.ndarray
    target: int | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", check_grasp_poses(self.pose, f"grasp {self.index}")[0])


@dataclass(frozen=True, eq=False)
class ValidationJob:
    """One world, one gripper, the settings and the grasps to try in it."""

    world: GraspWorld
    gripper: GripperModel
    tasks: tuple[GraspTask, ...]
    settings: TrialSettings = TrialSettings()
    seed: int = 0
    geometry: GripperGeometry | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "tasks", tuple(self.tasks))
        idx = [t.index for t in self.tasks]
        if len(set(idx)) != len(idx):
            raise ContractError(f"ValidationJob({self.world.name!r}): task indices must be unique")
        n = len(self.world.objects)
        for t in self.tasks:
            if t.target is not None and not 0 <= t.target < n:
                raise ContractError(f"ValidationJob({self.world.name!r}): task {t.index} targets object {t.target}, "
                                    f"but the world has {n} objects")


@dataclass(frozen=True)
class Summary:
    """Counts of a set of trials: total, per reason, success rate, and the same per group (a class name)."""

    total: int
    reasons: dict
    success_rate: float
    groups: dict

    def as_dict(self) -> dict:
        rate = round(self.success_rate, 6) if math.isfinite(self.success_rate) else None  # None: no trials
        return {"total": self.total, "reasons": dict(self.reasons), "success_rate": rate,
                "groups": {k: dict(v) for k, v in self.groups.items()}}

    def table(self, group_title: str = "group") -> str:
        """A plain-text table: one row per group (and all), the success rate, then one column per reason."""
        cols = list(REASONS)
        head = f"{group_title:<16} {'n':>5} {'rate':>8}  " + " ".join(f"{c:>17}" for c in cols)
        lines = [head]
        rows = sorted(self.groups.items()) + [("all", {"total": self.total, "reasons": self.reasons})]
        for name, g in rows:
            n = g["total"]
            rate = g["reasons"].get(SUCCESS, 0) / n if n else float("nan")
            lines.append(f"{name:<16} {n:>5} {100 * rate:>7.1f}%  " + " ".join(f"{g['reasons'].get(c, 0):>17}" for c in cols))
        return "\n".join(lines)


def summarize(results: Sequence[TrialResult], groups: Sequence[str] | None = None) -> Summary:
    """Summary of `results`; `groups[i]` names the group of results[i] (e.g. its class) when given."""
    counts = Counter(r.reason for r in results)
    reasons = {k: counts.get(k, 0) for k in REASONS}
    total = len(results)
    by: dict[str, dict] = {}
    if groups is not None:
        if len(groups) != len(results):
            raise ContractError("summarize: one group name per result is needed")
        for r, g in zip(results, groups, strict=True):
            e = by.setdefault(str(g), {"total": 0, "reasons": dict.fromkeys(REASONS, 0)})
            e["total"] += 1
            e["reasons"][r.reason] += 1
        for e in by.values():
            e["success_rate"] = round(e["reasons"][SUCCESS] / e["total"], 6)
    return Summary(total=total, reasons=reasons, success_rate=(reasons[SUCCESS] / total) if total else float("nan"),
                   groups=dict(sorted(by.items())))


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """Results of one job, in task order, with their summary. `seconds`: wall time of the trials."""

    job_name: str
    tasks: tuple[GraspTask, ...]
    results: tuple[TrialResult, ...]
    summary: Summary
    seconds: float = 0.0

    def rows(self) -> list[dict]:
        """One flat dict per trial: the task's info, then the result's fields."""
        out = []
        for t, r in zip(self.tasks, self.results, strict=True):
            row = {"scene": self.job_name, **{k: _plain(v) for k, v in t.info.items()}, **r.as_dict()}
            out.append(row)
        return out


def _plain(v):
    if isinstance(v, (np.floating, float)):
        v = float(v)
        return None if not math.isfinite(v) else round(v, 9)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


# ---------------------------------------------------------------------------------------- running


def _run_tasks(job: ValidationJob, indices: Sequence[int]) -> list[TrialResult]:
    """Trials of job.tasks[indices] in this process (one compiled world for all of them)."""
    geometry = job.geometry or measure_gripper(job.gripper)
    sim = build_sim(job.world, job.gripper, geometry, job.settings.sim)
    out = []
    for i in indices:
        task = job.tasks[i]
        rng = make_rng(job.seed, "trial", task.index)
        out.append(run_trial(sim, task.pose, task.target, job.settings, index=task.index, rng=rng))
    return out


def _chunks(n: int, parts: int) -> list[list[int]]:
    parts = max(1, min(parts, n))
    size = math.ceil(n / parts) if n else 0
    return [list(range(k, min(k + size, n))) for k in range(0, n, size)] if n else []


def validate_many(jobs: Sequence[ValidationJob], workers: int = 1, groups_of=None,
                  on_done=None) -> list[ValidationReport]:
    """Run every job's trials with `workers` processes; reports in job order (results in task order).

    Work units are whole jobs when there are at least as many jobs as workers, else chunks of tasks.
    `groups_of(task) -> str` names a task's group for the summaries (default: its info["class"] or "all").
    `on_done(n)` is called with the number of finished units (a progress hook).
    """
    if workers < 1:
        raise ContractError(f"workers must be >= 1, got {workers}")
    measured: dict[int, GripperGeometry] = {}
    ready = []
    for job in jobs:
        if job.geometry is None:
            if id(job.gripper) not in measured:
                measured[id(job.gripper)] = measure_gripper(job.gripper)
            job = replace(job, geometry=measured[id(job.gripper)])
        ready.append(job)
    jobs = ready
    units = []
    for j, job in enumerate(jobs):
        n = len(job.tasks)
        parts = 1 if len(jobs) >= workers else max(1, workers // max(len(jobs), 1))
        for chunk in _chunks(n, parts):
            units.append((j, chunk))
    results: dict[int, dict[int, TrialResult]] = {j: {} for j in range(len(jobs))}
    t0 = time.perf_counter()
    done = 0
    if workers == 1 or len(units) <= 1:
        for j, chunk in units:
            for i, r in zip(chunk, _run_tasks(jobs[j], chunk), strict=True):
                results[j][i] = r
            done += 1
            if on_done:
                on_done(done)
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(_run_tasks, jobs[j], chunk): (j, chunk) for j, chunk in units}
            for fut in _as_completed(futures):
                j, chunk = futures[fut]
                for i, r in zip(chunk, fut.result(), strict=True):
                    results[j][i] = r
                done += 1
                if on_done:
                    on_done(done)
    seconds = time.perf_counter() - t0
    groups_of = groups_of or (lambda t: str(t.info.get("class", "all")))
    reports = []
    for j, job in enumerate(jobs):
        res = tuple(results[j][i] for i in range(len(job.tasks)))
        summary = summarize(res, [groups_of(t) for t in job.tasks])
        reports.append(ValidationReport(job.world.name, job.tasks, res, summary, seconds))
    return reports


def _as_completed(futures):
    from concurrent.futures import as_completed

    return as_completed(futures)


def validate(job: ValidationJob, workers: int = 1) -> ValidationReport:
    """All trials of one job (see `validate_many`)."""
    return validate_many([job], workers)[0]


def default_workers() -> int:
    return max(1, (os.cpu_count() or 1))


# ---------------------------------------------------------------------------------------- files


def results_record(reports: Sequence[ValidationReport], meta: dict | None = None,
                   groups_title: str = "class") -> dict:
    """The JSON record of some reports: meta, the overall summary (per group) and one row per trial."""
    rows = [row for rep in reports for row in rep.rows()]
    results = [r for rep in reports for r in rep.results]
    groups = [str(row.get(groups_title, "all")) for row in rows]
    summary = summarize(results, groups)
    return {"format": RESULTS_FORMAT, "version": RESULTS_VERSION, "meta": _plain_tree(meta or {}),
            "summary": summary.as_dict(), "trials": rows}


def _plain_tree(obj):
    if isinstance(obj, dict):
        return {str(k): _plain_tree(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain_tree(v) for v in obj]
    return _plain(obj)


def write_results_json(path, reports: Sequence[ValidationReport], meta: dict | None = None,
                       groups_title: str = "class") -> dict:
    """Write `results_record` atomically to `path`; returns the record."""
    record = results_record(reports, meta, groups_title)
    write_json_atomic(path, record)
    return record


CSV_FIRST = ("scene", "index", "success", "reason", "target", "held")


def results_csv(reports: Sequence[ValidationReport]) -> str:
    """CSV text: one row per trial, columns `CSV_FIRST` (`success`: true / false, beside `reason`), then the
    task info keys, then the metrics."""
    rows = [{**row, "success": "true" if row["reason"] == SUCCESS else "false"} for rep in reports for row in rep.rows()]
    keys: list[str] = list(CSV_FIRST)
    for row in rows:
        for k in row:
            if k not in keys and k != "detail":
                keys.append(k)
    keys.append("detail")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if row.get(k) is None else _csv_value(row.get(k))) for k in keys})
    return buf.getvalue()


def _csv_value(v):
    if isinstance(v, (list, dict)):
        import json

        return json.dumps(v, sort_keys=True)
    return v


def write_results_csv(path, reports: Sequence[ValidationReport]) -> None:
    write_text_atomic(path, results_csv(reports))
