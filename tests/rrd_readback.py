"""Reading rerun recordings back in tests (shared by the view and vis tests)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np


def read_rrd(path: Path) -> dict[str, dict[str, object]]:
    """entity path -> component name -> the (static, single-row) pyarrow value of that component."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, object]] = defaultdict(dict)
    for chunk in RrdReader(str(path)).store().stream():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if not name.startswith("rerun."):
                out[chunk.entity_path][name] = batch.column(name)[0].values
    return dict(out)


def vecs(value, width: int) -> np.ndarray:
    return np.asarray(value.flatten()).reshape(-1, width)
