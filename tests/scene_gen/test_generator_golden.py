"""Generator outputs stay bit-identical across refactors (module splits, helper moves).

`data/generator_golden.json` holds, for every class and a few seeds, a SHA-256 of the mesh's
vertices (float64 bytes), faces (int64 bytes) and painted vertex colours (uint8, or "none"). A pure
refactor must reproduce every hash; a deliberate change of a generator regenerates the file with
`python tests/scene_gen/test_generator_golden.py --write` and says so in its commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from scene_gen.assets.procedural import generate_mesh, generator_names
from toolkit.taxonomy import tabletop_class

GOLDEN = Path(__file__).parent / "data" / "generator_golden.json"
SEEDS = (0, 1, 7)


def mesh_hashes(name: str, seed: int) -> dict[str, str]:
    """{"vertices", "faces", "colors"} SHA-256 hex digests of one generated mesh."""
    m = generate_mesh(name, np.random.default_rng(seed), tabletop_class(name).mean_size)
    out = {
        "vertices": hashlib.sha256(np.ascontiguousarray(m.vertices, dtype=np.float64).tobytes()).hexdigest(),
        "faces": hashlib.sha256(np.ascontiguousarray(m.faces, dtype=np.int64).tobytes()).hexdigest(),
    }
    visual = getattr(m, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "vertex":
        out["colors"] = hashlib.sha256(np.ascontiguousarray(visual.vertex_colors, dtype=np.uint8).tobytes()).hexdigest()
    else:
        out["colors"] = "none"
    return out


def all_hashes() -> dict[str, dict[str, str]]:
    return {f"{name}/{seed}": mesh_hashes(name, seed) for name in generator_names() for seed in SEEDS}


def _golden() -> dict[str, dict[str, str]]:
    return json.loads(GOLDEN.read_text())


def test_golden_covers_every_generator():
    keys = {k.split("/")[0] for k in _golden()}
    assert keys == set(generator_names())


@pytest.mark.parametrize("name", generator_names())
def test_generator_output_is_bit_identical_to_golden(name):
    golden = _golden()
    for seed in SEEDS:
        assert mesh_hashes(name, seed) == golden[f"{name}/{seed}"], f"{name} seed {seed} changed"


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        from toolkit.io import write_text_atomic

        write_text_atomic(GOLDEN, json.dumps(all_hashes(), indent=1, sort_keys=True) + "\n")
    else:
        print(json.dumps(all_hashes(), indent=1, sort_keys=True))
