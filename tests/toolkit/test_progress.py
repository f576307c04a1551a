"""The one progress policy: bars on a terminal, plain periodic lines otherwise, nothing when quiet."""

from __future__ import annotations

import argparse
import io

import pytest

from toolkit.progress import (
    LineProgress,
    add_progress_flags,
    format_duration,
    progress,
    progress_mode,
    resolve_mode,
)


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_auto_is_a_bar_on_a_terminal_and_lines_elsewhere():
    assert resolve_mode("auto", Tty()) == "bar"
    assert resolve_mode("auto", io.StringIO()) == "lines"
    assert resolve_mode(False) == resolve_mode(None) == "off"
    with pytest.raises(ValueError, match="expected one of"):
        resolve_mode("loud")


def test_lines_are_periodic_with_rate_and_eta_and_a_final_line():
    out, clock = io.StringIO(), FakeClock()
    bar = LineProgress(total=10, desc="scenes", unit="scene", every_s=30, file=out, clock=clock)
    for _ in range(4):  # 4 scenes in 40 s: one line after the 30 s mark
        clock.t += 10
        bar.update(1)
    bar.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "scenes: 3/10 scene (30 %), 10.0 s/scene, ETA 1m 10s"
    assert lines[-1] == "scenes: 4/10 scene (40 %), done in 40s"
    assert len(lines) == 2 and "\r" not in out.getvalue()


def test_resumed_runs_rate_counts_only_new_work():
    out, clock = io.StringIO(), FakeClock()
    bar = LineProgress(total=10, desc="s", unit="x", initial=8, every_s=1, file=out, clock=clock)
    clock.t = 5
    bar.update(1)
    assert out.getvalue().splitlines()[0] == "s: 9/10 x (90 %), 5.0 s/x, ETA 5s"


def test_quiet_and_no_progress_turn_it_off_and_iteration_still_yields():
    p = argparse.ArgumentParser()
    add_progress_flags(p)
    assert progress_mode(p.parse_args([])) == "auto"
    assert progress_mode(p.parse_args(["--quiet"])) == "off"
    assert progress_mode(p.parse_args(["--no-progress"])) == "off"
    assert progress_mode(p.parse_args(["--progress", "lines"])) == "lines"
    assert list(progress(range(3), mode="off")) == [0, 1, 2]
    assert list(progress(range(3), mode="lines", desc="t")) == [0, 1, 2]


def test_durations_read_as_people_write_them():
    assert [format_duration(s) for s in (0, 42, 185, 7830)] == ["0s", "42s", "3m 05s", "2h 10m"]
