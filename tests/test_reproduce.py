"""`dmgrasp reproduce --quick`: files, figures and a claim table computed from data."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planner.kernels
from planner import GraspAnalysis, basis_search, load_hand, soft_fingers
from planner.analysis import analyze
from planner.cli import main
from planner.options import SearchOptions
from planner.search.basis import basis_points
from planner.search.problem import ProblemData


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """``dmgrasp reproduce --quick``; its soft-finger section (the soft Allegro graphs) in
    CasADi's virtual machine, as the soft-finger tests (conftest.casadi_kernels): minutes
    of gcc with an empty kernel cache, the same numbers."""
    out = tmp_path_factory.mktemp("repro")
    real = soft_fingers.soft_finger_section

    def in_the_vm(*args, **kwargs):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(planner.kernels, "compiler", lambda: None)
            return real(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(soft_fingers, "soft_finger_section", in_the_vm)
        assert main(["reproduce", "--out", str(out), "--quick", "--quiet"]) == 0
    return out, json.loads((out / "claims.json").read_text())


def test_outputs_exist(quick_run):
    out, res = quick_run
    for name in ("report.md", "maps.npz", "maps.csv", "fig6.csv", "claims.json"):
        assert (out / name).stat().st_size > 0
    for files in res["figures"].values():
        for f in files:
            assert (out / f).stat().st_size > 1000
    report = (out / "report.md").read_text()
    assert "| C1 |" in report and "| C13 |" in report
    assert all(c["reproduced"] in ("yes", "no", "partly") for c in res["claims"])


def test_claims_are_computed_from_data(quick_run):
    """Recompute two claims independently at low resolution and compare with the table."""
    out, res = quick_run
    claims = {c["id"]: c for c in res["claims"]}
    hand = load_hand("paper-2f")
    # C2: the threshold, by a fresh basis search
    b = basis_search(GraspAnalysis.at(hand, (-0.02, 0.07)))
    assert claims["C2"]["value"] == pytest.approx(b.f_hat, abs=1e-9)
    # C11: share of omnidirectional fan points under inverted gravity, recomputed from the
    # saved grid with a fresh batched basis search
    data = np.load(out / "maps.npz")
    pts = data["points"].reshape(-1, 2)
    reach = data["reachable"].ravel()
    an = analyze(hand, pts[reach], gravity="up")
    f_hat, f_I, _, _ = basis_points(ProblemData(an.batch, SearchOptions()))
    etas = [an.batch.one(j).measures(f_I[j]).eta for j in range(len(an.index))
            if not np.isnan(f_hat[j])]
    share = float(np.mean(np.array(etas) < 1))
    assert claims["C11"]["value"] == pytest.approx(share, abs=1e-12)
    # and the table's verdict follows from the value
    assert claims["C11"]["reproduced"] == ("yes" if 0 < share < 1 else "no")


def test_csv_matches_npz(quick_run):
    out, _ = quick_run
    data = np.load(out / "maps.npz")
    rows = (out / "maps.csv").read_text().splitlines()
    n = data["points"].reshape(-1, 2).shape[0]
    assert len(rows) == 1 + 3 * n
    header = rows[0].split(",")
    first = dict(zip(header, rows[1].split(","), strict=True))
    assert first["gravity"] == "none"
    assert float(first["x_m"]) == pytest.approx(data["points"].reshape(-1, 2)[0, 0], abs=1e-6)
