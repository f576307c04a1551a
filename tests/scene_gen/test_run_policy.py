"""Issue 20, build 7: one progress and logging policy for runs, CoACD as its own stage, `assets warm`.

Through the real CLI (`python -m toolkit`), stderr a pipe (a log file) or a pseudo-terminal:
- off a terminal `generate` writes plain periodic lines (no carriage returns), on a terminal a bar with
  an ETA; `--quiet` prints nothing at all on success; `--no-progress` keeps the summary;
- a folder holding a run with other settings is refused naming the differing keys (old -> new);
- with an empty cache (TABLETOP_CACHE=tmp) a first run's CoACD time is its own stage, not settle's;
- `assets warm` fills the caches the run reads, a second warm does nothing and says so, and a run after
  it computes nothing new.
"""

from __future__ import annotations

import json
import os
import pty
import re
import subprocess
import sys
from pathlib import Path

import pytest

from scene_gen.dataset.settings_diff import describe_diff, settings_diff

TABLETOP = [sys.executable, "-m", "toolkit"]
TINY = ("sensor.width=160", "sensor.height=120", "sensor.num_views=3", "physics.collision=convex",
        "output.write_gt_meshes=false")
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: one procedural mug variant of a pool no shipped table covers: its CoACD (fast) costs seconds
MUG_FAST = ("scene.classes=[mug]", "scene.asset_pool_seed=7", "scene.asset_variants=1", "scene.num_objects=[1,2]",
            "physics.collision=fast")


