"""`tabletop assets warm`: fill the on-disk caches a run reads, ahead of the run.

A run's first scenes pay for work that is cached by mesh content for every later scene and run:
the convex splits of procedural meshes and CoACD decompositions (`$TABLETOP_CACHE/coacd`), resting
poses (`rest_poses/`) and imported YCB meshes (`ycb_assets/`). `warm_caches(cfg)` does that work for
every mesh the run's sources can draw under its settings (`scene.sources`, `scene.classes`,
`scene.class_weights`, the procedural pool of `scene.asset_pool_seed` x `scene.asset_variants`, and
`physics.collision`), so that the first scenes of the run are as fast as the rest.

Per mesh: load it (a YCB import or a procedural mesh with its convex split), its resting poses (when
`scene.upright_share` < 1, as composition asks for them), and its collision parts as settling makes
them (`scene_gen.scenes.settle.collision_hulls`, CoACD where the setting needs it). What was already
cached is read, not computed, so a second warm does no work and says so.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from toolkit.contracts import MeshAsset

#: Cache folders under the cache root, as people call them.
CACHE_FOLDERS = {"coacd": "convex splits and CoACD decompositions", "rest_poses": "resting poses",
                 "ycb_assets": "imported YCB meshes"}


@dataclass(frozen=True)
class WarmItem:
    """One mesh to warm: a label for people ("procedural/mug #3", "ycb/025_mug", "LIB/mug_2") and its loader."""

    label: str
    load: Callable[[], MeshAsset]


@dataclass(frozen=True)
class WarmReport:
    """What a warm did. new_entries: cache folder name -> files it added; coacd_seconds: CoACD time spent
    (cache misses); seconds: wall time; notes: sources with nothing to warm and why."""

    assets: int
    sources: tuple[str, ...]
    cache_root: Path
    new_entries: dict[str, int] = field(default_factory=dict)
    coacd_seconds: float = 0.0
    seconds: float = 0.0
    notes: tuple[str, ...] = ()

    @property
    def did_work(self) -> bool:
        return any(self.new_entries.values())

    def lines(self) -> list[str]:
        head = f"warm: {self.assets} meshes of {', '.join(self.sources)} in {self.seconds:.1f} s, cache {self.cache_root}"
        out = [head]
        if self.did_work:
            out += [f"  added {n} {CACHE_FOLDERS.get(k, k)} ({k}/)" for k, n in sorted(self.new_entries.items()) if n]
            if self.coacd_seconds > 0:
                out.append(f"  CoACD: {self.coacd_seconds:.1f} s (a run with these settings no longer pays it)")
        else:
            out.append("  nothing to do: the cache (or the tables shipped with the package) already holds everything "
                       "these meshes need")
        out += [f"  note: {n}" for n in self.notes]
        return out


def warm_items(cfg) -> tuple[list[WarmItem], list[str], list[str]]:
    """(meshes to warm, source names, notes) for a GenerateConfig: every mesh its sources can draw under
    `scene.classes` and `scene.class_weights` (classes with weight 0 are never drawn)."""
    from scene_gen.assets.sources import LibrarySource, ProceduralSource, YcbSource, read_library

    items: list[WarmItem] = []
    names, notes = [], []
    for offer in cfg.scene.offers():
        source, classes = offer.source, set(offer.classes)
        names.append(source.name)
        if isinstance(source, ProceduralSource):
            if source.variants == 0:
                notes.append("procedural: scene.asset_variants = 0 draws a fresh mesh per object; nothing of it can be "
                             "cached ahead")
                continue
            items += [WarmItem(f"procedural/{c} #{k}", _pool_loader(source.pool_seed, c, k))
                      for c in sorted(classes) for k in range(source.variants)]
        elif isinstance(source, YcbSource):
            items += [WarmItem(f"ycb/{n}", _ycb_loader(n)) for n in _ycb_names(classes)]
        elif isinstance(source, LibrarySource):
            items += [WarmItem(f"{source.name}/{r.name}", _file_loader(r.path))
                      for r in read_library(source.root) if r.class_name in classes]
        else:  # pragma: no cover - a source kind added without a warm rule
            notes.append(f"{source.name}: this kind of source has no warm rule; skipped")
    return items, names, notes


def _pool_loader(pool_seed: int, class_name: str, variant: int) -> Callable[[], MeshAsset]:
    def load() -> MeshAsset:
        from scene_gen.assets.pool import pool_asset

        return pool_asset(pool_seed, class_name, variant)

    return load


def _ycb_names(classes: set[str]) -> list[str]:
    """The YCB objects a YcbSource offers under `classes` (its class mapping: distractors are "otherprop")."""
    from scene_gen.assets.class_match import DISTRACTOR_NAME
    from scene_gen.assets.ycb import ycb_class_id, ycb_object_names
    from toolkit.taxonomy import tabletop_class

    out = []
    for n in ycb_object_names():
        cid = ycb_class_id(n)
        if (DISTRACTOR_NAME if cid == 40 else tabletop_class(cid).name) in classes:
            out.append(n)
    return out


def _ycb_loader(name: str) -> Callable[[], MeshAsset]:
    def load() -> MeshAsset:
        from scene_gen.assets.ycb_assets import ycb_asset

        return ycb_asset(name)

    return load


def _file_loader(path: Path) -> Callable[[], MeshAsset]:
    def load() -> MeshAsset:
        from toolkit.contracts import load as load_contract

        return load_contract(MeshAsset, path)

    return load


def _cache_files(root: Path) -> set[Path]:
    return set(root.rglob("*.npz")) if root.is_dir() else set()


def warm_caches(cfg, progress_mode: str | bool | None = "auto") -> WarmReport:
    """Fill the caches for every mesh of `cfg`'s sources (see the module docstring); a WarmReport."""
    from scene_gen.assets.collision import coacd_seconds, default_cache_dir
    from scene_gen.scenes.build import settle_settings_of
    from scene_gen.scenes.layout import cached_stable_rest_poses
    from scene_gen.scenes.settle import collision_hulls
    from toolkit.progress import progress

    t0, c0 = time.perf_counter(), coacd_seconds()
    root = default_cache_dir().parent
    before = _cache_files(root)
    items, names, notes = warm_items(cfg)
    settings = settle_settings_of(cfg.physics)
    for item in progress(items, desc="warm", unit="mesh", mode=progress_mode):
        asset = item.load()
        if cfg.scene.upright_share < 1.0:
            cached_stable_rest_poses(asset)
        if cfg.physics.settle:
            collision_hulls(asset, settings)
    added: dict[str, int] = {}
    for p in _cache_files(root) - before:
        top = p.relative_to(root).parts[0]
        added[top] = added.get(top, 0) + 1
    return WarmReport(assets=len(items), sources=tuple(names), cache_root=root, new_entries=added,
                      coacd_seconds=coacd_seconds() - c0, seconds=time.perf_counter() - t0, notes=tuple(notes))
