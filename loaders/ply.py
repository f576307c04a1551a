"""A small PLY reader/writer on numpy structured arrays (no dependency), and TO-Scene <-> PLY.

`write_ply` writes binary little-endian PLY; `read_ply` reads binary (either endianness) and ascii
files with scalar properties, and list properties of constant length (triangle faces).

Scene PLY files (ScanNet style): one `vertex` element with `x y z`, `uchar red green blue` (0-255)
and, for labelled scenes, `int label` (raw TO-Scene semantic id) and `int instance` (0 background); optional `nx ny nz` (normals) and one
property per other 1-D extra key (small arrays that are not per point, such as fuse's 4x4
`T_world_from_trajectory`, go exactly into the toscene comment); one `bbox` element (`cx cy cz dx dy dz class_id`) for labelled
scenes. An extra key whose name is not a safe PLY property name (ASCII letters, digits, `_ . + -`,
at most 64 characters) or equals a built-in column (`x`, `red`, `label`, `instance`, `nx`, ...) is
written as `extra_<sanitised key>` (unique, with a `_2`, `_3`... suffix) with a `PlyNameWarning`;
the comment maps it back. A `comment toscene {...}` line records the original dtypes, key order and compression, so
`PLY -> TO-Scene` restores every array bitwise. Dtype changes inside the PLY (restored on the way
back): colours -> uchar (non-integral float colours also go, exactly, into `toscene_red/green/blue`
properties of their own float type), labels -> int, float16 -> float, 64-bit integers -> int/uint (or double when a value needs more than 32
bits; exact below 2**53, refused beyond), bool -> uchar, any
byte order -> little-endian. Foreign PLY files (no toscene comment) read as xyz float32, colour
uint8, label/instance int32, and their boxes are computed from the labels.
"""

from __future__ import annotations

import json
import os
import re
import stat
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from loaders.toscene.reader import FormatWarning
from toolkit.errors import FormatError
from toolkit.io import write_bytes_atomic

PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint", "f4": "float", "f8": "double"}
_MAX_HEADER = 1 << 16
_MAX_ELEMENTS = 200_000_000
#: Most columns an (N, k) extra key may have in a scene PLY (one property per column).
MAX_COLUMNS = 16
_SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+\-]{0,63}")
#: Vertex property names with a meaning in scene PLY files (an extra key may not take them).
BUILTIN_COLUMNS = ("x", "y", "z", "red", "green", "blue", "alpha", "label", "instance", "nx", "ny", "nz",
                   "toscene_red", "toscene_green", "toscene_blue")
#: Largest non-per-point extra array (e.g. fuse's 4x4 transform) kept, exactly, in the toscene comment.
MAX_COMMENT_ARRAY_BYTES = 4096
#: Properties holding the exact source colours when they are not integers (red/green/blue are uchar).
EXACT_COLOR_COLUMNS = ("toscene_red", "toscene_green", "toscene_blue")


class PlyNameWarning(FormatWarning):
    """An extra key was written under another PLY property name (recorded in the toscene comment)."""


def safe_property_name(name: str) -> bool:
    """Whether `name` can be a PLY element or property name: one ASCII token, 1-64 characters."""
    return isinstance(name, str) and _SAFE_NAME.fullmatch(name) is not None


def _check_header_text(path, what: str, text: str) -> None:
    if not safe_property_name(text):
        raise FormatError(f"{path}: PLY {what} {text!r} is not one ASCII token of 1-64 characters "
                          f"(letters, digits, _ . + -)")


def ply_dtype(dtype: np.dtype) -> np.dtype:
    """The little-endian PLY type that holds every value of `dtype` (checked by the caller)."""
    dtype = np.dtype(dtype)
    if dtype.kind == "b":
        return np.dtype("u1")
    if dtype.kind == "f":
        return np.dtype("<f8" if dtype.itemsize > 4 else "<f4")
    if dtype.kind in "iu":
        return np.dtype(f"<{dtype.kind}{min(dtype.itemsize, 4)}")
    raise TypeError(f"dtype {dtype} has no PLY type")