def _run(args: list[str], env: dict | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([*TABLETOP, *args], capture_output=True, text=True, env=env or ENV, timeout=timeout)


def _generate(out: Path, n: int, *extra: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return _run(["generate", "--out", str(out), "--num-scenes", str(n), "--seed", "5", *extra], env=env)


def _timing(root: Path, scene: str) -> dict[str, float]:
    return json.loads((root / "sidecar" / "TO-vanilla" / scene / "timing.json").read_text())


def _cache_files(root: Path) -> dict[str, int]:
    return {p.relative_to(root).as_posix(): p.stat().st_mtime_ns for p in root.rglob("*.npz")} if root.exists() else {}


# ------------------------------------------------------------------------------------ progress and --quiet


def test_off_a_terminal_generate_writes_plain_lines_and_quiet_writes_nothing(tmp_path):
    env = {**ENV, "TABLETOP_PROGRESS_EVERY": "0"}  # a line per scene instead of one every 30 s
    res = _generate(tmp_path / "a", 3, *TINY, env=env)
    assert res.returncode == 0, res.stderr
    assert "\r" not in res.stderr and "\x1b" not in res.stderr  # no bar frames in a log
    lines = res.stderr.splitlines()
    progress = [ln for ln in lines if ln.startswith("scenes: ")]
    assert re.fullmatch(r"scenes: 1/3 scene \(33 %\), \d+\.\d s/scene, ETA \d+s.*", progress[0]), progress
    assert re.fullmatch(r"scenes: 2/3 scene \(67 %\), \d+\.\d s/scene, ETA \d+s.*", progress[1]), progress
    assert re.fullmatch(r"scenes: 3/3 scene \(100 %\), done in \d+s", progress[-1]), progress
    assert any(ln.startswith("scenes written: 3") for ln in lines)  # the summary follows the lines
    assert res.stdout.strip() == f"wrote {tmp_path / 'a'}"

    quiet = _generate(tmp_path / "q", 2, "--quiet", *TINY, env=env)
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""
    assert (tmp_path / "q" / "manifest.jsonl").read_text().count('"done"') == 2  # quiet, not idle

    plain = _generate(tmp_path / "n", 1, "--no-progress", *TINY, env=env)
    assert plain.returncode == 0 and not any(ln.startswith("scenes: ") for ln in plain.stderr.splitlines())
    assert "scenes written: 1" in plain.stderr and plain.stdout.startswith("wrote ")


@pytest.mark.parametrize("backend", [("--workers", "2"), ("--ray", "--workers", "2")], ids=["pool", "ray"])
def test_quiet_is_silent_with_worker_processes_and_ray(tmp_path, backend):
    if "--ray" in backend:
        pytest.importorskip("ray")
    res = _generate(tmp_path / "q", 2, "--quiet", *backend, *TINY)
    assert res.returncode == 0 and res.stdout == "" and res.stderr == ""  # Ray's INFO start-up line was printed
    assert (tmp_path / "q" / "manifest.jsonl").read_text().count('"done"') == 2


def test_on_a_terminal_generate_draws_a_bar_with_an_eta(tmp_path):
    leader, follower = pty.openpty()
    try:
        proc = subprocess.Popen([*TABLETOP, "generate", "--out", str(tmp_path / "t"), "--num-scenes", "2", *TINY],
                                stdout=subprocess.PIPE, stderr=follower, env=ENV)
        os.close(follower)
        chunks = []
        while True:
            try:
                data = os.read(leader, 4096)
            except OSError:  # the terminal closed: the child is done
                break
            if not data:
                break
            chunks.append(data)
        proc.wait(timeout=600)
    finally:
        os.close(leader)
    err = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0, err
    assert "\r" in err  # the bar redraws in place
    bar = re.search(r"scenes:\s+50%.*1/2 \[\d\d:\d\d<\d\d:\d\d", err)  # elapsed<remaining: tqdm's ETA
    assert bar is not None, err


def test_scenes_and_assets_import_follow_the_policy(tmp_path):
    res = _run(["scenes", "--out", str(tmp_path / "s"), "--num-scenes", "2", "physics.collision=convex"],
               env={**ENV, "TABLETOP_PROGRESS_EVERY": "0"})
    assert res.returncode == 0, res.stderr
    assert "\r" not in res.stderr and re.search(r"^scenes: 2/2 scene \(100 %\), done in", res.stderr, re.M)
    assert "scenes: 2 of 2" in res.stdout
    quiet = _run(["scenes", "--out", str(tmp_path / "s2"), "--num-scenes", "1", "--quiet", "physics.collision=convex"])
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""
    assert (tmp_path / "s2" / "id0.npz").is_file()

    src = tmp_path / "meshes" / "mug"
    src.mkdir(parents=True)
    import trimesh

    trimesh.creation.cylinder(radius=0.04, height=0.1).export(src / "mug.obj")
    imp = _run(["assets", "import", str(tmp_path / "meshes"), "--out", str(tmp_path / "lib"), "--collision", "none",
                "--quiet"])
    assert imp.returncode == 0 and imp.stdout == "" and imp.stderr == "", imp.stderr
    assert json.loads((tmp_path / "lib" / "manifest.json").read_text())["assets"]
    loud = _run(["assets", "import", str(tmp_path / "meshes"), "--out", str(tmp_path / "lib2"), "--collision", "none"])
    assert loud.returncode == 0 and "\r" not in loud.stderr
    assert re.search(r"^assets: 1/1 mesh \(100 %\), done in", loud.stderr, re.M), loud.stderr


# ------------------------------------------------------------------------------------ other settings


def test_a_folder_with_another_run_is_refused_naming_what_differs(tmp_path):
    out = tmp_path / "run"
    assert _generate(out, 1, "--quiet", *TINY).returncode == 0
    before = (out / "run.json").read_bytes()
    res = _run(["generate", "--out", str(out), "--num-scenes", "1", "--seed", "6", *TINY, "sensor.num_views=4"])
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()  # one line
    assert "holds a run with other settings" in line
    assert "seed: 5 -> 6" in line and "config.sensor.num_views: 3 -> 4" in line
    assert "--overwrite" in line and "another folder" in line
    assert "config.sensor.width" not in line  # unchanged keys are not named
    assert (out / "run.json").read_bytes() == before  # nothing touched
    # the fix it names works
    assert _run(["generate", "--out", str(out), "--num-scenes", "1", "--seed", "6", "--overwrite", "--quiet", *TINY,
                 "sensor.num_views=4"]).returncode == 0


def test_settings_diff_names_leaves_in_key_order_and_counts_the_rest():
    old = {"seed": 1, "preset": "vanilla", "config": {"a": {"x": 1, "y": [1, 2]}, "b": 2.0, "gone": True}}
    new = {"seed": 1, "preset": "crowd", "config": {"a": {"x": 1, "y": (1, 3)}, "b": 2.0, "added": "z" * 100}}
    diff = settings_diff(old, new)
    assert [k for k, _, _ in diff] == ["config.a.y", "config.added", "config.gone", "preset"]
    assert settings_diff(old, json.loads(json.dumps(old))) == []
    text = describe_diff(diff, limit=2, width=20)
    assert text.startswith("config.a.y: [1, 2] -> [1, 3], config.added: (absent) -> 'zzzzzzzzzzzzzzzz...")
    assert text.endswith("(and 2 more)")


# ------------------------------------------------------------------------------------ coacd as a stage


def test_a_first_runs_coacd_is_its_own_stage_and_not_settle(tmp_path):
    env = {**ENV, "TABLETOP_CACHE": str(tmp_path / "cache")}
    first = _generate(tmp_path / "cold", 2, "--no-progress", *TINY, *MUG_FAST, env=env)
    assert first.returncode == 0, first.stderr
    cold0, cold1 = _timing(tmp_path / "cold", "id0"), _timing(tmp_path / "cold", "id1")
    assert cold0["coacd"] > 0.5  # CoACD ran for the mug (seconds)
    assert cold1["coacd"] == 0.0  # the same pool mug: read from the cache
    row = re.search(r"^coacd\s+(\d+\.\d+)", first.stderr, re.M)
    assert row is not None and abs(float(row.group(1)) - cold0["coacd"]) < 0.02, first.stderr
    manifest = [json.loads(ln) for ln in (tmp_path / "cold" / "manifest.jsonl").read_text().splitlines()]
    assert manifest[0]["seconds"]["coacd"] == cold0["coacd"]

    # the same scene again with the cache now warm: no CoACD, and its settle time is the cold run's,
    # which it would exceed by the CoACD seconds if they were counted as settling
    again = _generate(tmp_path / "warm", 1, "--quiet", *TINY, *MUG_FAST, env=env)
    assert again.returncode == 0, again.stderr
    warm0 = _timing(tmp_path / "warm", "id0")
    assert warm0["coacd"] == 0.0
    assert cold0["settle"] < warm0["settle"] + 0.5 * cold0["coacd"], (cold0, warm0)


# ------------------------------------------------------------------------------------ assets warm


def test_assets_warm_fills_the_caches_a_run_reads_and_a_second_warm_does_nothing(tmp_path):
    cache = tmp_path / "cache"
    env = {**ENV, "TABLETOP_CACHE": str(cache)}
    settings = ["scene.classes=[bowl]", "scene.asset_pool_seed=7", "scene.asset_variants=2", "scene.upright_share=0.5"]
    res = _run(["assets", "warm", "--sources", "procedural,ycb", *settings], env=env)
    assert res.returncode == 0, res.stderr
    assert "warm: 3 meshes of procedural, ycb" in res.stdout  # 2 pool bowls + YCB's 024_bowl
    assert re.search(r"^warm: 3/3 mesh \(100 %\), done in", res.stderr, re.M) and "\r" not in res.stderr
    filled = _cache_files(cache)
    folders = {k.split("/")[0] for k in filled}
    assert folders == {"coacd", "rest_poses", "ycb_assets"}, filled  # splits, resting poses, the YCB import
    assert sum(k.startswith("rest_poses/") for k in filled) == 3
    for top in ("coacd", "rest_poses", "ycb_assets"):
        n = sum(k.startswith(top + "/") for k in filled)
        assert re.search(rf"added {n} .*\({top}/\)", res.stdout), res.stdout

    second = _run(["assets", "warm", "--sources", "procedural,ycb", *settings], env=env)
    assert second.returncode == 0 and "nothing to do" in second.stdout and "added" not in second.stdout
    assert _cache_files(cache) == filled  # not a file written or rewritten

    # a run with these settings finds everything it needs: it computes (and writes) nothing new
    run = _generate(tmp_path / "ds", 3, "--quiet", "scene.sources=procedural,ycb", *settings, *TINY, env=env)
    assert run.returncode == 0, run.stderr
    assert _cache_files(cache) == filled
    assert all(_timing(tmp_path / "ds", f"id{k}")["coacd"] == 0.0 for k in range(3))

    quiet = _run(["assets", "warm", "--quiet", "--sources", "procedural,ycb", *settings], env=env)
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == ""


def test_assets_warm_runs_coacd_ahead_so_the_first_scene_pays_none(tmp_path):
    env = {**ENV, "TABLETOP_CACHE": str(tmp_path / "cache")}
    res = _run(["assets", "warm", *MUG_FAST], env=env)
    assert res.returncode == 0, res.stderr
    spent = re.search(r"CoACD: (\d+\.\d) s", res.stdout)
    assert spent is not None and float(spent.group(1)) > 0.5, res.stdout
    run = _generate(tmp_path / "ds", 1, "--quiet", *TINY, *MUG_FAST, env=env)
    assert run.returncode == 0, run.stderr
    assert _timing(tmp_path / "ds", "id0")["coacd"] == 0.0


def test_assets_warm_refuses_a_bad_source_in_one_line(tmp_path):
    res = _run(["assets", "warm", "--sources", str(tmp_path / "nope")], env={**ENV, "TABLETOP_CACHE": str(tmp_path)})
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert str(tmp_path / "nope") in line and "no such folder" in line


@pytest.mark.parametrize("value", ["soon", "-1"])
def test_a_bad_progress_period_is_a_config_error(tmp_path, value):
    res = _generate(tmp_path / "x", 1, *TINY, env={**ENV, "TABLETOP_PROGRESS_EVERY": value})
    assert res.returncode == 2 and "TABLETOP_PROGRESS_EVERY" in res.stderr and "Traceback" not in res.stderr
