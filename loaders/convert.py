"""Converting scenes and whole datasets between TO-Scene (.npz), Pointcept folders and PLY.

Every format keeps the same dataset layout; only the scene entries differ:

    toscene    <root>/TO-<variant>/<split>/<name>.npz
    pointcept  <root>/TO-<variant>/<split>/<name>/{coord,color,segment,instance,bbox}.npy + meta.json
    ply        <root>/TO-<variant>/<split>/<name>.ply

`meta_data/` (split lists and class means) is copied byte for byte, so split lists keep working (with
`skip_invalid`, the lines naming a skipped scene are dropped from the copies and listed in the report).
Sources must be regular files or folders (a FIFO or a device is refused, never opened). Output paths
are built only from validated names (`loaders.names`): a scene or folder name that is `.`/`..`,
empty, holds a separator or control character or is not UTF-8 is renamed (reported with a
`NameWarning` and in `ConvertResult.renamed`), and every write is checked to stay under DST.
Any folder structure below the root is mirrored (scenes are found by walking it, `meta_data` and
temporaries excluded). Every scene is read and validated (`loaders.toscene.validate_arrays`) before it
is written, and every file is written atomically.

All or nothing (`convert_dataset`): the outputs are staged in `<DST>.tmp-<pid>` beside DST and moved into
place only when every scene converted; otherwise `ConvertRefused` names every bad file grouped by reason
and nothing is left (no DST, no staging folder, no parent folder created for it; an existing DST as it
was). `skip_invalid=True` converts the rest and writes `DST/convert_report.json`. Pointcept output
takes a label map for `segment.npy` (default toscene52: 0..51, -1 ignore; "raw" keeps the ids).

Round trips are lossless: TO-Scene -> Pointcept -> TO-Scene and TO-Scene -> PLY -> TO-Scene give
back every array with its dtype, shape and values bitwise, in the original key order and compression
(for files written by `toolkit.io.npz_bytes`, even the bytes are identical). Inside Pointcept/PLY
the dtypes may change as documented in `loaders.pointcept` and `loaders.ply`; the originals are
recorded there and restored.
"""

from __future__ import annotations

import os
import re
import stat
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from loaders.names import MAX_NAME_BYTES, NameAllocator, check_inside, sanitise, show, unsafe_reason
from loaders.ply import read_scene_ply, write_scene_ply
from loaders.pointcept import folder_labels, is_scene_folder, scene_arrays_from_folder, write_scene_folder
from loaders.settings import ReadLimits
from loaders.staging import Staging
from loaders.toscene.layout import default_data_dir, split_candidates
from loaders.toscene.reader import FormatWarning, SceneFormatError, emit_warnings, read_scene, validate_arrays
from toolkit.errors import ConfigError, FormatError, OutputError
from toolkit.io import write_bytes_atomic, write_json_atomic, write_npz_atomic
from toolkit.progress import ProgressMode
from toolkit.progress import progress as progress_bar

FORMATS = ("toscene", "pointcept", "ply")
_SUFFIX = {"toscene": ".npz", "ply": ".ply", "pointcept": ""}


@dataclass(frozen=True)
class SceneData:
    """A scene in TO-Scene key names with its original dtypes and key order."""

    name: str
    arrays: dict
    compressed: bool = False


class NameWarning(FormatWarning):
    """A source name could not be used as an output name and was renamed."""


@dataclass(frozen=True)
class ConvertResult:
    """What `convert_dataset` did; `renamed` holds (source path, output path) per renamed name."""

    source_format: str
    target_format: str
    scenes: int
    copied_meta_files: int
    destination: Path
    renamed: tuple[tuple[str, str], ...] = ()
    skipped: tuple[InvalidInput, ...] = ()
    report: Path | None = None
    label_map: str | None = None


def _file_kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_source(src: Path) -> None:
    """FormatError unless `src` (symlinks followed) is an existing regular file or folder."""
    try:
        st = os.stat(src)
    except FileNotFoundError:
        raise FormatError(f"{show(src)}: no such file or folder") from None
    except OSError as exc:
        raise FormatError(f"{show(src)}: cannot read ({exc.strerror or exc})") from None
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise FormatError(
            f"{show(src)}: is {_file_kind(st.st_mode)}, not a regular file or folder; expected a .npz or .ply scene "
            f"file, a Pointcept scene folder or a dataset root"
        )


