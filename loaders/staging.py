"""Staging: output written beside its final place and moved in only when the whole job succeeded.

Used by `loaders.convert` so that a conversion is all or nothing: a crash leaves only a
`<name>.tmp-<pid>` folder (never a half folder under the final name), which a later run removes once
that process is gone; a refused job removes its staging and the parent folders it created.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
from pathlib import Path

from loaders.names import show
from toolkit.errors import OutputError
from toolkit.io import pid_alive, temporary_owner


class Staging:
    """Output written beside its final place and moved in only when the whole job succeeded.

    Staged folders are `<parent>/<name>.tmp-<pid>` (a crash leaves nothing under the final name, and a
    later run removes them once this process is gone). Folders created for the output's parents are
    removed again if the job fails, so a refused run leaves nothing behind.
    """

    def __init__(self, parent: Path) -> None:
        self.parent = Path(parent)
        self.created: list[Path] = []
        self.stages: list[Path] = []
        self.moved_aside: list[tuple[Path, Path]] = []
        self.done = False

    def __enter__(self) -> Staging:
        return self

    def make_parent(self) -> None:
        missing = []
        p = self.parent
        while not p.exists() and p != p.parent:
            missing.append(p)
            p = p.parent
        try:
            self.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the output folder {show(self.parent)}: {exc.strerror or exc}") from exc
        self.created += missing  # deepest first, as they must be removed

    def new_folder(self, name: str) -> Path:
        """A fresh staging folder for an output called `name` in the parent (stale ones of dead runs removed)."""
        self.make_parent()
        for old in self.parent.glob(f"{glob.escape(name)}.tmp-*"):
            owner = temporary_owner(old)
            if owner is not None and not pid_alive(owner) and old.is_dir():
                shutil.rmtree(old, ignore_errors=True)
        stage = self.parent / f"{name}.tmp-{os.getpid()}"
        if stage.exists():
            shutil.rmtree(stage)
        try:
            stage.mkdir()
        except OSError as exc:
            raise OutputError(f"cannot write beside {show(self.parent / name)}: {exc.strerror or exc}") from exc
        self.stages.append(stage)
        return stage

    def commit(self, moves: list[tuple[Path, Path]]) -> None:
        """Move each staged path to its target (an existing folder target is replaced as a whole)."""
        for staged, target in moves:
            if target.is_dir() and staged.is_dir():
                aside = target.with_name(f"{target.name}.old.tmp-{os.getpid()}")
                os.replace(target, aside)
                self.moved_aside.append((aside, target))
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staged, target)
        for aside, _ in self.moved_aside:
            shutil.rmtree(aside, ignore_errors=True)
        self.moved_aside = []
        self.keep()

    def keep(self) -> None:
        self.done = True

    def __exit__(self, exc_type, exc, tb) -> None:
        for stage in self.stages:
            if stage.exists() and (not self.done or stage.is_dir()):
                shutil.rmtree(stage, ignore_errors=True)
        if self.done:
            return
        for aside, target in self.moved_aside:  # put back what a failed commit moved aside
            with contextlib.suppress(OSError):
                if target.exists():
                    shutil.rmtree(target, ignore_errors=True)
                os.replace(aside, target)
        for d in self.created:
            with contextlib.suppress(OSError):
                d.rmdir()
