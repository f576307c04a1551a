"""Pinhole intrinsics of RGB-D frame folders: parsing, the built-in calibrations, and which file to use.

Accepted JSON: {fx, fy, cx, cy[, width, height]} or Open3D's PinholeCameraIntrinsic layout
{width, height, intrinsic_matrix: 9 numbers, column-major}. OpenCV pixel convention (pixel centres at
integer coordinates). Every intrinsics choice comes with a `source` text for the user's summary: the
file used, the named calibration, or "built-in default <name>".

Which file a Redwood / Open3D folder uses (`find_intrinsics_file`): `camera_intrinsic.json` when present;
otherwise the one *.json in the folder that holds intrinsics (any name); several such files are an error
listing them (pass --intrinsics); a *.json whose name contains "intrinsic" but that holds no intrinsics is
an error, never replaced by the default; with no candidate at all, the built-in default (named as such).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.contracts import CameraIntrinsics
from toolkit.errors import ContractError, FormatError

#: TUM RGB-D calibrations of the Freiburg sensors (fx, fy, cx, cy) at 640x480.
FREIBURG_INTRINSICS: dict[str, tuple[float, float, float, float]] = {
    "fr1": (517.3, 516.5, 318.6, 255.3),
    "fr2": (520.9, 521.0, 325.1, 249.7),
    "fr3": (535.4, 539.2, 320.1, 247.6),
}
#: The ROS / PrimeSense default calibration (fx, fy, cx, cy) at 640x480 (TUM's and Open3D's default).
DEFAULT_INTRINSICS = (525.0, 525.0, 319.5, 239.5)
DEFAULT_SIZE = (640, 480)
#: How the summary names DEFAULT_INTRINSICS.
DEFAULT_INTRINSICS_NAME = "built-in default PrimeSense/ROS 525, 525, 319.5, 239.5 at 640x480"
#: The file name Open3D's reconstruction system reads intrinsics from.
OPEN3D_INTRINSICS_FILE = "camera_intrinsic.json"
_PROBE_BYTES = 1 << 20  # a candidate intrinsics JSON larger than this is not probed

IntrinsicsSpec = CameraIntrinsics | Mapping[str, Any] | str | os.PathLike[str] | None


def default_intrinsics() -> CameraIntrinsics:
    return CameraIntrinsics(*DEFAULT_SIZE, *DEFAULT_INTRINSICS)


def number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise FormatError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def parse_intrinsics(values: Mapping[str, Any], size: tuple[int, int] | None, where: str) -> CameraIntrinsics:
    """CameraIntrinsics from {fx, fy, cx, cy[, width, height]} or Open3D's {width, height, intrinsic_matrix}."""
    if not isinstance(values, Mapping):
        raise FormatError(f"{where}: expected a JSON object with fx, fy, cx, cy[, width, height]")
    if "intrinsic_matrix" in values:
        m = values["intrinsic_matrix"]
        if not isinstance(m, list) or len(m) != 9:
            raise FormatError(f"{where}: 'intrinsic_matrix' must be 9 numbers (3x3, column-major)")
        K = np.array([number(v, f"{where}: 'intrinsic_matrix'") for v in m]).reshape(3, 3).T
        if K[0, 1] != 0 or K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise FormatError(
                f"{where}: 'intrinsic_matrix' {K.tolist()} is not a pinhole matrix [[fx, 0, cx], [0, fy, cy], "
                "[0, 0, 1]] (column-major, no skew)"
            )
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    else:
        missing = [key for key in ("fx", "fy", "cx", "cy") if key not in values]
        if missing:
            raise FormatError(f"{where}: missing {', '.join(missing)} (expected fx, fy, cx, cy[, width, height])")
        fx, fy, cx, cy = (number(values[key], f"{where}: {key!r}") for key in ("fx", "fy", "cx", "cy"))
    if ("width" in values) != ("height" in values):
        raise FormatError(f"{where}: give both width and height, or neither")
    if "width" in values:
        w, h = (values[key] for key in ("width", "height"))
        if not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in (w, h)):
            raise FormatError(f"{where}: width and height must be positive integers, got {w!r}, {h!r}")
    elif size is not None:
        w, h = size
    else:
        raise FormatError(f"{where}: width and height are missing")
    try:
        return CameraIntrinsics(int(w), int(h), fx, fy, cx, cy)
    except ContractError as exc:
        raise FormatError(f"{where}: {exc}") from None


