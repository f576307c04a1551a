"""Finding the scenes a command is given: the one rule `segment`, `evaluate --gt` (and their tests) share.

An input is
    * a TO-Scene `.npz` scene file,
    * a Pointcept scene folder (a folder with `coord.npy`, `loaders.pointcept.is_scene_folder`), or
    * any other folder, searched recursively for both: every `.npz` file that is not inside a
      Pointcept scene folder, and every Pointcept scene folder (not descended into). Paths with a
      `meta_data/` or `sidecar/` folder in them (TO-Scene's metadata, the generator's sidecars) are
      skipped, and so are the paths under an `exclude` folder (e.g. the prediction folder when it lies
      inside the ground-truth folder).

A scene's name is its file stem (`id7.npz` -> `id7`) or its folder name (`id7/` -> `id7`); that is the
name of its prediction file `<name>.npz`. Results are sorted within each input and given in input order.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from loaders.pointcept import is_scene_folder
from toolkit.errors import FormatError

#: folders never searched for scenes (compared case-insensitively).
SKIP_DIRS = frozenset({"meta_data", "sidecar"})


def scene_name(path: Path) -> str:
    """`id7` for `.../id7.npz` and for a Pointcept folder `.../id7`."""
    return path.stem if path.is_file() else path.name


def _inside(path: Path, folders: Sequence[Path]) -> bool:
    rp = path.resolve()
    return any(rp == f or f in rp.parents for f in folders)


def find_scene_paths(path: str | os.PathLike[str], exclude: Iterable[str | os.PathLike[str]] = ()) -> list[Path]:
    """The scenes of one input (see the module docstring), sorted; FormatError naming the input otherwise."""
    p = Path(path)
    if p.is_file() and p.suffix == ".npz":
        return [p]
    if p.is_dir() and is_scene_folder(p):
        return [p]
    if not p.is_dir():
        raise FormatError(f"{p}: not a .npz scene file, a Pointcept scene folder or a folder of scenes")
    skip = [Path(e).resolve() for e in exclude]
    hits = []
    for q in sorted(p.rglob("*")):
        rel = q.relative_to(p).parts
        if SKIP_DIRS & {part.lower() for part in rel} or (skip and _inside(q, skip)):
            continue
        in_scene_folder = any(is_scene_folder(p.joinpath(*rel[:i])) for i in range(1, len(rel)))
        if in_scene_folder:
            continue
        if (q.is_file() and q.suffix == ".npz") or is_scene_folder(q):
            hits.append(q)
    if not hits:
        raise FormatError(f"{p}: holds no TO-Scene .npz file or Pointcept scene folder")
    return hits
