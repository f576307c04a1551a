"""The suite's seeded fuzz of the TO-Scene reader and converters (issue 21, Build 8; `make fuzz` runs 1,000+).

Complements `test_toscene_reader.test_a_thousand_corrupted_files_give_only_format_errors` (reader
only): here every mutant goes through `load_scene` as `tabletop convert` does, accepted ones are
converted to Pointcept and PLY and back and must read back identically, and the mutants include
wrong dtypes, hostile keys, zip bombs, too many members and damaged PLY files (see fuzz_npz).
"""

from __future__ import annotations

import time

from fuzz_npz import KINDS, make_mutant, run

from toolkit.seeding import make_rng


def test_fuzzed_files_give_one_line_errors_or_identical_round_trips(tmp_path):
    start = time.perf_counter()
    summary = run(300, seed=21, workdir=tmp_path, timeout_s=15.0)
    assert summary.ok, "\n".join(summary.failures[:20]) + "\n" + summary.line()
    assert time.perf_counter() - start < 90, summary.line()
    assert summary.peak_traced_bytes < 2 * 2**30, summary.line()  # far less in practice
    assert set(summary.kinds) == set(KINDS), summary.kinds  # every kind was drawn
    assert summary.refused >= 100 and summary.accepted >= 50, summary.line()
    assert summary.round_trips >= 60, summary.line()  # accepted .npz files really went through both converters
    assert summary.convert_refused == 0, summary.notes  # every accepted file converts


def test_mutants_are_deterministic_per_seed():
    a = [make_mutant(make_rng(5)) for _ in range(1)] + [make_mutant(make_rng(6))]
    b = [make_mutant(make_rng(5)) for _ in range(1)] + [make_mutant(make_rng(6))]
    assert a == b and a[0] != a[1]
