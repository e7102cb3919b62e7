"""Map columns of the metrics (planner.metrics.columns) and the rank correlation with the
dynamic measures (planner.metrics.correlation) — against scipy.stats.spearmanr, a hand
example with ties, and the per-pose API."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import spearmanr

from planner import load_hand
from planner.analysis import analyze
from planner.errors import InvalidInputError
from planner.metrics import (
    METRICS_COLUMNS,
    METRICS_TYPES,
    grasp_metrics,
    metrics_columns,
    rank_correlation,
)
from planner.metrics.correlation import spearman


@pytest.fixture(scope="module")
def trifinger_map():
    hand = load_hand("trifinger")
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.03, 0.03, 12), rng.uniform(-0.03, 0.03, 12),
                           rng.uniform(0.04, 0.09, 12)])
    pts[3] = [0.0, 0.0, 0.5]  # out of reach
    return analyze(hand, pts)


def test_columns_of_an_analysed_map(trifinger_map):
    an = trifinger_map
    cols = metrics_columns(an, edges=6)
    assert set(cols) == set(METRICS_COLUMNS) and set(METRICS_COLUMNS) <= set(METRICS_TYPES)
    n = len(an)
    assert all(len(v) == n for v in cols.values())
    bad = [i for i, e in enumerate(an.errors) if e is not None]
    assert 3 in bad
    for i in bad:
        assert np.isnan(cols["eps_l1"][i]) and cols["force_closure"][i] is None
        assert cols["metrics_message"][i] == an.errors[i]
    for j, i in enumerate(an.index):  # every analysed row is the per-pose API's
        one = grasp_metrics(an.batch.one(j), edges=6, limit=False)
        assert cols["eps_l1"][i] == one.epsilon_l1
        assert cols["eps_linf"][i] == one.epsilon_linf
        assert cols["wrench_volume"][i] == one.volume
        assert cols["force_closure"][i] is one.force_closure
        assert cols["sigma_min"][i] == pytest.approx(one.sigma_min, rel=1e-12)
        assert cols["fc_margin"][i] == pytest.approx(one.margin, abs=1e-7)
    lim = metrics_columns(an.batch.take([0, 1]), edges=6, linf=False, limit=True)
    assert np.all(lim["eps_l1_exact_lower"] <= lim["eps_l1_exact"])
    assert np.all(lim["eps_l1"] <= lim["eps_l1_exact_lower"] + 1e-12)
    assert np.all(np.isnan(lim["eps_linf"]))  # not requested: NaN, its reason in the message
    assert all("ε_L∞ not requested" in m for m in lim["metrics_message"])


def test_metrics_columns_rejects_other_inputs():
    with pytest.raises(TypeError, match="GraspBatch"):
        metrics_columns([1, 2, 3])


def test_spearman_with_ties_by_hand():
    """x = (1, 2, 2, 3), y = (0, 1, 1, 1): ranks (1, 2.5, 2.5, 4) and (1, 3, 3, 3); centred
    (−1.5, 0, 0, 1.5) and (−1.5, .5, .5, .5): ρ = 3 / √(4.5 · 3) = 0.8165."""
    x = np.array([1.0, 2.0, 2.0, 3.0])
    y = np.array([0.0, 1.0, 1.0, 1.0])
    rho, n = spearman(x, y)
    assert n == 4 and rho == pytest.approx(3 / np.sqrt(4.5 * 3), rel=1e-12)
    assert rho == pytest.approx(spearmanr(x, y).statistic, rel=1e-12)


def test_rank_correlation_against_scipy_and_disagreements():
    rng = np.random.default_rng(3)
    n = 200
    w = rng.uniform(size=n)
    eps = w + 0.3 * rng.normal(size=n)
    eps[:5] = np.nan  # undefined rows drop out pair by pair
    fc = np.array([bool(v > 0.4) for v in w], dtype=object)
    fc[7] = None
    acc = np.where(rng.uniform(size=n) < 0.1, np.nan, w ** 2)
    pts = rng.normal(size=(n, 3))
    rc = rank_correlation({"w_bar": w, "eps_l1": eps, "force_closure": fc,
                           "guaranteed_linear": acc, "other": w}, points=pts, top=5)
    assert rc.names == ("w_bar", "guaranteed_linear", "eps_l1", "force_closure")
    fcv = np.array([np.nan if v is None else float(v) for v in fc])
    for a, x in (("w_bar", w), ("guaranteed_linear", acc)):
        for b, y in (("eps_l1", eps), ("force_closure", fcv)):
            ok = np.isfinite(x) & np.isfinite(y)
            assert rc.get(a, b) == pytest.approx(spearmanr(x[ok], y[ok]).statistic, rel=1e-12)
            assert rc.n[rc.names.index(a), rc.names.index(b)] == ok.sum()
    assert rc.get("w_bar", "guaranteed_linear") == pytest.approx(1.0)  # monotone
    gaps = [abs(d.gap) for d in rc.disagreements]
    assert len(gaps) == 5 and gaps == sorted(gaps, reverse=True)
    top = rc.disagreements[0]
    assert top.pose == tuple(pts[top.row]) and top.dynamic in ("w_bar", "guaranteed_linear")
    # the reported gap is the difference of percentile ranks among the common rows
    x, y = {"w_bar": w, "guaranteed_linear": acc}[top.dynamic], \
        {"eps_l1": eps, "force_closure": fcv}[top.static]
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    j = list(ok).index(top.row)
    from scipy.stats import rankdata
    px = (rankdata(x[ok]) - 1) / (len(ok) - 1)
    py = (rankdata(y[ok]) - 1) / (len(ok) - 1)
    assert top.gap == pytest.approx(px[j] - py[j])
    assert rc.to_dict()["names"] == list(rc.names)


def test_rank_correlation_inputs():
    with pytest.raises(InvalidInputError, match="static"):
        rank_correlation({"w_bar": [1, 2, 3]})
    with pytest.raises(InvalidInputError, match="no column 'eps_l2'"):
        rank_correlation({"w_bar": [1, 2, 3], "eps_l1": [1, 2, 3]}, static=["eps_l2"])
    with pytest.raises(InvalidInputError, match="different lengths"):
        rank_correlation({"w_bar": [1, 2, 3], "eps_l1": [1, 2]})
    with pytest.raises(InvalidInputError, match="row 1"):
        rank_correlation({"w_bar": [1, "a", 3], "eps_l1": [1, 2, 3]})
    rc = rank_correlation({"w_bar": [1.0, 2.0, 3.0], "eps_l1": [1.0, 1.0, 1.0]})
    assert rc.get("w_bar", "eps_l1") is None  # constant column: undefined
