"""Compose, settle and check one scene, retrying with a new sub-seed when the check fails."""

from __future__ import annotations

import time
from dataclasses import dataclass

from scene_gen.assets.collision import DecompositionCache, coacd_seconds
from scene_gen.scenes.compose import compose_scene
from scene_gen.scenes.settle import SettleReport, SettleSettings, settle
from toolkit.contracts import Scene
from toolkit.errors import ToolkitError
from toolkit.seeding import derive_seed


class SceneFailed(ToolkitError):
    """Every attempt at a scene failed its validity check; `reasons` says why, per attempt."""

    def __init__(self, scene_id: str, reasons: list[str]) -> None:
        super().__init__(f"scene {scene_id} failed after {len(reasons)} attempts: " + " | ".join(reasons))
        self.scene_id = scene_id
        self.reasons = tuple(reasons)


@dataclass(frozen=True, eq=False)
class BuiltScene:
    """Attributes:
    scene: the valid scene (settled when physics is on).  attempt: which attempt succeeded (0 = first).
    seed: the (sub-)seed that produced it.  failures: reasons of the failed attempts before it.
    skipped: assets that found no place on the table.  settle: the physics report (None without physics).
    seconds: {"compose": s, "coacd": s, "settle": s}: wall seconds summed over the attempts; "coacd" is the
        CoACD decompositions run (cache misses) while composing or settling, taken out of the other two, so
        a first run's cache filling is not reported as settling.
    """

    scene: Scene
    attempt: int
    seed: int
    failures: tuple[str, ...]
    skipped: tuple[str, ...]
    settle: SettleReport | None
    seconds: dict


def settle_settings_of(physics) -> SettleSettings:
    return SettleSettings(timestep=physics.timestep, max_time=physics.max_time, collision=physics.collision)


def build_scene(scene_id: str, seed: int, cfg, cache: DecompositionCache | None = None) -> BuiltScene:
    """`cfg` is a GenerateConfig. Attempt 0 uses `seed`; attempt r > 0 uses derive_seed(seed, "retry", r)."""
    failures: list[str] = []
    seconds = {"compose": 0.0, "coacd": 0.0, "settle": 0.0}

    def timed(stage: str, fn, *args):
        t0, c0 = time.perf_counter(), coacd_seconds()
        out = fn(*args)
        coacd = coacd_seconds() - c0
        seconds[stage] += time.perf_counter() - t0 - coacd
        seconds["coacd"] += coacd
        return out

    for attempt in range(cfg.physics.retries + 1):
        sub = seed if attempt == 0 else derive_seed(seed, "retry", attempt)
        composed = timed("compose", compose_scene, scene_id, sub, cfg.scene)
        if not cfg.physics.settle:
            return BuiltScene(composed.scene, attempt, sub, tuple(failures), composed.skipped, None, seconds)
        report = timed("settle", settle, composed.scene, settle_settings_of(cfg.physics), cache)
        problems = report.problems(cfg.physics.max_penetration, cfg.physics.max_speed)
        if not report.scene.objects:
            problems.append("no object left on the table")
        if not problems:
            return BuiltScene(report.scene, attempt, sub, tuple(failures), composed.skipped, report, seconds)
        failures.append(f"attempt {attempt} (seed {sub}): {'; '.join(problems)}")
    raise SceneFailed(scene_id, failures)