def load_json(path: Path, what: str) -> Any:
    if not path.is_file():
        raise FormatError(f"{path}: {what} not found")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(f"{path}: not readable JSON ({exc})") from None


def resolve_intrinsics(spec: IntrinsicsSpec, size: tuple[int, int] | None = None) -> CameraIntrinsics | None:
    """The intrinsics a caller asked for, or None when `spec` is None.

    spec: a CameraIntrinsics; a mapping or the path of a JSON file holding {fx, fy, cx, cy[, width, height]}
    or Open3D's PinholeCameraIntrinsic JSON {width, height, intrinsic_matrix (9 numbers, column-major)};
    or "fr1" / "fr2" / "fr3" (the TUM Freiburg calibrations at 640x480).
    size: (width, height) used when the JSON gives no size.
    """
    if spec is None or isinstance(spec, CameraIntrinsics):
        return spec
    if isinstance(spec, Mapping):
        return parse_intrinsics(spec, size, "intrinsics")
    text = os.fspath(spec)
    if text.lower() in FREIBURG_INTRINSICS:
        return CameraIntrinsics(*DEFAULT_SIZE, *FREIBURG_INTRINSICS[text.lower()])
    path = Path(text)
    if not path.is_file():
        raise FormatError(
            f"{path}: intrinsics file not found (expected a JSON file with fx, fy, cx, cy[, width, height], "
            f"or one of {', '.join(FREIBURG_INTRINSICS)})"
        )
    return parse_intrinsics(load_json(path, "intrinsics file"), size, str(path))


def describe_spec(spec: IntrinsicsSpec) -> str:
    """The summary's name of an explicit intrinsics spec (not None)."""
    if isinstance(spec, CameraIntrinsics):
        return "given CameraIntrinsics"
    if isinstance(spec, Mapping):
        return "given intrinsics mapping"
    text = os.fspath(spec)
    if text.lower() in FREIBURG_INTRINSICS:
        return f"TUM Freiburg calibration {text.lower()}"
    return f"file {text}"


def holds_intrinsics(doc: Any) -> bool:
    """Whether a parsed JSON document has the keys of an intrinsics file (either layout)."""
    return isinstance(doc, Mapping) and ("intrinsic_matrix" in doc or all(k in doc for k in ("fx", "fy", "cx", "cy")))


def find_intrinsics_file(folder: Path) -> tuple[Path | None, tuple[str, ...]]:
    """(the intrinsics file a Redwood / Open3D folder holds or None, notes on JSON files passed over).

    See the module docstring for the rule. FormatError when several files hold intrinsics, or when a file
    named like intrinsics (name contains "intrinsic") holds none.
    """
    standard = folder / OPEN3D_INTRINSICS_FILE
    if standard.is_file():
        return standard, ()
    candidates, notes = [], []
    for path in sorted(p for p in folder.glob("*.json") if p.is_file()):
        named = "intrinsic" in path.name.lower()
        try:
            doc = json.loads(path.read_text(encoding="utf-8")) if path.stat().st_size <= _PROBE_BYTES else None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            doc = None
        if holds_intrinsics(doc):
            candidates.append(path)
        elif named:
            raise FormatError(
                f"{path}: named like an intrinsics file but holds no intrinsics (expected a JSON object with "
                "fx, fy, cx, cy[, width, height] or Open3D's width, height, intrinsic_matrix); fix it or pass --intrinsics"
            )
        else:
            notes.append(f"{path.name} holds no intrinsics (no fx, fy, cx, cy or intrinsic_matrix); not used")
    if len(candidates) > 1:
        raise FormatError(
            f"{folder}: several intrinsics files ({', '.join(p.name for p in candidates)}) and no "
            f"{OPEN3D_INTRINSICS_FILE}; pass --intrinsics FILE to choose one"
        )
    return (candidates[0] if candidates else None), tuple(notes)
