"""Asset libraries from folders of mesh files: discovery, class assignment, import, manifest.

Where the class comes from, by `layout`:
    manifest   a CSV (columns `path,class`) or YAML (list of {path, class}) file, paths relative to SRC
    shapenet   SRC/<synset>/<model id>/models/model_normalized.obj (y-up, unit-normalised: rescaled)
    modelnet   SRC/<class>/<split>/<name>.off (z-up, arbitrary units: rescaled)
    folders    SRC/<class>/<any name>.<ext>
    auto       the first of shapenet / modelnet / folders that the folder looks like
Class names map through a name-to-class table. The built-in tables cover ShapeNet synsets and
ModelNet40 names, and `name_map` (YAML: name -> TO-Scene class or "skip") extends them. Names match
loosely ("Remote Control" = "remote_control").

A library written by `import_library`:
    LIB/manifest.json                       assets and skipped files (with reasons)
    LIB/assets/<class>/<asset>.npz          MeshAsset contracts (toolkit.contracts.load)
    LIB/collision/                          the CoACD cache of these assets
"""

from __future__ import annotations

import csv
import hashlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from scene_gen.assets.collision import DecompositionCache, preset
from scene_gen.assets.importing import SUPPORTED_SUFFIXES, ImportSettings, MeshRejected, import_mesh
from scene_gen.assets.physics import class_physics, physical_properties
from toolkit.contracts import save
from toolkit.errors import ConfigError, ToolkitError
from toolkit.io import ensure_writable_dir, write_json_atomic
from toolkit.taxonomy import OTHERPROP_ID, normalise_name, tabletop_class

#: Class name of distractors: objects of no tabletop class, labelled NYU40 40 "otherprop".
DISTRACTOR_NAME = "otherprop"

LIBRARY_FORMAT = "tabletop.asset_library"
LIBRARY_VERSION = 1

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
    """A file found in SRC and the class name its location gave it (None: unknown)."""

    path: Path
    label: str | None


@dataclass
class LibrarySummary:
    imported: int = 0
    skipped: list[tuple[str, str]] = field(default_factory=list)
    by_class: Counter = field(default_factory=Counter)

    def reasons(self) -> Counter:
        """How many files were skipped for each kind of reason (the text before the first colon or number)."""
        kinds = Counter()
        for _, reason in self.skipped:
            text = reason.split(": ", 1)[-1]
            kinds[text.split(" (")[0].rstrip("0123456789,. ")] += 1
        return kinds

    def table(self) -> str:
        lines = [f"imported {self.imported}, skipped {len(self.skipped)}"]
        lines += [f"  {cls:<16} {n}" for cls, n in sorted(self.by_class.items())]
        if self.skipped:
            lines.append("skipped because:")
            lines += [f"  {n:>4} x {why}" for why, n in self.reasons().most_common()]
        return "\n".join(lines)


def detect_layout(src: Path) -> str:
    if any(src.glob("*/*/models/model_normalized.obj")):
        return "shapenet"
    if any(src.glob("*/train/*.off")) or any(src.glob("*/test/*.off")):
        return "modelnet"
    return "folders"


def discover(src: Path, layout: str, manifest: Path | None = None) -> list[Candidate]:
    """Every mesh file of SRC with the class label its layout gives it."""
    if manifest is not None:
        return _from_manifest(src, manifest)
    if layout == "auto":
        layout = detect_layout(src)
    if layout == "shapenet":
        files = sorted(src.glob("*/*/models/model_normalized.obj"))
        return [Candidate(p, p.parents[2].name) for p in files]
    if layout == "modelnet":
        files = sorted(src.glob("*/*/*.off"))
        return [Candidate(p, p.parents[1].name) for p in files]
    if layout == "folders":
        files = sorted(p for p in src.rglob("*") if p.suffix.lower() in SUPPORTED_SUFFIXES and p.is_file())
        return [Candidate(p, p.relative_to(src).parts[0] if len(p.relative_to(src).parts) > 1 else None) for p in files]
    raise ConfigError(f"unknown layout {layout!r}; known: auto, shapenet, modelnet, folders (or give a manifest)")


def _from_manifest(src: Path, manifest: Path) -> list[Candidate]:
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
    return [Candidate((src / str(r["path"])).resolve(), str(r["class"])) for r in rows]


def load_name_map(path: Path | None) -> dict[str, str | None]:
    """User name -> TO-Scene class (None = skip), keys normalised; ConfigError for unknown targets."""
    if path is None:
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read name map ({exc})") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a name map is a YAML mapping name -> TO-Scene class (or skip)")
    out: dict[str, str | None] = {}
    for key, target in data.items():
        if str(target).lower() == "skip":
            out[normalise_name(str(key))] = None
            continue
        try:
            out[normalise_name(str(key))] = tabletop_class(str(target)).name
        except KeyError as exc:
            raise ConfigError(f"{path}: {key!r} maps to {target!r}, which is not a TO-Scene class") from exc
    return out


