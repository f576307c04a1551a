"""Asset libraries from folders of mesh files: discovery, class assignment, import, manifest.

Where the class comes from, by `layout`:
    manifest   a CSV (columns `path,class`) or YAML (list of {path, class}) file, paths relative to SRC
    shapenet   SRC/<synset>/<model id>/models/model_normalized.obj (y-up, unit-normalised: rescaled)
    modelnet   SRC/<class>/<split>/<name>.off (z-up, arbitrary units: rescaled)
    folders    SRC/<class>/<any name>.<ext>
    auto       the first of shapenet / modelnet / folders that the folder looks like
Class names go through the shared matcher (`scene_gen.assets.class_match`: id prefixes like "003_",
synonyms, plurals, the head word, fuzzy names), after the built-in ShapeNet synset and ModelNet40 tables
and the user's `name_map` (YAML: name -> TO-Scene class, "otherprop" or "skip"). A name that matches no
class becomes a distractor ("otherprop") or is skipped, by `unmatched`. Every decision is recorded.

In the `folders` layout an object is a folder: SRC/<object>/... Collision pieces shipped beside the
visual mesh (`*_coacd_*`, `*_collision_*`, or those an MJCF/URDF in the folder names) become the
asset's collision parts instead of objects of their own; the folder's MJCF/URDF gives mass and
friction; a LICENSE file (object folder, then SRC) or `license` gives the licence. A folder with several
visual meshes keeps one (the one its MJCF names, else `textured`/`model`/... by name) and reports the rest.

A library written by `import_library` (version 2):
    LIB/manifest.json                       assets (class, how it matched, licence, mass, collision) and skips
    LIB/assets/<class>/<asset>.npz          MeshAsset contracts with collision parts, mass, friction, licence
    LIB/collision/                          the CoACD cache of these assets
"""

from __future__ import annotations

import csv
import os
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from scene_gen.assets.class_match import DISTRACTOR_NAME, ClassMatch, match_class
from scene_gen.assets.importing import SUPPORTED_SUFFIXES, ImportSettings, MeshRejected
from scene_gen.assets.library_writer import LibraryWriter
from scene_gen.assets.shipped import is_collision_piece, physics_files
from toolkit.errors import ConfigError, ToolkitError
from toolkit.taxonomy import normalise_name, tabletop_class

#: ShapeNetCore synset ids of classes that are TO-Scene tabletop classes.
SHAPENET_SYNSETS = {
    "02773838": "bag", "02876657": "bottle", "02880940": "bowl", "02942699": "camera", "02946921": "can",
    "02954340": "cap", "02992529": "phone", "03046257": "clock", "03085013": "keyboard", "03211117": "display",
    "03261776": "earphone", "03593526": "jar", "03624134": "knife", "03636649": "lamp", "03642806": "laptop",
    "03759954": "microphone", "03761084": "microwave", "03797390": "mug", "03991062": "plant",
    "04004475": "printer", "04074963": "remote_control", "04401088": "phone",
}
#: ModelNet40 names of classes that are TO-Scene tabletop classes.
MODELNET_NAMES = {
    "bottle": "bottle", "bowl": "bowl", "cup": "mug", "flower_pot": "plant", "keyboard": "keyboard",
    "lamp": "lamp", "laptop": "laptop", "monitor": "display", "plant": "plant", "radio": "radio", "vase": "vase",
}


@dataclass(frozen=True)
class Candidate:
    """A visual mesh found in SRC, the name its location gives its class (None: unknown), the object
    it belongs to (its folder in the `folders` layout), and a licence from the manifest (None: look)."""

    path: Path
    label: str | None
    object_key: str = ""
    license: str | None = None
    refused: tuple[str, str] | None = None  # (kind, one-line reason): skip without reading the file


