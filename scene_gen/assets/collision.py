"""Collision geometry: approximate convex decomposition with CoACD, cached on disk.

A decomposition costs seconds (CoACD on a 2k-face mug: about 14 s at default settings), so results
are cached by mesh content and settings. The cache key is the SHA-256 of the vertices (float64),
faces (int64) and the settings, so an edited mesh or a different preset never hits a stale entry.
Entries are written atomically (temporary file, then rename) under an exclusive file lock, so two
processes decomposing the same mesh at once compute it once and leave one valid entry.

Cache location: `$TABLETOP_CACHE/coacd` if set, else `~/.cache/tabletop-toolkit/coacd`.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import time
import warnings
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from scene_gen.assets.memo import ContentMemo, mesh_key, read_only
from toolkit.errors import ConfigError, FormatError, ToolkitError
from toolkit.io import npz_bytes, write_npz_atomic

CACHE_FORMAT = 1


@dataclass(frozen=True)
class DecompositionSettings:
    """CoACD parameters (see CoACD's documentation). `threshold` is the concavity bound (lower = finer)."""

    threshold: float = 0.05
    max_convex_hull: int = -1
    preprocess_resolution: int = 50
    resolution: int = 2000
    mcts_nodes: int = 20
    mcts_iterations: int = 150
    mcts_max_depth: int = 3
    max_ch_vertex: int = 256
    seed: int = 0

    def digest(self) -> str:
        text = json.dumps({"format": CACHE_FORMAT, **asdict(self)}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: Quality presets: `fast` for previews and tests, `default` for datasets, `fine` for grasping.
PRESETS: dict[str, DecompositionSettings] = {
    "fast": DecompositionSettings(threshold=0.1, preprocess_resolution=30, resolution=500, mcts_nodes=10,
                                  mcts_iterations=40, mcts_max_depth=2, max_convex_hull=16),
    "default": DecompositionSettings(threshold=0.05, preprocess_resolution=40, resolution=1000, mcts_nodes=15,
                                     mcts_iterations=80, mcts_max_depth=2, max_convex_hull=32),
    "fine": DecompositionSettings(threshold=0.03),
}


def preset(name: str) -> DecompositionSettings:
    try:
        return PRESETS[name]
    except KeyError:
        raise ConfigError(f"unknown decomposition preset {name!r}; known: {', '.join(PRESETS)}") from None


@dataclass(frozen=True, eq=False)
class ConvexDecomposition:
    """Convex parts of a mesh, in the mesh's own frame.

    Attributes:
        hulls: tuple of (vertices (V_i, 3) float64, faces (F_i, 3) int32) per convex part.
        mesh_digest: content hash of the decomposed mesh.
        settings: the CoACD settings used.
        seconds: time CoACD took when the entry was made (0 for entries read from the cache).
        from_cache: whether this came from the cache.
    """

    hulls: tuple[tuple[np.ndarray, np.ndarray], ...]
    mesh_digest: str
    settings: DecompositionSettings
    seconds: float = 0.0
    from_cache: bool = False

    def __len__(self) -> int:
        return len(self.hulls)


def mesh_digest(vertices: np.ndarray, faces: np.ndarray) -> str:
    h = hashlib.sha256()
    v = np.ascontiguousarray(vertices, np.float64)
    f = np.ascontiguousarray(faces, np.int64)
    h.update(str(v.shape).encode() + v.tobytes())
    h.update(str(f.shape).encode() + f.tobytes())
    return h.hexdigest()


def default_cache_dir() -> Path:
    root = os.environ.get("TABLETOP_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "tabletop-toolkit"
    return base / "coacd"


class DecompositionFailed(ToolkitError):
    """CoACD could not decompose a mesh (it crashed or gave nothing)."""


def run_coacd(vertices: np.ndarray, faces: np.ndarray, settings: DecompositionSettings,
              timeout: float = 600.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """CoACD on one mesh, uncached, in a child process (CoACD aborts its process on some meshes).

    Raises DecompositionFailed when the child dies or times out. Convex parts as (vertices, faces).
    """
    import subprocess
    import sys

    payload = npz_bytes({
        "vertices": np.asarray(vertices, np.float64), "faces": np.asarray(faces, np.int32),
        "settings": np.frombuffer(json.dumps(asdict(settings), sort_keys=True).encode(), np.uint8),
    })
    try:
        res = subprocess.run([sys.executable, "-m", "scene_gen.assets.coacd_worker"], input=payload,
                             capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise DecompositionFailed(f"CoACD did not finish within {timeout:.0f} s") from exc
    if res.returncode != 0:
        why = (res.stderr.decode(errors="replace").strip().splitlines() or [f"exit status {res.returncode}"])[-1]
        raise DecompositionFailed(f"CoACD failed ({why[:200]})")
    with np.load(io.BytesIO(res.stdout), allow_pickle=False) as z:
        verts, fcs, vc, fc = z["vertices"], z["faces"], z["vertex_counts"], z["face_counts"]
    hulls, v0, f0 = [], 0, 0
    for nv, nf in zip(vc.tolist(), fc.tolist(), strict=True):
        hulls.append((verts[v0:v0 + nv], fcs[f0:f0 + nf]))
        v0, f0 = v0 + nv, f0 + nf
    if not hulls:
        raise DecompositionFailed("CoACD returned no convex parts")
    return hulls


_HULLS = ContentMemo(1024)

#: Seconds this process has spent in CoACD (cache misses of `DecompositionCache.decompose`, including the
#: wait for another process computing the same entry), so runs can report CoACD as its own stage.
_COACD_SECONDS = [0.0]


def coacd_seconds() -> float:
    """Seconds this process has spent in CoACD decompositions so far (monotonic; take differences)."""
    return _COACD_SECONDS[0]


def convex_hull_parts(vertices: np.ndarray, faces: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The mesh's single convex hull, as a one-part decomposition (read-only arrays, memoised by content)."""

    def compute() -> tuple[np.ndarray, np.ndarray]:
        import trimesh

        hull = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces), process=False).convex_hull
        v, f = np.array(hull.vertices, np.float64), np.array(hull.faces, np.int32)
        read_only(v, f)
        return v, f

    return [_HULLS.get(mesh_key(vertices, faces), compute)]


def run_coacd_in_process(vertices: np.ndarray, faces: np.ndarray, settings: DecompositionSettings) -> list[tuple[np.ndarray, np.ndarray]]:
    """CoACD on one mesh in this process (see `run_coacd` for the isolated, safe entry point)."""
    import coacd

    coacd.set_log_level("error")
    mesh = coacd.Mesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int32))
    parts = coacd.run_coacd(
        mesh,
        threshold=settings.threshold,
        max_convex_hull=settings.max_convex_hull,
        preprocess_resolution=settings.preprocess_resolution,
        resolution=settings.resolution,
        mcts_nodes=settings.mcts_nodes,
        mcts_iterations=settings.mcts_iterations,
        mcts_max_depth=settings.mcts_max_depth,
        max_ch_vertex=settings.max_ch_vertex,
        seed=settings.seed,
    )
    return [(np.asarray(v, np.float64), np.asarray(f, np.int32)) for v, f in parts]


class DecompositionCache:
    """Content-addressed, process-safe cache of convex decompositions."""

    def __init__(self, root: str | os.PathLike[str] | None = None) -> None:
        self.root = Path(root) if root is not None else default_cache_dir()

    def path_for(self, digest: str, settings: DecompositionSettings) -> Path:
        return self.root / digest[:2] / f"{digest}-{settings.digest()}.npz"

    def get(self, vertices: np.ndarray, faces: np.ndarray, settings: DecompositionSettings) -> ConvexDecomposition | None:
        digest = mesh_digest(vertices, faces)
        return self._read(self.path_for(digest, settings), digest, settings)

    def decompose(self, vertices: np.ndarray, faces: np.ndarray, settings: DecompositionSettings) -> ConvexDecomposition:
        """The cached CoACD decomposition, computing (once, across processes) and storing it on a miss."""

        def coacd(v: np.ndarray, f: np.ndarray):
            try:
                return run_coacd(v, f, settings), ""
            except DecompositionFailed as exc:
                # cached too, so a mesh that crashes CoACD is not retried by every scene that uses it
                note = f"convex hull fallback: {exc}"
                warnings.warn(f"{note} (mesh {mesh_digest(v, f)[:12]})", stacklevel=4)
                return convex_hull_parts(v, f), note

        return self._cached(vertices, faces, settings, coacd, charge=_COACD_SECONDS)

    def cached(self, vertices: np.ndarray, faces: np.ndarray, settings, compute) -> ConvexDecomposition:
        """Like `decompose`, for any decomposition `compute(vertices, faces) -> [(verts, faces), ...]`
        whose `settings` (a dataclass with `digest()`, e.g. convex_split.SplitSettings) name its method."""
        return self._cached(vertices, faces, settings, lambda v, f: (compute(v, f), ""))

    def _cached(self, vertices: np.ndarray, faces: np.ndarray, settings, compute,
                charge: list[float] | None = None) -> ConvexDecomposition:
        """The entry for (mesh, settings), or `compute(v, f) -> (hulls, note)` run under an exclusive lock
        (so two processes compute it once) and stored atomically. On a miss, the seconds from taking the
        lock to the stored entry are added to `charge[0]`."""
        digest = mesh_digest(vertices, faces)
        path = self.path_for(digest, settings)
        hit = self._read(path, digest, settings)
        if hit is not None:
            return hit
        from scene_gen.assets.pool_cache import shipped_split

        shipped = shipped_split(digest, settings.digest())  # the default pool's, shipped with the package
        if shipped is not None:
            return ConvexDecomposition(tuple(shipped), digest, settings, from_cache=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        t_wait = time.perf_counter()
        try:
            with _exclusive_lock(path.with_name(path.name + ".lock")):
                hit = self._read(path, digest, settings)  # another process may have finished meanwhile
                if hit is not None:
                    return hit
                t0 = time.perf_counter()
                hulls, note = compute(vertices, faces)
                seconds = time.perf_counter() - t0
                self._write(path, hulls, digest, settings, note)
        finally:
            if charge is not None:
                charge[0] += time.perf_counter() - t_wait
        return ConvexDecomposition(tuple(hulls), digest, settings, seconds=seconds, from_cache=False)

    def _write(self, path: Path, hulls, digest: str, settings: DecompositionSettings, note: str = "") -> None:
        verts = np.concatenate([v for v, _ in hulls]) if hulls else np.zeros((0, 3))
        faces = np.concatenate([f for _, f in hulls]) if hulls else np.zeros((0, 3), np.int32)
        meta = json.dumps({"format": CACHE_FORMAT, "mesh": digest, "settings": asdict(settings), "note": note}, sort_keys=True)
        write_npz_atomic(path, {
            "meta": np.frombuffer(meta.encode(), np.uint8),
            "vertices": verts,
            "faces": faces,
            "vertex_counts": np.array([len(v) for v, _ in hulls], np.int64),
            "face_counts": np.array([len(f) for _, f in hulls], np.int64),
        })

    def _read(self, path: Path, digest: str, settings: DecompositionSettings) -> ConvexDecomposition | None:
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(z["meta"].tobytes().decode())
                verts, faces = z["vertices"], z["faces"]
                vc, fc = z["vertex_counts"], z["face_counts"]
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            raise FormatError(f"{path}: corrupt decomposition cache entry ({exc}); delete it to recompute") from exc
        if meta.get("mesh") != digest or meta.get("format") != CACHE_FORMAT:
            raise FormatError(f"{path}: cache entry does not belong to this mesh; delete it to recompute")
        hulls = []
        v0 = f0 = 0
        for nv, nf in zip(vc.tolist(), fc.tolist(), strict=True):
            hulls.append((verts[v0:v0 + nv], faces[f0:f0 + nf]))
            v0, f0 = v0 + nv, f0 + nf
        return ConvexDecomposition(tuple(hulls), digest, settings, from_cache=True)


@contextlib.contextmanager
def _exclusive_lock(lock_path: Path):
    with open(lock_path, "a+b") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