def resolve_class(label: str | None, layout: str, name_map: dict[str, str | None]) -> str | None:
    """TO-Scene class name for a location label, or None when it is not a tabletop class."""
    if label is None:
        return None
    key = normalise_name(label)
    if key in (DISTRACTOR_NAME, "distractor"):
        return DISTRACTOR_NAME
    if key in name_map:
        return name_map[key]
    if layout == "shapenet" and label in SHAPENET_SYNSETS:
        return SHAPENET_SYNSETS[label]
    if layout == "modelnet" and key in MODELNET_NAMES:
        return MODELNET_NAMES[key]
    try:
        return tabletop_class(key).name
    except KeyError:
        return None


def _settings_for(layout: str, base: ImportSettings) -> ImportSettings:
    """ShapeNet is y-up and unit-normalised, ModelNet has arbitrary units: both need rescaling."""
    if layout == "shapenet":
        return ImportSettings(units="m", up="y", rescale_to_prior=True, max_faces=base.max_faces, fill_holes=base.fill_holes)
    if layout == "modelnet":
        return ImportSettings(units="m", up=base.up, rescale_to_prior=True, max_faces=base.max_faces, fill_holes=base.fill_holes)
    return base


def import_library(
    src: str | Path,
    out: str | Path,
    layout: str = "auto",
    manifest: str | Path | None = None,
    name_map: str | Path | None = None,
    settings: ImportSettings | None = None,
    collision: str | None = "fast",
    progress: bool | None = None,
) -> LibrarySummary:
    """Import every usable mesh of SRC into the library OUT; unusable files are skipped with a reason."""
    from tqdm import tqdm

    src, out = Path(src), Path(out)
    if not src.is_dir():
        raise ToolkitError(f"{src}: not a folder")
    ensure_writable_dir(out)
    resolved_layout = detect_layout(src) if layout == "auto" and manifest is None else layout
    candidates = discover(src, resolved_layout, Path(manifest) if manifest else None)
    names = load_name_map(Path(name_map) if name_map else None)
    import_settings = _settings_for(resolved_layout, settings or ImportSettings())
    cache = DecompositionCache(out / "collision") if collision else None
    decomposition = preset(collision) if collision else None
    summary = LibrarySummary()
    records = []
    for cand in tqdm(candidates, desc="assets", unit="mesh", disable=(not progress) if progress is not None else None):
        rel = str(cand.path.relative_to(src)) if cand.path.is_relative_to(src) else str(cand.path)
        cls_name = resolve_class(cand.label, resolved_layout, names)
        if cls_name is None:
            summary.skipped.append((rel, f"{rel}: class {cand.label!r} is not a TO-Scene tabletop class"))
            continue
        if cls_name == DISTRACTOR_NAME:
            class_id, prior = OTHERPROP_ID, None
        else:
            cls = tabletop_class(cls_name)
            class_id, prior = cls.id, cls.mean_size
        stem = hashlib.sha256(rel.encode()).hexdigest()[:10]
        asset_name = f"{cls_name}/{cand.path.stem}-{stem}"
        try:
            asset, report = import_mesh(cand.path, class_id, asset_name, import_settings, prior=prior)
        except MeshRejected as exc:
            summary.skipped.append((rel, str(exc)))
            continue
        except ToolkitError as exc:  # e.g. units="auto" for a distractor without a size prior
            summary.skipped.append((rel, f"{rel}: {exc}"))
            continue
        density, friction = class_physics(cls_name)
        record = {
            "name": asset_name, "class_id": class_id, "class_name": cls_name, "source": rel,
            "file": f"assets/{cls_name}/{cand.path.stem}-{stem}.npz",
            "extents": [float(x) for x in asset.extents], "faces": report.faces, "scale": report.scale,
            "watertight": report.watertight, "repairs": list(report.repaired), "friction": friction,
            "mass": None, "collision_hulls": None,
        }
        if report.watertight:
            props = physical_properties(asset.vertices, asset.faces, density, friction)
            record["mass"] = props.mass
        if cache is not None and decomposition is not None:
            record["collision_hulls"] = len(cache.decompose(asset.vertices, asset.faces, decomposition))
        path = out / record["file"]
        path.parent.mkdir(parents=True, exist_ok=True)
        save(asset, path)
        records.append(record)
        summary.imported += 1
        summary.by_class[cls_name] += 1
    write_json_atomic(out / "manifest.json", {
        "format": LIBRARY_FORMAT, "version": LIBRARY_VERSION, "layout": resolved_layout,
        "collision_preset": collision, "assets": records,
        "skipped": [{"source": s, "reason": r} for s, r in summary.skipped],
    })
    return summary
