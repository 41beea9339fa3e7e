"""The simulator reproduces its golden traces (tests/golden.py) to 1e-9 of each quantity's scale.

Written before the simulator was restructured into components (issue 9):
every column of every stored per-step trace, and every number of every trip
summary, of 135 trips over the reference cycles and example routes, both
trucks, cold/mild/hot weather and the three drivers.
"""

from __future__ import annotations

import json
import os

import pandas as pd
import pytest

from . import golden

CASES = golden.cases()
STORED = json.loads((golden.GOLDEN / "summaries.json").read_text())


@pytest.fixture(scope="module")
def route_objs():
    return golden.routes()


def test_the_stored_cases_are_the_current_case_list():
    assert len(STORED) == len(CASES)
    for c in CASES:
        assert STORED[str(c["id"])]["case"] == c


@pytest.mark.parametrize("group", sorted({(c["route"], c["truck"]) for c in CASES}),
                         ids=lambda g: f"{g[0]}-{g[1]}")
def test_traces_and_summaries_match_golden(group, route_objs):
    route, truck = group
    traces = pd.read_parquet(golden.GOLDEN / f"{route}__{truck}.parquet")
    failures = []
    for c in (c for c in CASES if (c["route"], c["truck"]) == group):
        res = golden.run(c, route_objs)
        want = STORED[str(c["id"])]["summary"]
        got = golden.summary(res)
        assert sorted(got) == sorted(want), f"case {c['id']}: summary fields differ"
        for k, v in want.items():
            if golden.mismatch([v], [got[k]]) is not None:
                failures.append(f"case {c['id']} summary {k}: {got[k]!r} != golden {v!r}")
        if not c["has_trace"]:
            continue
        ref = traces[traces.case == c["id"]].drop(columns="case").reset_index(drop=True)
        tr = res.trace
        assert len(tr) == len(ref), f"case {c['id']}: {len(tr)} steps, golden {len(ref)}"
        for col in ref.columns:
            assert col in tr.columns, f"case {c['id']}: trace column {col} missing"
            k = golden.mismatch(ref[col].to_numpy(), tr[col].to_numpy())
            if k is not None:
                failures.append(f"case {c['id']} trace {col} step {k}: {tr[col].iloc[k]!r} != "
                                f"golden {ref[col].iloc[k]!r}")
    assert not failures, "\n".join(failures[:30])


def test_mismatch_detects_a_change_of_one_part_in_1e8():
    a = [1.0, 2.0, 3.0]
    assert golden.mismatch(a, [1.0, 2.0, 3.0 * (1 + 1e-8)]) == 2
    assert golden.mismatch(a, [1.0 + 3e-8, 2.0, 3.0]) == 0  # 1e-8 of the scale, on any value
    assert golden.mismatch(a, [1.0, 2.0 * (1 + 1e-10), 3.0]) is None
    assert golden.mismatch([0.0, 1e3], [1e-13, 1e3]) is None  # round-off near zero
    assert golden.mismatch([0.0, 1e3], [1e-3, 1e3]) == 0
    assert golden.mismatch([5.0], [5.0 * (1 + 1e-8)]) == 0  # a summary number: its own scale
    assert golden.mismatch([float("nan")], [1.0]) == 0
    assert golden.mismatch([1.0, 2.0], [1.0]) == -1


def test_mismatch_absorbs_round_off_of_a_column_crossing_zero():
    """The fresh-machine case: a grade force of 0.022 N differing by 3e-11 N (1.4e-9 of the
    value) in a column that reaches 20 kN on the climbs is round-off, not a change."""
    col = [0.022221010198, -1.5e3, 2.0e4]
    assert golden.mismatch(col, [0.022221010228, -1.5e3, 2.0e4]) is None
    assert golden.mismatch(col, [0.022221010198 + 2.0e4 * 1e-8, -1.5e3, 2.0e4]) == 0


@pytest.mark.skipif(os.environ.get("NUMBA_BOUNDSCHECK") != "1",
                    reason="make test-generic-cpu runs the golden cases with bounds checking")
def test_bounds_checking_is_on_for_the_golden_cases():
    """Under ``make test-generic-cpu`` every compiled array access is checked: the golden
    cases above then prove the step loops never index past an array on them."""
    import numba
    import numpy as np

    @numba.njit
    def read(a, i):
        return a[i]

    with pytest.raises(IndexError):
        read(np.zeros(3), 7)