@dataclass
class LibrarySummary:
    """What an import did: counts by class, how names matched, and the skipped files grouped by reason."""

    imported: int = 0
    warnings: list[str] = field(default_factory=list)  # one line each, e.g. a size far off the class prior
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (file, one-line reason)
    skip_kinds: list[str] = field(default_factory=list)  # the reason's kind, parallel to `skipped`
    by_class: Counter = field(default_factory=Counter)
    matches: list[ClassMatch] = field(default_factory=list)
    collision_from: Counter = field(default_factory=Counter)  # "shipped", "coacd", "none"

    def skip(self, rel: str, kind: str, reason: str) -> None:
        self.skipped.append((rel, reason))
        self.skip_kinds.append(kind)

    def reasons(self) -> Counter:
        """How many files were skipped for each kind of reason."""
        return Counter(self.skip_kinds)

    def table(self) -> str:
        lines = [f"imported {self.imported}, skipped {len(self.skipped)}"]
        lines += [f"  {cls:<16} {n}" for cls, n in sorted(self.by_class.items())]
        if self.matches:
            rules = Counter(m.rule for m in self.matches)
            lines.append("class matching: " + ", ".join(f"{n} {rule}" for rule, n in rules.most_common())
                         + " (each name's match is in manifest.json)")
        if self.collision_from:
            lines.append("collision: " + ", ".join(f"{n} {k}" for k, n in sorted(self.collision_from.items())))
        if self.warnings:
            lines.append(f"warnings: {len(self.warnings)} (each in manifest.json)")
            lines += [f"  {w}" for w in self.warnings[:5]] + (["  ..."] if len(self.warnings) > 5 else [])
        if self.skipped:
            lines.append("skipped because:")
            for kind, n in self.reasons().most_common():
                examples = [f for f, k in zip((f for f, _ in self.skipped), self.skip_kinds, strict=True) if k == kind][:3]
                more = ", ..." if n > len(examples) else ""
                lines.append(f"  {n:>4} x {kind} (e.g. {', '.join(examples)}{more})")
        return "\n".join(lines)


def reject_kind(reason: str) -> str:
    """The kind of a one-line rejection ("a.obj: 12,000 faces, more than ..." -> "faces, more than the limit of")."""
    text = reason.split(": ", 1)[-1]
    text = text.split(" (")[0]
    return " ".join(w for w in text.split() if not any(ch.isdigit() for ch in w)) or text


def detect_layout(src: Path) -> str:
    if any(src.glob("*/*/models/model_normalized.obj")):
        return "shapenet"
    if any(src.glob("*/train/*.off")) or any(src.glob("*/test/*.off")):
        return "modelnet"
    return "folders"


def _mesh_files(src: Path) -> list[Path]:
    return sorted(p for p in src.rglob("*") if p.suffix.lower() in SUPPORTED_SUFFIXES and p.is_file())


def shown_name(name: str) -> str:
    """A file name as the user can read it (and JSON / a terminal can hold): bytes that are not UTF-8
    shown as \\xNN escapes, control characters escaped."""
    text = os.fsencode(name).decode("utf-8", errors="backslashreplace")
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def name_problem(name: str) -> str | None:
    """Why a file name cannot go into a library (None if it can): not UTF-8, or a control character."""
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return "file name is not valid UTF-8"
    if any(not ch.isprintable() for ch in name):
        return "file name has control characters"
    return None


def discover(src: Path, layout: str, manifest: Path | None = None, allow_outside: bool = False) -> list[Candidate]:
    """Every visual mesh file of SRC with the class label its layout gives it (collision pieces excluded).

    A manifest may name only files under SRC (after following symlinks) unless `allow_outside`; the
    others come back refused."""
    if manifest is not None:
        return _from_manifest(src, manifest, allow_outside)
    if layout == "auto":
        layout = detect_layout(src)
    if layout == "shapenet":
        files = sorted(src.glob("*/*/models/model_normalized.obj"))
        return [Candidate(p, p.parents[2].name, str(p.parents[1].relative_to(src))) for p in files]
    if layout == "modelnet":
        files = sorted(src.glob("*/*/*.off"))
        return [Candidate(p, p.parents[1].name, str(p.relative_to(src))) for p in files]
    if layout == "folders":
        out = []
        for p in _mesh_files(src):
            if is_collision_piece(p):
                continue
            parts = p.relative_to(src).parts
            # one object = a top folder and a file stem: textured.obj / .stl, google_16k/ and tsdf/textured.obj
            # are versions of one object; a class folder's a.obj and b.obj are two objects
            key = f"{parts[0]}/{p.stem.lower()}" if len(parts) > 1 else str(p.relative_to(src))
            out.append(Candidate(p, parts[0] if len(parts) > 1 else None, key))
        return out
    raise ConfigError(f"unknown layout {layout!r}; known: auto, shapenet, modelnet, folders (or give a manifest)")


