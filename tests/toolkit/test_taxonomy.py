import csv
from pathlib import Path

import numpy as np
import pytest

from toolkit.conventions import IGNORE_LABEL
from toolkit.taxonomy import class_name, label_map, tabletop_class, tabletop_classes, tabletop_ids

SHARED_CSV = Path(__file__).resolve().parents[3] / "shared" / "docs" / "toscene-classes.csv"


def test_52_classes_with_ids_41_to_93_without_91():
    ids = tabletop_ids()
    assert len(ids) == 52 and ids == tuple(i for i in range(41, 94) if i != 91)
    assert tabletop_class("remote control").id == 59 == tabletop_class("Remote_Control").id
    assert tabletop_class(57).name == "mug" and tabletop_class(57).mean_size == (0.104, 0.106, 0.101)
    with pytest.raises(KeyError, match="umbrella"):
        tabletop_class("umbrella")


@pytest.mark.skipif(not SHARED_CSV.exists(), reason="shared docs not beside this checkout")
def test_packaged_table_matches_the_shared_facts():
    rows = {int(r["semantic_id"]): r for r in csv.DictReader(SHARED_CSV.open())}
    for c in tabletop_classes():
        r = rows[c.id]
        assert c.train_index == int(r["train_index_vanilla_crowd"])
        assert c.mean_size == (float(r["mean_dx_m"]), float(r["mean_dy_m"]), float(r["mean_dz_m"]))


def test_label_maps():
    m52, m53, m72, m73 = (label_map(n) for n in ("toscene52", "toscene53", "toscene72", "toscene73"))
    assert (m52.num_classes, m53.num_classes, m72.num_classes, m73.num_classes) == (52, 53, 72, 73)
    raw = np.array([41, 42, 90, 92, 93, 7, 2, 0, 91, 200, 1, 39])
    assert m52.encode(raw).tolist() == [0, 1, 49, 50, 51] + [IGNORE_LABEL] * 7
    assert m53.encode(raw).tolist() == m52.encode(raw).tolist()  # index 52 is dead: nothing maps to it
    assert m72.encode(raw).tolist() == [20, 21, 69, 70, 71, 6, 1, IGNORE_LABEL, IGNORE_LABEL, IGNORE_LABEL, 0, 19]
    back = m72.decode(m72.encode(raw))
    assert back.tolist() == [41, 42, 90, 92, 93, 7, 2, 0, 0, 0, 1, 39]
    assert m53.decode(np.array([52, -1])).tolist() == [0, 0]
    assert class_name(7) == "table" and class_name(0) == "unannotated" and class_name(62) == "book"
