"""Start-up time of the `tabletop` command: `--help`, every `<command> --help`, and `info`.

    python benchmarks/bench_cli_startup.py [--repeats 3]

Each figure is the wall time of a new process (`python -m toolkit ...`), as a user's shell runs it; the
median of `--repeats` runs is printed. Targets (issue 20): `--help` and `<command> --help` < 1 s, `info`
< 5 s. Also lists the heavy libraries (torch, numba, open3d, mujoco, scipy) that `tabletop --help`
imports: none should be.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

HEAVY = ("torch", "numba", "open3d", "mujoco", "scipy", "trimesh", "pyrender")


def wall(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "toolkit", *args], capture_output=True, check=False)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    opts = ap.parse_args()
    code = ("import sys; from toolkit.cli.main import build_parser; build_parser();"
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    print(f"heavy modules imported by the parser: {loaded or 'none'}")
    from toolkit.cli.main import discover_commands

    cases = [["--help"]] + [[c, "--help"] for c in sorted(discover_commands()[0])] + [["info"], ["info", "--no-probe"]]
    for case in cases:
        times = [wall(case) for _ in range(opts.repeats)]
        print(f"tabletop {' '.join(case):<28} median {statistics.median(times):5.2f} s  "
              f"(min {min(times):.2f}, max {max(times):.2f})")


if __name__ == "__main__":
    main()