def _from_manifest(src: Path, manifest: Path, allow_outside: bool = False) -> list[Candidate]:
    try:
        text = manifest.read_text()
    except OSError as exc:
        raise ConfigError(f"{manifest}: cannot read manifest ({exc.strerror})") from exc
    if manifest.suffix.lower() == ".csv":
        rows = list(csv.DictReader(text.splitlines()))
        if rows and not {"path", "class"} <= set(rows[0]):
            raise ConfigError(f"{manifest}: CSV manifest needs the columns path,class; has {', '.join(rows[0])}")
    else:
        try:
            rows = yaml.safe_load(text) or []
        except yaml.YAMLError as exc:
            raise ConfigError(f"{manifest}: not valid YAML ({exc})") from exc
        if not isinstance(rows, list) or not all(isinstance(r, dict) and {"path", "class"} <= set(r) for r in rows):
            raise ConfigError(f"{manifest}: YAML manifest must be a list of {{path: ..., class: ...}} entries")
    root = src.resolve()
    out = []
    for r in rows:
        given = str(r["path"])
        path = (src / given).resolve()
        refused = None
        if not allow_outside and not path.is_relative_to(root):
            refused = ("outside SRC", f"{shown_name(given)}: the manifest names a file outside {src} (refused; "
                       "pass --allow-outside to import it)")
        out.append(Candidate(path, str(r["class"]), given, str(r["license"]) if r.get("license") else None, refused))
    return out


def load_name_map(path: Path | None) -> dict[str, str | None]:
    """User name -> TO-Scene class, "otherprop" (a distractor) or None (skip), keys normalised."""
    if path is None:
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read name map ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a name map is a YAML mapping name -> TO-Scene class, otherprop (a distractor) or skip")
    out: dict[str, str | None] = {}
    for key, target in data.items():
        target_key = normalise_name(str(target))
        if target_key == "skip":
            out[normalise_name(str(key))] = None
        elif target_key in (DISTRACTOR_NAME, "distractor"):
            out[normalise_name(str(key))] = DISTRACTOR_NAME
        else:
            try:
                out[normalise_name(str(key))] = tabletop_class(str(target)).name
            except KeyError:
                raise ConfigError(f"{path}: {key!r} maps to {target!r}, which is not a TO-Scene class, "
                                  f"{DISTRACTOR_NAME} or skip") from None
    return out


def resolve_class(label: str | None, layout: str, name_map: dict[str, str | None]) -> ClassMatch:
    """How a location label maps to a class: the dataset tables of ShapeNet/ModelNet, then the matcher."""
    if label is None:
        return ClassMatch("", None, "none")
    key = normalise_name(label)
    if key not in name_map:
        if layout == "shapenet" and label in SHAPENET_SYNSETS:
            return ClassMatch(label, SHAPENET_SYNSETS[label], "shapenet synset")
        if layout == "modelnet" and key in MODELNET_NAMES:
            return ClassMatch(label, MODELNET_NAMES[key], "modelnet name")
    return match_class(label, name_map)


def _settings_for(layout: str, base: ImportSettings) -> ImportSettings:
    """ShapeNet is y-up and unit-normalised, ModelNet has arbitrary units: both need rescaling."""
    if layout == "shapenet":
        return ImportSettings(units="m", up="y", rescale_to_prior=True, max_faces=base.max_faces, fill_holes=base.fill_holes)
    if layout == "modelnet":
        return ImportSettings(units="m", up=base.up, rescale_to_prior=True, max_faces=base.max_faces, fill_holes=base.fill_holes)
    return base


def named_collision_files(folders: set[Path]) -> set[Path]:
    """Resolved paths of every mesh an MJCF/URDF in `folders` names as collision geometry."""
    return {f.resolve() for folder in folders for phys in physics_files(folder) for f in phys.collision_files}


_NAME_RANK = ("textured", "model", "visual", "mesh", "nontextured")
_FORMAT_RANK = (".obj", ".glb", ".gltf", ".ply", ".off", ".stl")


def _rank(c: Candidate) -> tuple:
    stem = c.path.stem.lower()
    name = next((i for i, n in enumerate(_NAME_RANK) if stem == n or stem.startswith(n)), len(_NAME_RANK))
    return (len(c.path.parts), name, _FORMAT_RANK.index(c.path.suffix.lower()), str(c.path))


def one_mesh_per_object(candidates: list[Candidate]) -> tuple[list[Candidate], list[tuple[Candidate, Candidate]]]:
    """Keep one visual mesh per object (the best by `_rank`: shallowest, `textured`/`model` first, OBJ/GLB
    before STL); returns (kept, [(dropped, kept instead)])."""
    groups: dict[str, list[Candidate]] = defaultdict(list)
    for c in candidates:
        groups[c.object_key or str(c.path)].append(c)
    kept, dropped = [], []
    for group in groups.values():
        best = min(group, key=_rank)
        kept.append(best)
        dropped += [(c, best) for c in group if c is not best]
    kept.sort(key=lambda c: str(c.path))
    return kept, dropped