def _check_format(fmt: str, what: str) -> str:
    if fmt not in FORMATS:
        raise FormatError(f"unknown {what} format {fmt!r}; known: {', '.join(FORMATS)}")
    return fmt


def _is_meta(name: str) -> bool:
    return name.lower().replace("-", "_") == "meta_data"


def _entries(root: Path) -> Iterator[tuple[str, Path]]:
    """(format, path) of every scene entry below `root` (meta_data and temporaries excluded).

    A root laid out as a TO-Scene dataset (it has `TO-<variant>` folders) is searched only inside
    those, so side folders (this toolkit's `sidecar/`, a user's notes) are left alone.
    """
    variant_dirs = {d.name for d in root.iterdir() if d.is_dir() and re.match(r"(?i)^to[-_]", d.name)}
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if here == root and variant_dirs:
            dirnames[:] = sorted(d for d in dirnames if d in variant_dirs)
            continue  # files directly in a dataset root are not scenes
        dirnames[:] = sorted(d for d in dirnames if not (here == root and _is_meta(d)) and ".tmp-" not in d)
        keep = []
        for d in dirnames:
            if is_scene_folder(here / d):
                yield "pointcept", here / d
            else:
                keep.append(d)
        dirnames[:] = keep
        for f in sorted(filenames):
            if ".tmp-" in f:
                continue
            if f.endswith(".npz"):
                yield "toscene", here / f
            elif f.endswith(".ply"):
                yield "ply", here / f


def detect_format(src: str | os.PathLike[str]) -> str:
    """"toscene", "pointcept" or "ply" for a scene file, a scene folder or a dataset root."""
    src = Path(src)
    check_source(src)
    if src.is_file():
        if src.suffix == ".npz":
            return "toscene"
        if src.suffix == ".ply":
            return "ply"
        raise FormatError(f"{src}: cannot tell the format (expected .npz, .ply or a Pointcept folder); use --from")
    if is_scene_folder(src):
        return "pointcept"
    kinds = {fmt for fmt, _ in _entries(src)}
    if len(kinds) == 1:
        return kinds.pop()
    if not kinds:
        raise FormatError(
            f"{src}: cannot tell the source format: no .npz, .ply or Pointcept scene folders (coord.npy) found; "
            f"use --from {'|'.join(FORMATS)}"
        )
    raise FormatError(f"{src}: holds scenes of several formats ({', '.join(sorted(kinds))}); choose one with --from")


def load_scene(path: str | os.PathLike[str], fmt: str | None = None, limits: ReadLimits | None = None) -> SceneData:
    """Read and validate one scene of any format (FormatError naming the file otherwise).

    `limits` (default `loaders.settings.DEFAULT_LIMITS`) bounds what a TO-Scene file may declare.
    """
    path = Path(path)
    check_source(path)
    fmt = _check_format(fmt or detect_format(path), "source")
    if fmt == "toscene":
        scene = read_scene(path, limits=limits)
        return SceneData(path.stem, dict(scene.raw), scene.compressed)
    if fmt == "pointcept":
        arrays, compressed = scene_arrays_from_folder(path)
        name = path.name
    else:
        arrays, compressed = read_scene_ply(path)
        name = path.stem
    problems, notes = validate_arrays(arrays)
    if problems:
        raise SceneFormatError(path, problems)
    emit_warnings(path, notes)
    return SceneData(name, arrays, compressed)


def save_scene(scene: SceneData, path: str | os.PathLike[str], fmt: str, label_map=None) -> Path:
    """Write a scene in `fmt` at `path` (a file, or a folder for Pointcept with `label_map`, default
    toscene52; see `loaders.pointcept`)."""
    fmt = _check_format(fmt, "target")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "toscene":
        return write_npz_atomic(path, scene.arrays, compress=scene.compressed)
    if fmt == "pointcept":
        return write_scene_folder(path, scene.arrays, name=scene.name, compressed=scene.compressed,
                                  label_map=label_map)
    return write_scene_ply(path, scene.arrays, compressed=scene.compressed)


def target_path(folder: Path, name: str, fmt: str) -> Path:
    """`folder/<name><suffix of fmt>`; FormatError if `name` is not a safe file name (see `loaders.names`)."""
    reason = unsafe_reason(name, _SUFFIX[fmt])
    if reason:
        raise FormatError(f"{show(folder)}: cannot name an output after a scene: {reason}")
    return folder / f"{name}{_SUFFIX[fmt]}"