def write_ply(path: str | os.PathLike[str], elements: Mapping[str, np.ndarray], comments: tuple[str, ...] = ()) -> Path:
    """Write structured arrays (one per element, scalar fields only) as binary little-endian PLY.

    Element and property names must be safe tokens (`safe_property_name`), comments single ASCII
    lines, and the header at most 64 KiB, so that `read_ply` reads every file written here;
    FormatError otherwise (nothing is written).
    """
    for c in comments:
        if not c.isascii() or any(ch in c for ch in "\r\n\x00"):
            raise FormatError(f"{path}: a PLY comment must be one ASCII line")
    header = ["ply", "format binary_little_endian 1.0", *(f"comment {c}" for c in comments)]
    body = []
    for name, arr in elements.items():
        _check_header_text(path, "element name", name)
        header.append(f"element {name} {len(arr)}")
        fields = []
        names = arr.dtype.names
        for j, field in enumerate(names):
            _check_header_text(path, f"property name (element {name!r})", field)
            t = np.dtype(arr.dtype.fields[field][0])
            base = t.subdtype[0] if t.subdtype else t
            key = base.newbyteorder("<").str[1:]
            if t.subdtype:  # a constant-length list: `<name>_count` precedes it
                if j == 0 or names[j - 1] != f"{field}_count":
                    raise TypeError(f"list field {field!r} of element {name!r} needs a preceding {field}_count field")
                count_t = np.dtype(arr.dtype.fields[names[j - 1]][0]).newbyteorder("<").str[1:]
                header[-1] = f"property list {_NAMES[count_t]} {_NAMES[key]} {field}"
                fields.append((field, base.newbyteorder("<"), t.subdtype[1]))
                continue
            header.append(f"property {_NAMES[key]} {field}")
            fields.append((field, base.newbyteorder("<")))
        body.append(np.ascontiguousarray(arr.astype(np.dtype(fields))).tobytes())
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode("ascii")
    if len(head) > _MAX_HEADER:
        raise FormatError(f"{path}: the PLY header would be {len(head)} bytes, over the {_MAX_HEADER}-byte limit "
                          f"of readers (too many or too long property names)")
    return write_bytes_atomic(path, head + b"".join(body))


def read_ply(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], list[str]]:
    """(structured array per element, comment lines) of a PLY file; FormatError on any problem."""
    path = Path(path)
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise FormatError(f"{path}: not a regular file (a FIFO or device is never opened)")
        with open(path, "rb") as f:
            head = f.read(_MAX_HEADER)
            end, pos = -1, 0
            while pos < len(head):  # the header ends at a line that is exactly "end_header"
                nl = head.find(b"\n", pos)
                if nl < 0:
                    break
                if head[pos:nl].strip() == b"end_header":
                    end = pos
                    break
                pos = nl + 1
            if not head.startswith(b"ply") or end < 0:
                raise FormatError(f"{path}: not a PLY file (no 'ply' magic or no end_header line in the first 64 KiB)")
            data_start = nl + 1
            text = head[:end].decode("ascii", errors="replace")
            f.seek(0, 2)
            size = f.tell()
            f.seek(data_start)
            fmt, elements, comments = None, [], []
            for line in text.splitlines()[1:]:
                parts = line.split()
                if not parts:
                    continue
                if parts[0] == "format":
                    fmt = parts[1] if len(parts) > 1 else None
                elif parts[0] in ("comment", "obj_info"):
                    comments.append(line.split(None, 1)[1] if len(parts) > 1 else "")
                elif parts[0] == "element" and len(parts) == 3 and parts[2].isdigit():
                    elements.append((parts[1], int(parts[2]), []))
                elif parts[0] == "property" and elements:
                    if len(parts) == 3 and parts[1] in PLY_TYPES:
                        elements[-1][2].append((parts[2], PLY_TYPES[parts[1]], None))
                    elif len(parts) == 5 and parts[1] == "list" and parts[2] in PLY_TYPES and parts[3] in PLY_TYPES:
                        elements[-1][2].append((parts[4], PLY_TYPES[parts[3]], PLY_TYPES[parts[2]]))
                    else:
                        raise FormatError(f"{path}: bad PLY property line {line!r}")
                else:
                    raise FormatError(f"{path}: bad PLY header line {line!r}")
            if fmt not in ("binary_little_endian", "binary_big_endian", "ascii"):
                raise FormatError(f"{path}: unsupported PLY format {fmt!r}")
            out: dict[str, np.ndarray] = {}
            if fmt == "ascii":
                rest = f.read().decode("ascii", errors="replace").split()
                pos = 0
                for name, count, props in elements:
                    if any(p[2] is not None for p in props):
                        raise FormatError(f"{path}: list property in ascii element {name!r} is not supported")
                    need = count * len(props)
                    if count > _MAX_ELEMENTS or pos + need > len(rest):
                        raise FormatError(f"{path}: element {name!r} is truncated ({count} declared)")
                    vals = np.array(rest[pos:pos + need], dtype=np.float64).reshape(count, len(props))
                    pos += need
                    arr = np.zeros(count, np.dtype([(p[0], p[1]) for p in props]))
                    for j, p in enumerate(props):
                        arr[p[0]] = vals[:, j]
                    out[name] = arr
                return out, comments
            order = "<" if fmt == "binary_little_endian" else ">"
            offset = data_start
            for name, count, props in elements:
                if count > _MAX_ELEMENTS:
                    raise FormatError(f"{path}: element {name!r} declares {count} entries (limit {_MAX_ELEMENTS})")
                fields = []
                for pname, t, count_t in props:
                    if count_t is None:
                        fields.append((pname, order + t))
                    else:
                        f.seek(offset + sum(np.dtype(order + x[1]).itemsize for x in fields))
                        first = np.frombuffer(f.read(np.dtype(count_t).itemsize), order + count_t)
                        k = int(first[0]) if first.size else 0
                        fields += [(f"{pname}_count", order + count_t), (pname, order + t, (k,))]
                dt = np.dtype(fields)
                if offset + count * dt.itemsize > size:
                    raise FormatError(
                        f"{path}: element {name!r} is truncated ({count} x {dt.itemsize} bytes declared, "
                        f"{size - offset} left)"
                    )
                f.seek(offset)
                arr = np.frombuffer(f.read(count * dt.itemsize), dt, count=count)
                for pname, _, count_t in props:
                    if count_t is not None and count and not np.all(arr[f"{pname}_count"] == arr[f"{pname}_count"][0]):
                        raise FormatError(f"{path}: list property {pname!r} of {name!r} has varying lengths (unsupported)")
                out[name] = arr.astype(dt.newbyteorder("=")) if order == ">" else arr.copy()
                offset += count * dt.itemsize
            return out, comments
    except OSError as exc:
        raise FormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (ValueError, TypeError) as exc:
        raise FormatError(f"{path}: corrupt PLY ({exc})") from None


