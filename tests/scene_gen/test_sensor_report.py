"""`tabletop sensor-report` as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

TABLETOP = [sys.executable, "-m", "toolkit"]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*TABLETOP, *args], capture_output=True, text=True, timeout=300)


def test_sensor_report_writes_json_and_plot(tmp_path):
    res = run("sensor-report", "--preset", "d435i", "--out", str(tmp_path), "--json", "--frames", "1",
              "--distances", "0.3,0.5,1.0,1.5")
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert report == json.loads((tmp_path / "sensor_report.json").read_text())
    assert (tmp_path / "rms_vs_distance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [r["distance"] for r in report["walls"]] == [0.3, 0.5, 1.0, 1.5]
    for r in report["walls"]:
        assert r["rms_ratio"] == pytest.approx(1.0, abs=0.10)
        assert r["subpixel_rms_px"] == pytest.approx(0.08, rel=0.15)
        assert r["fill_rate"] > 98
    assert report["loglog_slope"] == pytest.approx(2.0, abs=0.1)
    for s in report["shadows"]:
        assert abs(s["left_px"] - s["predicted_px"]) <= 2 and s["right_px"] <= 2
    assert report["noise"]["subpixel"] == 0.08 and report["noise"]["preset"] == "d435i"


def test_sensor_report_overrides_and_table(tmp_path):
    res = run("sensor-report", "--out", str(tmp_path), "--frames", "1", "--distances", "0.5,1.0", "subpixel=0.05")
    assert res.returncode == 0, res.stderr
    assert "log-log slope" in res.stdout and "wrote" in res.stdout
    report = json.loads((tmp_path / "sensor_report.json").read_text())
    assert report["noise"]["subpixel"] == 0.05
    assert report["walls"][1]["plane_fit_rms_mm"] == pytest.approx(3.58 * 0.05 / 0.08, rel=0.1)


def test_sensor_report_bad_override_is_one_line(tmp_path):
    res = run("sensor-report", "--out", str(tmp_path), "subpixl=0.05")
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "subpixl" in lines[0]