def import_library(
    src: str | Path,
    out: str | Path,
    layout: str = "auto",
    manifest: str | Path | None = None,
    name_map: str | Path | None = None,
    settings: ImportSettings | None = None,
    collision: str | None = "fast",
    progress: str | bool | None = None,
    unmatched: str | None = None,
    license: str | None = None,
    allow_outside: bool = False,
) -> LibrarySummary:
    """Import every usable mesh of SRC into the library OUT; unusable files are skipped with a reason.

    unmatched: "distractor" (objects whose name matches no class become "otherprop" distractors) or "skip";
        default: distractor for object folders and manifests, skip for ShapeNet and ModelNet (whose
        categories are mostly furniture, vehicles, ... that do not stand on tables).
    license: the licence of every asset (default: a manifest's `license` column, a LICENSE file of the
    object folder or SRC, else "unknown").
    allow_outside: let a manifest name files outside SRC (refused by default).
    A file name that is not UTF-8 is skipped with its reason; the manifest of what was imported is written
    even when an unexpected error stops the import (no orphaned assets).
    progress: a `toolkit.progress` mode (None = "auto": a bar on a terminal, plain lines otherwise).
    """
    from toolkit.progress import progress as progress_bar

    src, out = Path(src), Path(out)
    if not src.is_dir():
        raise ToolkitError(f"{src}: not a folder")
    resolved_layout = detect_layout(src) if layout == "auto" and manifest is None else layout
    if unmatched is None:
        unmatched = "skip" if resolved_layout in ("shapenet", "modelnet") else "distractor"
    if unmatched not in ("distractor", "skip"):
        raise ConfigError(f"unmatched must be distractor or skip, got {unmatched!r}")
    candidates = discover(src, resolved_layout, Path(manifest) if manifest else None, allow_outside)
    names = load_name_map(Path(name_map) if name_map else None)
    import_settings = _settings_for(resolved_layout, settings or ImportSettings())
    writer = LibraryWriter(out, src, resolved_layout, collision)
    summary = LibrarySummary()
    if manifest is None and resolved_layout == "folders":
        named = named_collision_files({c.path.parent for c in candidates})
        candidates = [c for c in candidates if c.path.resolve() not in named]  # an MJCF/URDF says: collision
        candidates, dropped = one_mesh_per_object(candidates)
        for c, kept in dropped:
            shown = shown_name(writer.rel(c.path))
            summary.skip(shown, "another visual mesh of the same object",
                         f"{shown}: another visual mesh of object {shown_name(c.object_key)} (kept {shown_name(kept.path.name)})")
    try:
        for cand in progress_bar(candidates, desc="assets", unit="mesh", mode="auto" if progress is None else progress):
            rel = writer.rel(cand.path)
            if cand.refused is not None:
                summary.skip(shown_name(cand.object_key or rel), *cand.refused)
                continue
            problem = name_problem(rel)
            if problem is not None:
                summary.skip(shown_name(rel), problem, f"{shown_name(rel)}: {problem} (skipped)")
                continue
            match = resolve_class(cand.label, resolved_layout, names)
            cls_name = match.cls
            if cls_name is None and match.rule == "none" and unmatched == "distractor" and cand.label is not None:
                match = ClassMatch(match.name, DISTRACTOR_NAME, "unmatched -> distractor")
                cls_name = DISTRACTOR_NAME
            if cand.label is not None:
                summary.matches.append(match)
            if cls_name is None:
                why = "skipped by the name map" if match.rule == "map" else "name matches no TO-Scene class"
                summary.skip(rel, why, f"{rel}: {why} ({cand.label!r})")
                continue
            try:
                record = writer.add(cand.path, cls_name, match, import_settings, license or cand.license)
            except MeshRejected as exc:
                summary.skip(rel, reject_kind(str(exc)), str(exc))
                continue
            except ToolkitError as exc:  # e.g. units="auto" for a distractor without a size prior
                summary.skip(rel, "cannot be imported", f"{rel}: {exc}")
                continue
            summary.imported += 1
            summary.by_class[cls_name] += 1
            summary.collision_from[record["collision"]] += 1
            summary.warnings += record.get("warnings", [])
    finally:  # what was imported is listed even if an unexpected error stops the import
        writer.finish([{"source": s, "reason": r} for s, r in summary.skipped])
    return summary