# ----------------------------------------------------------------------------------- scenes

_COMMENT = "toscene "


def _fit(arr: np.ndarray, where: str) -> np.ndarray:
    target = ply_dtype(arr.dtype)
    out = arr.astype(target)
    if not np.array_equal(out.astype(arr.dtype), arr):
        if arr.dtype.kind in "iu" and arr.size and int(np.abs(arr.astype(np.float64)).max()) < 2**53:
            wide = arr.astype("<f8")  # 64-bit integers beyond 32 bits: exact in double below 2**53
            if np.array_equal(wide.astype(arr.dtype), arr):
                return wide
        raise FormatError(f"{where}: values of dtype {arr.dtype} do not fit PLY type {target} (nor exactly a double)")
    return out


def _as_int(arr: np.ndarray, where: str) -> np.ndarray:
    """Labels as PLY `int` (int32); validated labels always fit, anything else is a FormatError."""
    out = arr.astype("<i4")
    if not np.array_equal(out.astype(arr.dtype), arr):
        raise FormatError(f"{where}: values of dtype {arr.dtype} do not fit PLY type int")
    return out


def write_scene_ply(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], compressed: bool = False) -> Path:
    """A scene (TO-Scene key names, any dtypes) as a PLY file that restores bitwise."""
    path = Path(path)
    xyz, color = arrays["xyz"], arrays["color"]
    cols: list[tuple[str, np.ndarray]] = [(a, _fit(xyz[:, i], f"{path} xyz")) for i, a in enumerate("xyz")]
    rgb = np.rint(color.astype(np.float64)).astype(np.uint8)  # validated: 0-255
    cols += [(c, rgb[:, i]) for i, c in enumerate(("red", "green", "blue"))]
    exact_color = not np.array_equal(rgb.astype(color.dtype), color)
    if exact_color:  # non-integral float colours: the exact values ride along for the way back
        cols += [(c, _fit(color[:, i], f"{path} color")) for i, c in enumerate(EXACT_COLOR_COLUMNS)]
    for key, prop in (("semantic_label", "label"), ("instance_label", "instance")):
        if key in arrays:
            cols.append((prop, _as_int(arrays[key], f"{path} {key}")))
    props = extra_property_names(arrays)
    small: dict[str, dict] = {}
    for key, arr in arrays.items():
        if key in ("xyz", "color", "semantic_label", "instance_label", "bbox"):
            continue
        if key == "normal" and arr.shape == xyz.shape:
            cols += [(c, _fit(arr[:, i], f"{path} normal")) for i, c in enumerate(("nx", "ny", "nz"))]
        elif key in props and arr.ndim == 1:
            if props[key] != (key,):
                warnings.warn(f"{path}: extra key {key!r} is not a safe, unique PLY property name; written as "
                              f"{props[key][0]!r}", PlyNameWarning, stacklevel=2)
            cols.append((props[key][0], _fit(arr, f"{path} {key!r}")))
        elif key in props:
            cols += [(c, _fit(arr[:, j], f"{path} {key!r}")) for j, c in enumerate(props[key])]
        elif arr.nbytes <= MAX_COMMENT_ARRAY_BYTES and key.isascii() and key.isprintable():
            small[key] = {"dtype": arr.dtype.str, "shape": list(arr.shape), "hex": np.ascontiguousarray(arr).tobytes().hex()}
        else:
            raise FormatError(f"{path}: extra key {key!r} of shape {arr.shape} has no PLY vertex property "
                              f"(expected ({len(xyz)},) or ({len(xyz)}, 1..{MAX_COLUMNS}), or at most "
                              f"{MAX_COMMENT_ARRAY_BYTES} bytes with an ASCII name for the comment)")
    vertex = np.zeros(len(xyz), np.dtype([(n, a.dtype) for n, a in cols]))
    for n, a in cols:
        vertex[n] = a
    elements = {"vertex": vertex}
    if "bbox" in arrays:
        box = np.asarray(arrays["bbox"]).reshape(-1, 7)
        names = ("cx", "cy", "cz", "dx", "dy", "dz", "class_id")
        b = np.zeros(len(box), np.dtype([(n, ply_dtype(box.dtype)) for n in names]))
        for i, n in enumerate(names):
            b[n] = _fit(box[:, i], f"{path} bbox")
        elements["bbox"] = b
    meta = {
        "keys": list(arrays),
        "dtypes": {k: v.dtype.str for k, v in arrays.items()},
        "shapes": {k: list(v.shape) for k, v in arrays.items() if k == "bbox"},
        "compressed": bool(compressed),
    }
    if exact_color:
        meta["exact_color"] = list(EXACT_COLOR_COLUMNS)
    if small:
        meta["small"] = small
    renamed = {k: v[0] for k, v in props.items() if arrays[k].ndim == 1 and v != (k,)}
    if renamed:
        meta["props"] = renamed
    columns = {k: list(v) for k, v in props.items() if arrays[k].ndim == 2}
    if columns:
        meta["columns"] = columns
    return write_ply(path, elements, comments=(_COMMENT + json.dumps(meta, sort_keys=True),))


