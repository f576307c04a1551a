"""What a user types to name one generated scene, resolved the same way by every command.

Accepted forms (`view`, `export`, `grasp plan|validate --scene` all take each of them):

    DIR/idN               DIR a dataset root (`tabletop generate --out DIR`); also DIR/N
    DIR --scene idN       the same, for commands with a `--scene` option (view)
    DIR/sidecar/TO-x/idN  a sidecar folder (holding scene.json and scene.npz)
    .../idN/scene.npz     a sidecar's Scene file (or its scene.json)
    FILE.npz              any saved Scene contract file (no sidecar: no cloud, no cameras)
    DIR/TO-x/split/idN.npz  a TO-Scene cloud of a generated dataset: its sidecar when it has one

`resolve_scene_ref` returns a `SceneRef` naming the files found; it reads no arrays (a zip directory
listing at most), so it is cheap. Errors are FormatError / ConfigError naming the path and what was
expected, with the scene ids that do exist when a dataset root was meant.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

from toolkit.contracts.codec import _META as _CONTRACT_META  # the entry every contract file holds
from toolkit.errors import ConfigError, FormatError

_SCENE_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class SceneRef:
    """The files of one scene.

    Attributes:
        scene_id: "idN" for a generated scene, else the file stem.
        sidecar: the sidecar folder (scene.json + scene.npz), or None.
        scene: the Scene contract file (.npz), or None (a cloud-only reference).
        scene_json: the sidecar's scene.json, or None.
        cloud: the fused TO-Scene cloud (.npz), or None when there is none.
        given: the text the user typed (for messages).
    """

    scene_id: str
    sidecar: Path | None
    scene: Path | None
    scene_json: Path | None
    cloud: Path | None
    given: str

    def require_scene(self, what: str) -> Path:
        """The Scene file, or FormatError saying that `what` needs one (a cloud alone has no meshes)."""
        if self.scene is None:
            raise FormatError(f"{self.given}: a TO-Scene cloud without its sidecar; {what} needs the scene's "
                              "meshes (pass DIR/idN, the sidecar folder or its scene.npz)")
        return self.scene


def normalise_scene_id(text: str) -> str:
    """`3` -> `id3`; any other plain name as given; ConfigError for names with path separators etc."""
    text = text.strip()
    if text.isdigit():
        return f"id{int(text)}"
    if not _SCENE_ID.fullmatch(text):
        raise ConfigError(f"scene {text!r}: expected a scene id like id3 (or 3)")
    return text


def is_sidecar(folder: Path) -> bool:
    """A sidecar folder holds scene.json or scene.npz."""
    return (folder / "scene.json").is_file() or (folder / "scene.npz").is_file()


def scene_ids_under(root: Path) -> list[str]:
    """Scene ids of a dataset root (sidecars and TO-Scene clouds), idN in numeric order first."""
    ids = {p.name for p in root.glob("sidecar/TO-*/*") if is_sidecar(p)}
    ids |= {p.stem for p in root.glob("TO-*/*/*.npz")}

    def key(name: str) -> tuple[int, str]:
        return (int(name[2:]), name) if re.fullmatch(r"id\d+", name) else (1 << 62, name)

    return sorted(ids, key=key)


def listing(ids: list[str], limit: int = 12) -> str:
    """'id0, id1, ... (40 in all)'."""
    if not ids:
        return "none"
    return ", ".join(ids[:limit]) + (f", ... ({len(ids)} in all)" if len(ids) > limit else "")


def is_dataset_root(path: Path) -> bool:
    return path.is_dir() and (any(path.glob("sidecar/TO-*/*/scene.json")) or any(path.glob("TO-*/*/*.npz")))


def _maybe(p: Path) -> Path | None:
    return p if p.is_file() else None


def _cloud_of_sidecar(side: Path) -> Path | None:
    """DIR/sidecar/TO-x/idN -> the cloud: scene.json's files.cloud when given, else DIR/TO-x/<split>/idN.npz."""
    if side.parent.parent.name != "sidecar":
        return None
    root = side.parent.parent.parent
    record = side / "scene.json"
    if record.is_file():
        try:
            rel = (json.loads(record.read_text()).get("files") or {}).get("cloud")
        except (OSError, ValueError, AttributeError):
            rel = None
        if isinstance(rel, str) and (root / rel).is_file():
            return root / rel
    found = sorted(root.glob(f"{side.parent.name}/*/{side.name}.npz"))
    return found[0] if found else None


