"""TO-Scene split lists and dataset layout discovery.

Layout under a dataset root (folder names matched case-insensitively, `-` and `_` alike, so
`TO_Vanilla`, `TO-vanilla` and `to-VANILLA` are the same folder):

    TO-<variant>/{train,val,test}/<name>.npz
    meta_data/TO-<variant>/{train,val,test}.txt
    meta_data/means/TO-<variant>-means.npz

Variants: vanilla, crowd, scannet, and real (TO-Real, the 97-file real-scan test set; its files may
also lie directly in `TO-Real/`, which is then read as the split "test").

Split-list lines: `scene0309_01_id0_0.003` resolves to `id0.npz` (the dataset's own convention) or
to `<whole line>.npz` (one consumer's convention); TO_ScanNet stems like `scene0644_00_07` resolve
to `<line>.npz`; a line already ending in `.npz` is taken as is. Blank lines and `#` comments are
skipped.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from toolkit.errors import FormatError

VARIANTS = ("vanilla", "crowd", "scannet", "real")
SPLITS = ("train", "val", "test")
_ID_FIELD = re.compile(r"^id\d+$")


def _norm(name: str) -> str:
    return name.lower().replace("_", "-")


def find_child(folder: Path, name: str) -> Path | None:
    """The child of `folder` whose name equals `name` ignoring case and `-`/`_`; None if absent."""
    exact = folder / name
    if exact.exists():
        return exact
    if not folder.is_dir():
        return None
    want = _norm(name)
    matches = sorted(p for p in folder.iterdir() if _norm(p.name) == want)
    return matches[0] if matches else None


def split_candidates(line: str) -> list[str]:
    """File names a split-list line may refer to, in the order they are tried."""
    line = line.strip()
    if line.endswith(".npz"):
        return [line]
    names = []
    for fld in line.split("_"):
        if _ID_FIELD.match(fld):
            names.append(f"{fld}.npz")
            break
    names.append(f"{line}.npz")
    return names


def read_split_lines(path: str | os.PathLike[str]) -> list[str]:
    """The non-blank, non-comment lines of a split list (FormatError if it cannot be read)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"{path}: cannot read split list ({exc})") from None
    return [s for line in text.splitlines() if (s := line.strip()) and not s.startswith("#")]


def default_data_dir(split_list: Path) -> Path | None:
    """`meta_data/TO-x/<split>.txt` -> `<root>/TO-x/<split>` (found case-insensitively), if it exists."""
    split_list = Path(split_list)
    variant_dir = split_list.parent
    meta = variant_dir.parent
    if _norm(meta.name) != "meta-data":
        return None
    folder = find_child(meta.parent, variant_dir.name)
    if folder is None:
        return None
    sub = find_child(folder, split_list.stem)
    return sub if sub is not None else folder


def read_split_list(path: str | os.PathLike[str], data_dir: str | os.PathLike[str] | None = None) -> list[Path]:
    """The scene files a split list names, resolved against `data_dir` (default: from the layout).

    Every line must resolve to an existing file; otherwise a FormatError lists the lines and the
    paths tried.
    """
    path = Path(path)
    lines = read_split_lines(path)
    base = Path(data_dir) if data_dir is not None else default_data_dir(path)
    if base is None:
        raise FormatError(
            f"{path}: cannot tell where the scene files are (not under meta_data/TO-<variant>/); pass data_dir"
        )
    files: list[Path] = []
    missing: list[str] = []
    for number, line in enumerate(lines, 1):
        tried = [base / name for name in split_candidates(line)]
        hit = next((p for p in tried if p.is_file()), None)
        if hit is None:
            missing.append(f"line {number} {line!r} (tried {', '.join(str(p) for p in tried)})")
        else:
            files.append(hit)
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise FormatError(f"{path}: {len(missing)} line(s) name no existing file: {'; '.join(missing[:5])}{more}")
    return files


@dataclass(frozen=True)
class TosceneDataset:
    """The files of one variant under a TO-Scene dataset root.

    `TosceneDataset(root, "vanilla").files("train")` lists the train scenes: from the split list when
    there is one, else every `.npz` in the split folder, sorted by name.
    """

    root: Path
    variant: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))
        v = self.variant.lower().removeprefix("to-").removeprefix("to_")
        if v not in VARIANTS:
            raise FormatError(f"unknown TO-Scene variant {self.variant!r}; known: {', '.join(VARIANTS)}")
        object.__setattr__(self, "variant", v)

    @property
    def folder_name(self) -> str:
        return "TO-Real" if self.variant == "real" else f"TO-{self.variant}"

    @property
    def folder(self) -> Path | None:
        return find_child(self.root, self.folder_name)

    @property
    def meta_folder(self) -> Path | None:
        meta = find_child(self.root, "meta_data")
        return None if meta is None else find_child(meta, self.folder_name)

    @property
    def means_path(self) -> Path | None:
        meta = find_child(self.root, "meta_data")
        means = None if meta is None else find_child(meta, "means")
        return None if means is None else find_child(means, f"{self.folder_name}-means.npz")

    def data_dir(self, split: str) -> Path | None:
        folder = self.folder
        if folder is None:
            return None
        sub = find_child(folder, split)
        if sub is not None and sub.is_dir():
            return sub
        if split == "test" and not any(find_child(folder, s) for s in SPLITS) and any(folder.glob("*.npz")):
            return folder  # TO-Real may hold its files directly
        return None

    def split_list(self, split: str) -> Path | None:
        meta = self.meta_folder
        return None if meta is None else find_child(meta, f"{split}.txt")

    def splits(self) -> list[str]:
        return [s for s in SPLITS if self.data_dir(s) is not None]

    def files(self, split: str) -> list[Path]:
        data = self.data_dir(split)
        if data is None:
            raise FormatError(f"{self.root}: no {self.folder_name}/{split} folder (variant {self.variant})")
        listing = self.split_list(split)
        if listing is not None:
            return read_split_list(listing, data)
        return sorted(data.glob("*.npz"))


def discover(root: str | os.PathLike[str]) -> list[TosceneDataset]:
    """Every variant present under `root` (a folder `TO-<variant>` in any spelling)."""
    root = Path(root)
    found = []
    for v in VARIANTS:
        ds = TosceneDataset(root, v)
        if ds.folder is not None and ds.folder.is_dir():
            found.append(ds)
    return found
