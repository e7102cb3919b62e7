"""Typed results (planner.search.result): their JSON is the one main wrote before the
statuses became an Enum, and a status is its string wherever a string was used."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest

from planner import GraspAnalysis, Status, basis_search, evaluate, full_search, load_hand
from planner.placement import PlaceStatus
from planner.search.result import FEASIBLE_STATUSES, STATUSES

DATA = Path(__file__).resolve().parent / "data" / "to_dict_main.json"


def _same(a, b, path="") -> list[str]:
    """Where two JSON values differ: types and strings exactly, numbers to 1e-9 relative."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{path}: keys {sorted(a.keys() ^ b.keys())}"]
        return [d for k in a for d in _same(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _same(x, y, f"{path}[{i}]")]
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None:
        return [] if type(a) is type(b) and a == b else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return [] if math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12) else [f"{path}: {a} != {b}"]
    return [f"{path}: {a!r} != {b!r}"]


def test_to_dict_is_what_main_wrote():
    """to_dict() of basis, full and fixed-f̂ results (feasible, optimal,
    omnidirectional-unreachable, evaluated, infeasible) equals main's before the Enum:
    the same keys, statuses as plain strings, the same numbers."""
    recorded = json.loads(DATA.read_text())
    for case in recorded:
        hand, gravity, label = case["case"].split("|")
        h = load_hand(hand)
        pos = (-0.02, 0.07) if hand == "paper-2f" else h.spec.default_object_position
        ga = GraspAnalysis.at(h, pos, gravity=gravity)
        r = {"basis": lambda: basis_search(ga), "full": lambda: full_search(ga),
             "fixed": lambda: evaluate(ga, 0.2),
             "fixed-feasible": lambda: evaluate(ga, 0.95)}[label]()
        d = r.to_dict()
        d.pop("time_s")
        assert type(d["status"]) is str
        assert _same(case["result"], json.loads(json.dumps(d))) == [], case["case"]


@pytest.mark.parametrize("enum", [Status, PlaceStatus])
def test_a_status_is_its_string(enum):
    for s in enum:
        text = s.value
        assert s == text and hash(s) == hash(text) and {text: 1}[s] == 1
        assert str(s) == f"{s}" == format(s) == text
        assert json.dumps({s: s}) == json.dumps({text: text})
        buf = io.StringIO()
        csv.writer(buf).writerow([s])
        assert buf.getvalue().strip() == text
        assert enum(text) is s


def test_the_statuses_of_a_result():
    assert set(STATUSES) == {"feasible", "evaluated", "optimal", "fallback",
                             "omnidirectional-unreachable", "infeasible", "solver-failed",
                             "under-actuated"}
    assert {s for s in Status if s.feasible} == set(FEASIBLE_STATUSES) == {
        "feasible", "evaluated", "optimal", "fallback", "omnidirectional-unreachable"}
    with pytest.raises(ValueError):
        Status("converged")
