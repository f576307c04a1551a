"""Issue 21, build 1: one rule for every `tabletop` command.

Input problems and OS errors end in one line naming the path and the problem (exit 2); any other
exception is one "internal error" line pointing at --debug (exit 1); --debug shows the traceback.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys

import pytest

from toolkit.cli import main as cli_main

TABLETOP = [sys.executable, "-m", "toolkit"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*TABLETOP, *args], capture_output=True, text=True, timeout=300)


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def _with_command(monkeypatch, func) -> None:
    """Add a built-in command `probe` whose run is `func` (the guard is what is under test, not the command)."""
    builtins = cli_main._builtin_commands

    def register(sub):
        p = sub.add_parser("probe")
        p.set_defaults(func=lambda args: func())

    monkeypatch.setattr(cli_main, "_builtin_commands", lambda: {**builtins(), "probe": register})


def test_an_unexpected_exception_is_one_internal_error_line(monkeypatch, capsys):
    def boom():
        return {}["no such key"]

    _with_command(monkeypatch, boom)
    assert cli_main.main(["probe"]) == cli_main.EXIT_INTERNAL
    err = _lines(capsys.readouterr().err)
    assert len(err) == 1, err
    assert err[0].startswith("tabletop probe: internal error: KeyError: 'no such key'")
    assert "--debug" in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_shows_the_traceback(monkeypatch, capsys, where):
    _with_command(monkeypatch, lambda: 1 / 0)
    argv = ["--debug", "probe"] if where == "before" else ["probe", "--debug"]
    assert cli_main.main(argv) == cli_main.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ZeroDivisionError" in err
    assert err.rstrip().splitlines()[-1].startswith("tabletop probe: internal error: ZeroDivisionError")


@pytest.mark.parametrize("code", [errno.EROFS, errno.ENOSPC, errno.EMFILE, errno.EACCES])
def test_os_errors_are_one_line_naming_the_path_exit_2(monkeypatch, capsys, tmp_path, code):
    target = tmp_path / "out" / "x.npz"

    def fail():
        raise OSError(code, os.strerror(code), str(target))

    _with_command(monkeypatch, fail)
    assert cli_main.main(["probe"]) == cli_main.EXIT_USAGE
    err = _lines(capsys.readouterr().err)
    assert err == [f"tabletop probe: error: {target}: {os.strerror(code)}"]


def test_a_non_utf8_path_in_an_os_error_is_shown_escaped(monkeypatch, capsys, tmp_path):
    name = os.fsdecode(bytes(tmp_path) + b"/caf\xe9\n.npz")

    def fail():
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", name)

    _with_command(monkeypatch, fail)
    assert cli_main.main(["probe"]) == 2
    err = _lines(capsys.readouterr().err)
    assert len(err) == 1 and "caf\\xe9\\n.npz" in err[0], err


def test_convert_of_a_fifo_is_one_line_not_a_traceback(tmp_path):
    """Finding 1 through the real command: a FIFO is neither a scene file nor a folder."""
    fifo = tmp_path / "scenes"
    os.mkfifo(fifo)
    res = _run("convert", str(fifo), str(tmp_path / "dst"), "--to", "ply")
    assert res.returncode == 2, (res.returncode, res.stderr)
    err = _lines(res.stderr)
    assert len(err) == 1 and str(fifo) in err[0] and "Traceback" not in res.stderr, res.stderr
    assert not (tmp_path / "dst").exists() or not any((tmp_path / "dst").iterdir())


def test_generate_into_a_read_only_folder_is_one_line(tmp_path):
    """A real OS refusal through the real command: the output folder is a path under a plain file."""
    (tmp_path / "plain").write_text("x")
    res = _run("generate", "--out", str(tmp_path / "plain" / "ds"), "sensor.width=160", "sensor.height=120")
    assert res.returncode == 2
    err = _lines(res.stderr)
    assert len(err) == 1 and str(tmp_path / "plain") in err[0] and "Traceback" not in res.stderr