def plan_outputs(src: Path, dst: Path, items: list[tuple[Path, str, str]]) -> tuple[dict[Path, Path], list[tuple[str, str]]]:
    """Output paths under `dst` for source paths under `src`, built from validated names only.

    `items` holds (source path, output leaf name, output suffix). Folder names are mirrored and the
    leaf named `leaf + suffix`; an unsafe component is renamed (unique in its output folder, safe names
    keep theirs). Returns ({source path: output path}, [(source, output) of each renamed component]).
    """
    namer = NameAllocator()
    leaves = [(p, p.relative_to(src).parts[:-1], leaf, suffix) for p, leaf, suffix in items]
    dirs = sorted({d[:i] for _, d, _, _ in leaves for i in range(1, len(d) + 1)}, key=lambda t: (len(t), t))
    dir_map: dict[tuple[str, ...], tuple[str, ...]] = {(): ()}
    out: dict[Path, Path] = {}
    renamed: list[tuple[str, str]] = []
    depth = max((len(d) for _, d, _, _ in leaves), default=0)
    for level in range(depth + 1):
        level_dirs = [d for d in dirs if len(d) == level + 1]
        level_leaves = [x for x in leaves if len(x[1]) == level]
        pending_dirs = [d for d in level_dirs if not namer.reserve(dir_map[d[:-1]], d[-1])]
        for d in level_dirs:
            if d not in pending_dirs:
                dir_map[d] = dir_map[d[:-1]] + (d[-1],)
        pending = []
        for x in level_leaves:
            if namer.reserve(dir_map[x[1]], x[2], x[3]):
                out[x[0]] = dst.joinpath(*dir_map[x[1]], x[2] + x[3])
            else:
                pending.append(x)
        for d in pending_dirs:
            dir_map[d] = dir_map[d[:-1]] + (namer.allocate(dir_map[d[:-1]], d[-1]),)
            renamed.append((show(src.joinpath(*d)), show(dst.joinpath(*dir_map[d]))))
        for p, d, leaf, suffix in pending:
            out[p] = dst.joinpath(*dir_map[d], namer.allocate(dir_map[d], leaf, suffix) + suffix)
            renamed.append((show(p), show(out[p])))
    return out, renamed


def convert_scene(src: str | os.PathLike[str], dst: str | os.PathLike[str], to: str, from_: str | None = None,
                  limits: ReadLimits | None = None, label_map: str | os.PathLike[str] | None = None) -> Path:
    """Convert one scene; `dst` is the output file (or folder for Pointcept). The source is read and
    validated before anything is written; a Pointcept folder appears whole (staged, then renamed)."""
    _check_format(to, "target")
    labels = _labels_for(to, label_map)
    scene = load_scene(src, from_, limits)
    dst = Path(dst)
    with Staging(dst.parent) as staging:
        if to == "pointcept":
            stage = staging.new_folder(dst.name)
            save_scene(scene, stage, to, labels)
            staging.commit([(stage, dst)])
        else:
            staging.make_parent()
            save_scene(scene, dst, to, labels)
            staging.keep()
    return dst


def _labels_for(to: str, label_map: str | os.PathLike[str] | None):
    if to != "pointcept":
        if label_map is not None:
            raise ConfigError(f"--label-map applies to --to pointcept only (PLY and TO-Scene keep the raw ids), not "
                              f"--to {to}")
        return None
    return folder_labels(label_map)


@dataclass(frozen=True)
class InvalidInput:
    """A source scene `convert` could not read: its path and the reason (one line)."""

    path: Path
    reason: str

    @property
    def group(self) -> str:
        """The reason with numbers and listed values blanked, so files with the same problem group."""
        text = re.sub(r"\[[^\]]*\]", "[...]", self.reason)
        return re.sub(r"-?\d+(\.\d+)?(e[+-]?\d+)?", "N", text)