def _from_sidecar(side: Path, given: str) -> SceneRef:
    return SceneRef(scene_id=side.name, sidecar=side, scene=_maybe(side / "scene.npz"),
                    scene_json=_maybe(side / "scene.json"), cloud=_cloud_of_sidecar(side), given=given)


def _is_contract_file(path: Path) -> bool:
    try:
        with zipfile.ZipFile(path) as z:
            return f"{_CONTRACT_META}.npy" in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def _in_dataset(root: Path, scene_id: str, given: str) -> SceneRef:
    sidecars = sorted({p.parent for p in root.glob(f"sidecar/TO-*/{scene_id}/scene.*")
                       if p.name in ("scene.json", "scene.npz")})
    if len(sidecars) > 1:
        raise ConfigError(f"{given}: scene {scene_id} exists in several variants "
                          f"({', '.join(map(str, sidecars))}); pass the sidecar folder you mean")
    if sidecars:
        return _from_sidecar(sidecars[0], given)
    clouds = sorted(root.glob(f"TO-*/*/{scene_id}.npz"))
    if len(clouds) > 1:
        raise ConfigError(f"{given}: several files hold scene {scene_id} ({', '.join(map(str, clouds))}); pass one")
    if clouds:
        return SceneRef(scene_id, None, None, None, clouds[0], given)
    raise FormatError(f"{given}: no scene {scene_id} in {root} (no sidecar/TO-*/{scene_id}/, no "
                      f"TO-*/*/{scene_id}.npz); scenes there: {listing(scene_ids_under(root))}")


def resolve_scene_ref(ref: str | os.PathLike[str], scene: str | None = None) -> SceneRef:
    """Resolve one of the forms in the module docstring (`scene`: a --scene option, or None)."""
    given = os.fspath(ref)
    path = Path(ref)
    if scene is not None:
        scene_id = normalise_scene_id(scene)
        if is_sidecar(path):
            if path.name != scene_id:
                raise ConfigError(f"--scene {scene} does not match the sidecar folder {path}")
            return _from_sidecar(path, given)
        if not path.is_dir():
            raise ConfigError(f"--scene is for a dataset folder; {path} is "
                              + ("a file" if path.is_file() else "not a folder"))
        return _in_dataset(path, scene_id, f"{given} --scene {scene}")
    if path.is_file():
        if path.name in ("scene.json", "scene.npz") and is_sidecar(path.parent):
            return _from_sidecar(path.parent, given)
        if path.suffix.lower() != ".npz":
            raise FormatError(f"{path}: expected a dataset folder with a scene id (DIR/idN), a sidecar folder, "
                              "a scene.npz or a TO-Scene .npz")
        if _is_contract_file(path):
            return SceneRef(path.stem, None, path, None, None, given)
        # a TO-Scene cloud: DIR/TO-x/<split>/idN.npz -> DIR/sidecar/TO-x/idN when it exists
        side = path.parent.parent.parent / "sidecar" / path.parent.parent.name / path.stem
        if is_sidecar(side):
            found = _from_sidecar(side, given)
            return SceneRef(found.scene_id, side, found.scene, found.scene_json, path, given)
        return SceneRef(path.stem, None, None, None, path, given)
    if path.is_dir():
        if is_sidecar(path):
            return _from_sidecar(path, given)
        ids = scene_ids_under(path)
        if ids:
            raise ConfigError(f"{path} is a dataset folder: name one scene, e.g. {path / ids[0]} "
                              f"(scenes: {listing(ids)})")
        raise FormatError(f"{path}: not a dataset (no sidecar/TO-*/<scene>/scene.json and no TO-*/<split>/*.npz) "
                          "and not a sidecar folder (no scene.json or scene.npz)")
    # DIR/idN: a scene id under a dataset root
    root = path.parent
    if is_dataset_root(root) and _SCENE_ID.fullmatch(path.name):
        return _in_dataset(root, normalise_scene_id(path.name), given)
    why = "no such folder" if not root.exists() else "not a dataset folder"
    raise FormatError(f"{path}: no such file or folder, and no scene {path.name} in {root} ({why}); expected DIR/idN "
                      "with DIR a dataset root, a sidecar folder, a scene.npz or a TO-Scene .npz")
