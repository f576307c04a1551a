"""benchmarks/gpu_check.sh on a machine without CUDA: one line, exit status 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA: the script would run its checks")
def test_gpu_check_without_cuda_prints_one_line_and_exits_2():
    r = subprocess.run(["bash", str(ROOT / "benchmarks" / "gpu_check.sh")], capture_output=True, text=True,
                       env={"PATH": "/usr/bin:/bin", "PYTHON": sys.executable}, timeout=120)
    lines = (r.stdout + r.stderr).strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1 and "no CUDA device" in lines[0], lines


def test_gpu_check_script_is_valid_bash_and_names_every_check():
    text = (ROOT / "benchmarks" / "gpu_check.sh").read_text()
    assert subprocess.run(["bash", "-n", str(ROOT / "benchmarks" / "gpu_check.sh")]).returncode == 0
    for check in ("neighbours", "amp", "torch.distributed.run", "fusion.device=CUDA:0", "fusion.device=CPU:0"):
        assert check in text
    assert "pip install" not in text and "curl" not in text and "wget" not in text
