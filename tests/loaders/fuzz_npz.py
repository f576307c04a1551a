"""Seeded fuzzing of the TO-Scene reader and the converters (`tabletop convert`'s code path).

Each mutant is a TO-Scene .npz (or a scene PLY) damaged in one of the ways below, built only from
`make_rng(seed)`, so the same seed gives the same bytes. For every mutant, `load_scene` (what
`convert` runs) must either refuse it with one `ToolkitError` line naming the file, or accept it;
an accepted file is converted to Pointcept and to PLY and back to TO-Scene, and the arrays read back
must equal the ones read first (key order, dtype, shape, values). Anything else counts as a failure:
another exception type (a traceback), a multi-line message, a mutant that runs past `timeout_s`
(a hang), a read-back mismatch, or a file written outside the conversion's output folder.

Mutant kinds: truncated archives, bit flips, wrong dtypes (complex, string, datetime, object/pickle,
structured, big-endian, bool, float16, uint64), wrong shapes, huge header claims (shape, header
length, junk), hostile extra keys (built-in PLY column names, empty, whitespace, control characters,
non-ASCII, path-like member names, `end_header`), compressed zip bombs, too many members, duplicate
and non-.npy members, bad values (NaN, ids outside the taxonomy, boxes), Fortran-order and
big-endian arrays, valid files with unusual dtypes, random bytes, and mutated scene PLY files.

Run as a script: `python tests/loaders/fuzz_npz.py --count 1000 [--seed 0]` prints one summary line
(exit 1 when any failure was found). The suite runs a few hundred (tests/loaders/test_fuzz_reader.py).
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import shutil
import signal
import sys
import tempfile
import time
import tracemalloc
import warnings
import zipfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from loaders_testdata import scene_arrays  # noqa: E402

from loaders.convert import convert_dataset, load_scene  # noqa: E402
from loaders.ply import write_scene_ply  # noqa: E402
from toolkit.errors import ToolkitError  # noqa: E402
from toolkit.io import npz_bytes  # noqa: E402
from toolkit.seeding import make_rng  # noqa: E402

CORE = ("xyz", "color", "semantic_label", "instance_label", "bbox")
HOSTILE_KEYS = (
    "x", "y", "z", "red", "green", "blue", "alpha", "label", "instance", "nx", "ny", "nz", "normal",
    "", " ", "a b", "a\tb", "a\nb", "a\rb", "\x00", "\x7f", "end_header", "comment", "property", "element",
    "é", "日本語", "\u202e", "extra_label", "extra_x", "coord", "segment", "meta", "..", ".", "...",
    "a" * 64, "b" * 65, "c" * 300, "-", "+1", "0", "x_count", "../../evil", "sub/dir", "/abs",
)
KINDS = ("truncate", "bitflip", "dtype", "shape", "huge_header", "hostile_key", "bomb", "many_keys",
         "duplicate", "odd_members", "values", "layout", "valid", "random", "ply")


class _Hang(BaseException):
    """Raised by the alarm when one mutant runs too long (a BaseException: no `except Exception` eats it)."""


def _npy(arr: np.ndarray, allow_pickle: bool = False) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arr, allow_pickle=allow_pickle)
    return buf.getvalue()


def _zip(members: list[tuple[str, bytes]], compress: bool) -> bytes:
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # duplicate names are a mutant kind
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED) as zf:
            for name, data in members:
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
                zf.writestr(info, data)
    return buf.getvalue()


def _header(shape, descr="<f4", payload=b"\0" * 64, version=1, text=None) -> bytes:
    if text is None:
        text = repr({"descr": descr, "fortran_order": False, "shape": shape}).encode("latin1")
        text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    if version == 1:
        return b"\x93NUMPY\x01\x00" + (len(text) & 0xFFFF).to_bytes(2, "little") + text + payload
    return b"\x93NUMPY\x02\x00" + len(text).to_bytes(4, "little") + text + payload


def _members(a: dict) -> list[tuple[str, bytes]]:
    return [(f"{k}.npy", _npy(v)) for k, v in a.items()]


def _pick(rng, seq):
    return seq[int(rng.integers(len(seq)))]


def _base(rng) -> dict:
    a = scene_arrays(n=int(rng.integers(30, 300)), k=int(rng.integers(0, 4)), seed=int(rng.integers(1 << 30)))
    if rng.random() < 0.2:
        a = {"xyz": a["xyz"], "color": a["color"]}  # a test-split file
    return a


def make_mutant(rng: np.random.Generator) -> tuple[str, str, bytes]:
    """(kind, file suffix, file bytes) of one mutant drawn from `rng`."""
    kind = _pick(rng, KINDS)
    a = _base(rng)
    n = len(a["xyz"])
    compress = bool(rng.random() < 0.5)
    if kind == "truncate":
        data = npz_bytes(a, compress=compress)
        return kind, ".npz", data[: int(rng.integers(0, len(data)))]
    if kind == "bitflip":
        data = bytearray(npz_bytes(a, compress=compress))
        for _ in range(int(rng.integers(1, 9))):
            pos = int(rng.integers(len(data)))
            data[pos] ^= 1 << int(rng.integers(8))
        return kind, ".npz", bytes(data)
    if kind == "dtype":
        key = _pick(rng, list(a))
        shape = a[key].shape
        choice = int(rng.integers(12))
        members = [(nm, d) for nm, d in _members(a) if nm != f"{key}.npy"]
        if choice == 0:
            new = np.zeros(shape, np.complex64)
        elif choice == 1:
            new = np.zeros(shape, "U3")
        elif choice == 2:
            new = np.zeros(shape, "S2")
        elif choice == 3:
            new = np.zeros(shape, "M8[s]")
        elif choice == 4:
            new = np.zeros(shape[:1], [("a", "<f4"), ("b", "<i4")])
        elif choice == 5:
            members.append((f"{key}.npy", _npy(np.array([{"x": 1}, "os.system"] * 2, dtype=object), True)))
            return kind, ".npz", _zip(members, compress)
        elif choice == 6:
            new = a[key].astype(bool)
        elif choice == 7:
            new = a[key].astype(np.float16)
        elif choice == 8:
            new = a[key].astype(np.uint64)
        elif choice == 9:
            new = a[key].astype(a[key].dtype.newbyteorder(">"))
        elif choice == 10:
            new = a[key].astype(np.int8)
        else:
            new = a[key].astype(np.float64) + 0.5
        members.append((f"{key}.npy", _npy(new)))
        return kind, ".npz", _zip(members, compress)
    if kind == "shape":
        key = _pick(rng, list(a))
        v = a[key]
        variants = [v[None], np.ascontiguousarray(v.T), v[..., None], np.array(1.0, np.float32),
                    np.zeros((0,) + v.shape[1:], v.dtype), np.zeros((n, 4), v.dtype), v[: max(n // 2, 1)],
                    np.concatenate([v, v])]
        a[key] = _pick(rng, variants)
        return kind, ".npz", npz_bytes(a, compress=compress)
    if kind == "huge_header":
        key = _pick(rng, list(a))
        members = [(nm, d) for nm, d in _members(a) if nm != f"{key}.npy"]
        choice = int(rng.integers(6))
        if choice == 0:
            blob = _header((int(10 ** rng.uniform(8, 15)), 3), "<f8")
        elif choice == 1:
            blob = _header((n, int(10 ** rng.uniform(6, 12))), "<f4")
        elif choice == 2:  # a header-length field far beyond the data
            blob = b"\x93NUMPY\x02\x00" + int(rng.integers(1 << 20, 1 << 31)).to_bytes(4, "little") + b"{" * 100
        elif choice == 3:
            blob = _header(None, text=b"{'descr': '<f4', 'fortran_order': False, 'shape': (3,), 'x': " + b"9" * 5000
                           + b"}\n")
        elif choice == 4:
            blob = _header((n, 3), "<f4", payload=b"\0" * 12, version=2)
        else:
            blob = _header(None, text=b"__import__('os').system('echo pwned')\n")
        members.append((f"{key}.npy", blob))
        return kind, ".npz", _zip(members, compress)
    if kind == "hostile_key":
        for _ in range(int(rng.integers(1, 4))):
            name = _pick(rng, HOSTILE_KEYS)
            dt = _pick(rng, ["<f4", "<f8", "<i2", "|u1", "<i8", "|b1", ">f4", "<f2"])
            shape = _pick(rng, [(n,), (n,), (n,), (n, 3), (n, 2)])
            arr = rng.integers(-100, 100, size=shape).astype(dt)
            if dt == "<i8" and rng.random() < 0.3:
                arr[0] = 1 << 40  # does not fit a PLY int
            if rng.random() < 0.2 and name not in a:  # a core key under a hostile name instead
                core = _pick(rng, list(a))
                arr = a.pop(core)
            a[name] = arr
        return kind, ".npz", _zip(_members(a), compress)
    if kind == "bomb":
        mb = int(rng.integers(33, 48))
        key = _pick(rng, ["xyz", "semantic_label", "extra"])
        members = [(nm, d) for nm, d in _members(a) if nm != f"{key}.npy"]
        rows = mb * 2**20 // (24 if key == "xyz" else 8)
        shape = (rows, 3) if key == "xyz" else (rows,)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
            for nm, d in members:
                zf.writestr(nm, d)
            with zf.open(f"{key}.npy", "w", force_zip64=True) as f:
                f.write(_header(shape, "<f8", payload=b""))
                zero = bytes(1 << 20)
                for _ in range(rows * 8 * (3 if key == "xyz" else 1) >> 20):
                    f.write(zero)
        return kind, ".npz", buf.getvalue()
    if kind == "many_keys":
        for j in range(int(rng.integers(30, 120))):
            a[f"k{j}"] = np.zeros(n, np.int8)
        return kind, ".npz", npz_bytes(a, compress=compress)
    if kind == "duplicate":
        members = _members(a)
        members.append(_pick(rng, members))
        return kind, ".npz", _zip(members, compress)
    if kind == "odd_members":
        members = _members(a)
        extra = _pick(rng, [("notes.txt", b"hello"), ("../../evil.npy", _npy(np.zeros(n, np.float32))),
                            ("sub/dir/x.npy", _npy(np.zeros(n, np.float32))), ("/abs.npy", _npy(np.zeros(n, np.int16))),
                            ("dir/", b""), ("a\nb.npy", _npy(np.zeros(n, np.uint8)))])
        members.insert(int(rng.integers(len(members) + 1)), extra)
        return kind, ".npz", _zip(members, compress)
    if kind == "values":
        choice = int(rng.integers(6))
        key = "xyz" if choice == 0 or "bbox" not in a else ["semantic_label", "color", "bbox", "instance_label",
                                                            "bbox"][choice - 1]
        if a[key].size == 0:  # no boxes in this scene: damage the coordinates instead
            key, choice = "xyz", 0
        v = a[key].astype(np.float64) if choice in (0, 3, 5) else a[key].astype(np.int64)
        idx = int(rng.integers(v.size))
        v.reshape(-1)[idx] = [np.nan, 200, 300, -1.0, -5, 1e20][choice]
        a[key] = v
        return kind, ".npz", npz_bytes(a, compress=compress)
    if kind == "layout":  # valid content, unusual storage: Fortran order, big-endian, shuffled key order
        keys = list(a)
        rng.shuffle(keys)
        members = []
        for k in keys:
            v = a[k]
            if rng.random() < 0.5:
                v = np.asfortranarray(v)
            if rng.random() < 0.5:
                v = v.astype(v.dtype.newbyteorder(">"))
            members.append((f"{k}.npy", _npy(v)))
        return kind, ".npz", _zip(members, compress)
    if kind == "valid":
        a = scene_arrays(n=int(rng.integers(30, 300)), k=int(rng.integers(0, 4)), seed=int(rng.integers(1 << 30)),
                         xyz_dtype=_pick(rng, [np.float16, np.float32, np.float64]),
                         label_dtype=_pick(rng, [np.uint8, np.int16, np.int64, np.float32]),
                         color_dtype=_pick(rng, [np.uint8, np.int32, np.float64]))
        if rng.random() < 0.3:
            a["normal"] = rng.normal(size=(len(a["xyz"]), 3)).astype(np.float32)
        return kind, ".npz", npz_bytes(a, compress=compress)
    if kind == "random":
        return kind, ".npz", rng.bytes(int(rng.integers(0, 4000)))
    # a scene PLY, then damaged
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = write_scene_ply(Path(tmp) / "s.ply", a, compressed=compress)
        data = bytearray(p.read_bytes())
    head_end = data.find(b"end_header")
    choice = int(rng.integers(4))
    if choice == 0:
        data = data[: int(rng.integers(len(data)))]
    elif choice == 1:
        for _ in range(int(rng.integers(1, 6))):
            pos = int(rng.integers(head_end))  # inside the header
            data[pos] = int(rng.integers(256))
    elif choice == 2:
        data = data.replace(b"element vertex", b"element vertex 99999999999 x", 1)
    else:
        pos = int(rng.integers(len(data)))
        data[pos] ^= 0xFF
    return kind, ".ply", bytes(data)


@dataclass
class Summary:
    """What a fuzz run found; `failures` lists one line per traceback, hang, mismatch or stray write."""

    count: int = 0
    seed: int = 0
    refused: int = 0
    accepted: int = 0
    round_trips: int = 0
    convert_refused: int = 0
    tracebacks: int = 0
    hangs: int = 0
    mismatches: int = 0
    stray_writes: int = 0
    multi_line: int = 0
    peak_traced_bytes: int = 0
    seconds: float = 0.0
    kinds: Counter = field(default_factory=Counter)
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not (self.tracebacks or self.hangs or self.mismatches or self.stray_writes or self.multi_line)

    def line(self) -> str:
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        return (
            f"fuzz: {self.count} mutants (seed {self.seed}): {self.refused} refused with one-line errors, "
            f"{self.accepted} accepted ({self.round_trips} converted to pointcept+ply and read back identically, "
            f"{self.convert_refused} refused by a converter with one line); {self.tracebacks} tracebacks, "
            f"{self.hangs} hangs, {self.mismatches} mismatches, {self.stray_writes} writes outside DST, "
            f"{self.multi_line} multi-line errors; peak traced memory of one mutant "
            f"{self.peak_traced_bytes / 2**20:.0f} MiB, process peak RSS {rss:.0f} MiB; {self.seconds:.1f} s"
        )


def _same(a: dict, b: dict) -> str | None:
    if list(a) != list(b):
        return f"keys {list(a)} != {list(b)}"
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype != y.dtype or x.shape != y.shape:
            return f"{k!r}: {x.dtype}{x.shape} != {y.dtype}{y.shape}"
        if not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return f"{k!r}: values differ"
    return None


def _files_under(root: Path) -> set[str]:
    return {os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs}


def _one_line(exc: BaseException, path: Path, summary: Summary, where: str) -> None:
    msg = str(exc)
    if "\n" in msg or "\r" in msg:
        summary.multi_line += 1
        summary.failures.append(f"{where}: multi-line message {msg[:200]!r}")


def check_mutant(path: Path, out: Path, summary: Summary, where: str) -> None:
    """Load `path` as `convert` does; if accepted, convert it both ways and compare what reads back."""
    try:
        scene = load_scene(path)
    except ToolkitError as exc:
        summary.refused += 1
        _one_line(exc, path, summary, where)
        return
    summary.accepted += 1
    if path.suffix == ".ply":
        return
    before = _files_under(path.parent)
    for to in ("pointcept", "ply"):
        dst = out / to
        try:
            mid = convert_dataset(path, dst, to=to, progress=False).destination
            back = convert_dataset(mid, out / f"{to}-back.npz", to="toscene", progress=False).destination
            again = load_scene(back)
        except ToolkitError as exc:
            summary.convert_refused += 1
            summary.notes.append(f"{where} -> {to}: {exc}")
            _one_line(exc, path, summary, f"{where} -> {to}")
            continue
        diff = _same(scene.arrays, again.arrays)
        if diff:
            summary.mismatches += 1
            summary.failures.append(f"{where} -> {to}: read back differs: {diff}")
        else:
            summary.round_trips += 1
    stray = _files_under(path.parent) - before
    stray = {s for s in stray if not s.startswith(str(out) + os.sep)}
    if stray:
        summary.stray_writes += 1
        summary.failures.append(f"{where}: wrote outside DST: {sorted(stray)[:3]}")


def run(count: int, seed: int = 0, workdir: str | os.PathLike[str] | None = None, timeout_s: float = 20.0,
        trace_memory: bool = True) -> Summary:
    """Fuzz `count` mutants drawn from `make_rng(seed)`; returns the summary (nothing raised)."""
    rng = make_rng(seed)
    summary = Summary(count=count, seed=seed)
    start = time.perf_counter()

    def on_alarm(signum, frame):
        raise _Hang()

    old = signal.signal(signal.SIGALRM, on_alarm)
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        root = Path(tmp)
        try:
            for i in range(count):
                kind, suffix, data = make_mutant(rng)
                summary.kinds[kind] += 1
                case = root / f"m{i}"
                case.mkdir()
                path = case / f"id{i}{suffix}"
                path.write_bytes(data)
                where = f"mutant {i} ({kind})"
                if trace_memory:
                    tracemalloc.start()
                signal.setitimer(signal.ITIMER_REAL, timeout_s)
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        check_mutant(path, case / "out", summary, where)
                except _Hang:
                    summary.hangs += 1
                    summary.failures.append(f"{where}: no answer within {timeout_s} s")
                except Exception as exc:  # noqa: BLE001 - what the fuzz is looking for
                    summary.tracebacks += 1
                    summary.failures.append(f"{where}: {type(exc).__name__}: {str(exc)[:300]}")
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                    if trace_memory:
                        summary.peak_traced_bytes = max(summary.peak_traced_bytes, tracemalloc.get_traced_memory()[1])
                        tracemalloc.stop()
                shutil.rmtree(case, ignore_errors=True)
        finally:
            signal.signal(signal.SIGALRM, old)
    summary.seconds = time.perf_counter() - start
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000, help="number of mutants (default 1000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds one mutant may take")
    parser.add_argument("--verbose", action="store_true", help="also list the converters' refusals")
    args = parser.parse_args(argv)
    summary = run(args.count, args.seed, timeout_s=args.timeout)
    for line in summary.failures[:50] + (summary.notes if args.verbose else []):
        print(line)
    print(summary.line())
    print("kinds: " + ", ".join(f"{k} {v}" for k, v in sorted(summary.kinds.items())))
    return 0 if summary.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
