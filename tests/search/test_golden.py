"""Nothing that was right may change: the searches against the golden table recorded before
the restructuring (tests/data/golden, tests/golden.py; the full table: scripts/golden_compare.py).

CI runs a subset (every hand, the first rows of its table); DMGRASP_GOLDEN=all runs every
row.  Rules: basis statuses equal, feasible f̂_I equal to 1e-9 relative and the measures at
that f̂_I too (Allegro 5e-8, see tests/golden.py); every full result verified and
never below the golden value by more than 1e-7 relative, except where the golden point
itself fails the exact friction test (the old spatial test sampled the tangent angle).
"""

from __future__ import annotations

import os

import pytest

from tests.golden import compare, load_rows

SUBSET = {"paper-2f": 80, "planar-3f": 80, "trifinger": 30, "allegro": 24}


@pytest.mark.parametrize("hand", list(SUBSET))
def test_golden_table(hand):
    limit = None if os.environ.get("DMGRASP_GOLDEN") == "all" else SUBSET[hand]
    res = compare(hand, load_rows(hand, limit))
    assert res["rows"] > 0
    assert not res["violations"], res["violations"][:10]
    assert res["basis_rel_max"] <= 1e-9
    assert res["full_gain_min"] >= -1e-7
