"""`python -m scene_gen.precompile` (run by `make setup`) compiles every kernel of the default pipeline."""

from __future__ import annotations

import json
import subprocess
import sys

KERNELS = ("scene_gen.sensor.lit_kernels.shade_lit", "scene_gen.sensor.lit_kernels.shadow_rays",
           "scene_gen.sensor.lit_kernels.mark_shadowed", "scene_gen.sensor.kernels.build_rays",
           "scene_gen.sensor.kernels.shade_hits", "scene_gen.fusion.recolor._recolor_view",
           "scene_gen.fusion.density._nearest_per_run")

PROBE = """
import importlib, json, sys
def kernels():
    out = {}
    for name in sys.argv[1:]:
        mod, fn = name.rsplit(".", 1)
        out[name] = bool(getattr(importlib.import_module(mod), fn).signatures)
    return out
before = kernels()
from scene_gen.precompile import precompile
precompile()
print(json.dumps({"before": before, "after": kernels()}))
"""


def test_precompile_compiles_every_default_path_kernel_in_a_new_process():
    # a new process: nothing is compiled (or loaded from numba's cache) until something calls it
    out = subprocess.run([sys.executable, "-c", PROBE, *KERNELS], capture_output=True, text=True, check=True)
    state = json.loads(out.stdout.strip().splitlines()[-1])
    assert not any(state["before"].values()), state["before"]
    assert all(state["after"].values()), state["after"]