def extra_property_names(arrays: Mapping[str, np.ndarray]) -> dict[str, tuple[str, ...]]:
    """The vertex property names of each extra key (keys beyond xyz, color, labels, bbox, (N, 3) normal).

    A 1-D key gets one property: its own name when safe and not taken by a built-in column or an
    earlier key, else `extra_<key with every character outside [A-Za-z0-9_] as _>` (unique with a
    `_2`... suffix). An (N, k) key (1 <= k <= MAX_COLUMNS) gets k properties `<name>_0 .. <name>_<k-1>`.
    Keys of other shapes get no entry (the writer refuses them).
    """
    n = len(arrays["xyz"]) if "xyz" in arrays else -1
    skip = {"xyz", "color", "semantic_label", "instance_label", "bbox"}
    extras = [k for k in arrays if k not in skip and not (k == "normal" and np.shape(arrays[k]) == (n, 3))]
    width = {}
    for k in extras:
        shape = np.shape(arrays[k])
        if shape == (n,):
            width[k] = 0
        elif len(shape) == 2 and shape[0] == n and 1 <= shape[1] <= MAX_COLUMNS:
            width[k] = shape[1]
    used = set(BUILTIN_COLUMNS)
    out: dict[str, tuple[str, ...]] = {}
    pending = []
    for k in width:
        if width[k] == 0 and safe_property_name(k) and k not in used:
            used.add(k)
            out[k] = (k,)
        else:
            pending.append(k)
    for k in pending:
        base = k if safe_property_name(k) and len(k) <= 50 else "extra_" + re.sub(r"[^A-Za-z0-9_]", "_", k)[:50]
        if width[k] == 0 and base in used:
            base = "extra_" + re.sub(r"[^A-Za-z0-9_]", "_", k)[:50]
        i = 1
        while True:
            stem = base if i == 1 else f"{base}_{i}"
            names = (stem,) if width[k] == 0 else tuple(f"{stem}_{j}" for j in range(width[k]))
            if not used.intersection(names):
                break
            i += 1
        used.update(names)
        out[k] = names
    return {k: out[k] for k in extras if k in out}


def read_scene_ply(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], bool]:
    """(TO-Scene arrays in their original dtypes and order, compressed flag) of a scene PLY file.

    FormatError naming the file on any problem (missing elements or properties, bad metadata).
    """
    path = Path(path)
    try:
        return _read_scene_ply(path)
    except FormatError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:  # a damaged but parsable file
        raise FormatError(f"{path}: not a readable scene PLY ({type(exc).__name__}: {exc})") from None