class ConvertRefused(FormatError):
    """Some source scenes are invalid and `skip_invalid` was not set: nothing was written.

    `invalid` lists every bad file; `lines()` gives the grouped listing the CLI prints; `str()` is one
    line naming every bad file.
    """

    def __init__(self, src: Path, invalid: list[InvalidInput], total: int) -> None:
        self.src, self.invalid, self.total = src, list(invalid), total
        summary = "; ".join(f"{_rel(i.path, src)}: {i.reason}" for items in self.groups().values() for i in items)
        super().__init__(f"{self.headline()}: {summary}")

    def headline(self) -> str:
        n, ok = len(self.invalid), self.total - len(self.invalid)
        return (f"{show(self.src)}: {n} of {self.total} scene file(s) invalid, nothing written"
                + (f" (--skip-invalid converts the other {ok})" if ok else ""))

    def groups(self) -> dict[str, list[InvalidInput]]:
        out: dict[str, list[InvalidInput]] = {}
        for item in self.invalid:
            out.setdefault(item.group, []).append(item)
        return out

    def lines(self) -> list[str]:
        """One line for one bad file; else the headline, then per reason group its file count and one line
        per file with its full reason."""
        if len(self.invalid) == 1:
            return [str(self)]
        out = [self.headline() + ":"]
        for g, items in self.groups().items():
            out.append(f"  {g} ({len(items)} file(s)):")
            out += [f"    {_rel(i.path, self.src)}: {i.reason}" for i in items]
        return out


def _rel(path: Path, root: Path) -> str:
    try:
        return show(path.relative_to(root)) if path != root else show(path)
    except ValueError:
        return show(path)


def _reason(exc: FormatError, path: Path) -> str:
    if isinstance(exc, SceneFormatError):
        return "; ".join(exc.problems)
    text = str(exc)
    for prefix in (f"{path}: ", f"{show(path)}: "):
        if text.startswith(prefix):
            return text[len(prefix):]
    return text


REPORT_NAME = "convert_report.json"


def convert_dataset(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    to: str,
    from_: str | None = None,
    progress: ProgressMode | bool = "auto",
    limits: ReadLimits | None = None,
    *,
    label_map: str | os.PathLike[str] | None = None,
    skip_invalid: bool = False,
) -> ConvertResult:
    """Convert a whole dataset (or one scene) from `src` into `dst` in format `to`, all or nothing.

    Every scene is read and validated, and written into a staging folder beside `dst`; only when all
    succeeded is it moved into place (`dst` renamed whole if it did not exist, else each output moved
    in). A bad scene stops nothing early: at the end, if any was bad, `ConvertRefused` names them all
    (grouped by reason) and nothing is left (no `dst`, no staging folder, `dst` as it was if it
    existed). With `skip_invalid`, the other scenes are converted and `dst/convert_report.json` lists
    the skipped files with their reasons. `label_map` (Pointcept only): "raw", a built-in map (default
    toscene52) or a remap file. `progress`: a `toolkit.progress` mode (True = "auto", False = "off").
    """
    src, dst = Path(src), Path(dst)
    _check_format(to, "target")
    labels = _labels_for(to, label_map)
    check_source(src)
    fmt = _check_format(from_, "source") if from_ else detect_format(src)
    if src.is_file() or (fmt == "pointcept" and is_scene_folder(src)):
        return _convert_one(src, dst, to, fmt, limits, labels)
    if not src.is_dir():
        raise FormatError(f"{show(src)}: no such file or folder")
    entries = [p for kind, p in _entries(src) if kind == fmt]
    if not entries:
        raise FormatError(f"{src}: no {fmt} scenes found")
    if dst.resolve() == src.resolve():
        raise FormatError(f"{dst}: the destination must differ from the source")
    if dst.exists() and not dst.is_dir():
        raise OutputError(f"output path {show(dst)} exists and is not a folder")
    meta_files = []
    for child in src.iterdir():
        if child.is_dir() and _is_meta(child.name):
            meta_files += [p for p in sorted(child.rglob("*")) if p.is_file() and ".tmp-" not in p.name]
    items = [(p, p.name, "") for p in meta_files]
    items += [(p, p.name if fmt == "pointcept" else p.stem, _SUFFIX[to]) for p in entries]
    outputs, renamed = plan_outputs(src, dst, items)
    for p in [*meta_files, *entries]:
        out = check_inside(dst, outputs[p])
        if p in meta_files or to != "pointcept":
            clash = out.is_dir()
        else:
            clash = out.exists() and not out.is_dir()
        if clash:
            raise OutputError(f"{show(out)}: exists and is a {'folder' if out.is_dir() else 'file'}; cannot write a "
                              f"{'file' if p in meta_files else to + ' scene'} there")
    for source, target in renamed:
        warnings.warn(f"{source}: unsafe output name; written as {target}", NameWarning, stacklevel=2)
    existed = dst.exists()
    invalid: list[InvalidInput] = []
    with Staging(dst.parent) as staging:
        stage = staging.new_folder(dst.name)
        staged = {p: stage / outputs[p].relative_to(dst) for p in [*meta_files, *entries]}
        for p in meta_files:
            staged[p].parent.mkdir(parents=True, exist_ok=True)
            with open(p, "rb") as f:
                write_bytes_atomic(staged[p], f.read())
        with progress_bar(entries, desc=f"convert {fmt} -> {to}", unit="scene", mode=progress) as bar:
            for p in bar:
                try:
                    scene = load_scene(p, fmt, limits)
                except FormatError as exc:
                    invalid.append(InvalidInput(p, _reason(exc, p)))
                    continue
                save_scene(scene, staged[p], to, labels)
        if invalid and not skip_invalid:
            raise ConvertRefused(src, invalid, len(entries))
        if len(invalid) == len(entries):
            raise ConvertRefused(src, invalid, len(entries))
        report = None
        dropped = _drop_skipped_from_split_lists(src, meta_files, staged, {i.path for i in invalid}) if invalid else []
        if skip_invalid:
            report = dst / REPORT_NAME
            write_json_atomic(stage / REPORT_NAME, {
                "format": "tabletop.convert_report",
                "source": show(src),
                "source_format": fmt,
                "target_format": to,
                "label_map": None if labels is None else labels.name,
                "converted": len(entries) - len(invalid),
                "skipped": [{"path": _rel(i.path, src), "reason": i.reason} for i in invalid],
                "meta_data_files": len(meta_files),
                "split_lines_dropped": dropped,
            })
        if not existed:
            staging.commit([(stage, dst)])
        else:
            done = [p for p in [*meta_files, *entries] if staged[p].exists()]
            moves = [(staged[p], outputs[p]) for p in done]
            if report is not None:
                moves.append((stage / REPORT_NAME, report))
            staging.commit(moves)
    return ConvertResult(fmt, to, len(entries) - len(invalid), len(meta_files), dst, tuple(renamed),
                         skipped=tuple(invalid), report=report,
                         label_map=None if labels is None else labels.name)