_BOX_NAMES = ("cx", "cy", "cz", "dx", "dy", "dz", "class_id")


def _read_scene_ply(path: Path) -> tuple[dict[str, np.ndarray], bool]:
    elements, comments = read_ply(path)
    meta = None
    for c in comments:
        if c.startswith(_COMMENT):
            try:
                meta = json.loads(c[len(_COMMENT):])
            except json.JSONDecodeError:
                raise FormatError(f"{path}: unreadable 'comment toscene' metadata") from None
    if "vertex" not in elements:
        raise FormatError(f"{path}: no 'vertex' element")
    v = elements["vertex"]
    names = set(v.dtype.names)
    for need in ("x", "y", "z"):
        if need not in names:
            raise FormatError(f"{path}: vertex property {need!r} is missing")
    arrays: dict[str, np.ndarray] = {"xyz": np.stack([v["x"], v["y"], v["z"]], axis=1)}
    if {"red", "green", "blue"} <= names:
        arrays["color"] = np.stack([v["red"], v["green"], v["blue"]], axis=1)
    elif meta is None:
        arrays["color"] = np.zeros((len(v), 3), np.uint8)
    if "label" in names:
        arrays["semantic_label"] = v["label"]
    if "instance" in names:
        arrays["instance_label"] = v["instance"]
    if {"nx", "ny", "nz"} <= names:
        arrays["normal"] = np.stack([v["nx"], v["ny"], v["nz"]], axis=1)
    known = set(BUILTIN_COLUMNS)
    if meta is not None and meta.get("exact_color"):
        if not set(EXACT_COLOR_COLUMNS) <= names:
            raise FormatError(f"{path}: the toscene comment records exact colours but properties "
                              f"{', '.join(EXACT_COLOR_COLUMNS)} are missing")
        arrays["color"] = np.stack([v[c] for c in EXACT_COLOR_COLUMNS], axis=1)
    if "bbox" in elements:
        b = elements["bbox"]
        missing = [n for n in _BOX_NAMES if n not in (b.dtype.names or ())]
        if missing:
            raise FormatError(f"{path}: bbox property {missing[0]!r} is missing")
        arrays["bbox"] = np.stack([b[n] for n in _BOX_NAMES], axis=1)
    if meta is None:
        out = {"xyz": arrays["xyz"].astype(np.float32), "color": arrays["color"].astype(np.uint8)}
        if "semantic_label" in arrays:
            from loaders.toscene.writer import bboxes_from_labels

            sem = arrays["semantic_label"].astype(np.int32)
            inst = arrays.get("instance_label", np.zeros(len(v), np.int32)).astype(np.int32)
            out["semantic_label"], out["instance_label"] = sem, inst
            try:
                out["bbox"] = arrays["bbox"].astype(np.float32) if "bbox" in arrays else bboxes_from_labels(
                    out["xyz"], sem, inst)
            except Exception as exc:
                raise FormatError(f"{path}: cannot derive boxes from the labels ({exc})") from None
        return out, False
    try:
        keys, dtypes = list(meta["keys"]), dict(meta["dtypes"])
        for extra in names - known:
            arrays[extra] = v[extra]
        for key, prop in dict(meta.get("props", {})).items():
            if prop not in names - known:
                raise FormatError(f"{path}: property {prop!r} (key {key!r} in the toscene comment) is not in the file")
            arrays[key] = v[prop]
        for key, doc in dict(meta.get("small", {})).items():
            raw = bytes.fromhex(doc["hex"])
            arrays[key] = np.frombuffer(raw, np.dtype(doc["dtype"])).reshape(tuple(doc["shape"])).copy()
        for key, cols in dict(meta.get("columns", {})).items():
            missing = [c for c in cols if c not in names - known]
            if missing or not cols:
                raise FormatError(f"{path}: properties {missing} (key {key!r} in the toscene comment) are not in the file")
            arrays[key] = np.stack([v[c] for c in cols], axis=1)
        out = {}
        for k in keys:
            if k not in arrays:
                raise FormatError(f"{path}: key {k!r} recorded in the toscene comment is not in the file")
            a = arrays[k].astype(np.dtype(dtypes[k]))
            if k == "bbox":
                a = a.reshape(meta.get("shapes", {}).get("bbox", a.shape))
            out[k] = np.ascontiguousarray(a)
        return out, bool(meta.get("compressed", False))
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(f"{path}: bad 'comment toscene' metadata ({exc})") from None