def _drop_skipped_from_split_lists(src: Path, meta_files: list[Path], staged: dict[Path, Path],
                                   skipped: set[Path]) -> list[dict[str, str]]:
    """Rewrite the staged copies of split lists (`meta_data/TO-<variant>/<split>.txt`) without the lines
    that name a skipped scene (resolved as `loaders.toscene.layout` does); other lines are kept byte for
    byte. Returns one {"list", "line"} per dropped line."""
    dropped: list[dict[str, str]] = []
    for p in meta_files:
        if p.suffix != ".txt":
            continue
        base = default_data_dir(p)
        if base is None:
            continue
        try:
            raw = p.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError):
            continue  # copied as is: not a split list this reader understands
        keep, changed = [], False
        for line in raw.splitlines(keepends=True):
            text = line.strip()
            if text and not text.startswith("#"):
                hit = next((base / n for n in split_candidates(text) if (base / n).is_file()), None)
                if hit is not None and hit in skipped:
                    dropped.append({"list": _rel(p, src), "line": text})
                    changed = True
                    continue
            keep.append(line)
        if changed:
            write_bytes_atomic(staged[p], "".join(keep).encode("utf-8"))
    return dropped


def _convert_one(src: Path, dst: Path, to: str, fmt: str, limits: ReadLimits | None, labels) -> ConvertResult:
    name = src.stem if src.is_file() else src.name
    renamed: tuple[tuple[str, str], ...] = ()
    if dst.suffix in (".npz", ".ply") or (to == "pointcept" and not dst.exists()):
        out = dst
    else:
        safe = name if unsafe_reason(name, _SUFFIX[to]) is None else sanitise(name, MAX_NAME_BYTES - len(_SUFFIX[to]))
        out = check_inside(dst, target_path(dst, safe, to))
        if safe != name:
            renamed = ((show(src), show(out)),)
            warnings.warn(f"{show(src)}: {unsafe_reason(name, _SUFFIX[to])}; written as {show(out)}", NameWarning,
                          stacklevel=3)
    if out.parent.exists() and not out.parent.is_dir():
        raise OutputError(f"output path {show(out.parent)} exists and is not a folder")
    if (to == "pointcept" and out.exists() and not out.is_dir()) or (to != "pointcept" and out.is_dir()):
        raise OutputError(f"{show(out)}: exists and is a {'file' if out.is_file() else 'folder'}; cannot write a "
                          f"{to} scene there")
    convert_scene(src, out, to, fmt, limits, labels)
    return ConvertResult(fmt, to, 1, 0, out, renamed, label_map=None if labels is None else labels.name)
